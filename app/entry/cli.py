"""The `vcreature` command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.bounds import MAX_DURATION
from app.devices.base import DeviceError
from app.entry.terminal import Progress, os_error_line, parse_size
from app.render.common import RenderUnavailable
from app.settings import SettingsError

DEMO = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "demo.toml"


def cmd_scenario(args: argparse.Namespace) -> int:
    """Run a scenario headless, writing a JSONL trace."""
    from app.atomic import whole_file
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line, write_line

    scenario = load_scenario(Path(args.file))
    config = configure(scenario, args.profile, args.seed)
    out = Path(args.trace)
    if out.is_dir():
        raise SettingsError(str(out), "", "is a directory; --trace needs a file path")
    if not out.parent.is_dir():
        raise SettingsError(str(out), "", f"its folder {out.parent} does not exist")
    progress = Progress(scenario.duration, f"scenario {Path(args.file).name}")
    with whole_file(out) as handle:  # a run that fails part-way leaves an existing trace as it was
        for runtime, snapshot in play(scenario, config):
            write_line(handle, trace_line(snapshot, runtime.world.creature, runtime.driver.markers_now))
            progress.update(snapshot.state.t)
    progress.close()
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """Open the exhibit window (or, with --headless, play the demo scenario and print the focus)."""
    if args.headless:
        return cmd_headless(args)
    from app.config import load_config
    from app.devices.choice import choose_device
    from app.window.app import run_window

    load_config(args.profile)  # a bad profile is reported before any window opens
    device = choose_device(args.device)  # and so is a bad device name
    return run_window(args.profile, parse_size(args.size), args.fullscreen, args.operator, args.backend,
                      args.render_scale, args.physics, device)


def cmd_devices(args: argparse.Namespace) -> int:
    """List the connected HID devices and their profiles, or (--test NAME) show one device live,
    or (--decode NAME HEX...) decode raw reports."""
    if args.decode is not None:
        from app.devices.decode import decode_command

        return decode_command(args.decode[0], args.decode[1:])
    if args.test is not None:
        from app.devices.tester import run_device_test

        return run_device_test(args.test, args.seconds)
    from app.devices.backends import describe_backends
    from app.devices.hid import format_rows, list_devices
    from app.devices.profiles import load_profiles
    from app.devices.spacenav import describe_daemon

    print(format_rows(list_devices(load_profiles())))
    print("\n".join([describe_daemon(), *describe_backends()]))
    return 0


def cmd_screenshot(args: argparse.Namespace) -> int:
    """Play a scenario headless to --at and write one frame (and the overlay) through EGL."""
    from app.window.screenshot import screenshot

    out = screenshot(Path(args.out), Path(args.scenario) if args.scenario else None, args.at, args.profile,
                     parse_size(args.size), args.overlay, args.aids, args.seed)
    print(out)
    return 0


def cmd_headless(args: argparse.Namespace) -> int:
    """`run --headless`: play a scenario (the demo by default) and print what the creature attends to."""
    from app.headless import configure, for_ticks, run_headless, scenario_runtime
    from app.scenario import load_scenario

    scenario = load_scenario(Path(args.scenario) if args.scenario else DEMO)
    config = configure(scenario, args.profile, args.seed)
    runtime = scenario_runtime(scenario, config)
    last: tuple | None = None

    def tick() -> None:
        nonlocal last
        snapshot = runtime.tick()
        d = snapshot.thought.decision
        now = (d.focus, d.rules)
        if now != last:
            error = snapshot.thought.gaze_error_deg
            where = f"{error:5.1f} deg off" if error is not None else ""
            kind = f"({d.focus_kind}{', ' + d.focus_part if d.focus_part else ''})" if d.focus else ""
            print(f"t={snapshot.state.t:6.2f}s  focus: {d.focus or 'nothing'} {kind}  "
                  f"rules: {', '.join(d.rules) or '-'}  {where}", flush=True)
            last = now

    try:
        run_headless(tick, for_ticks(runtime, round(scenario.duration / config.physics.control_dt)))
    finally:
        runtime.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: parse the command line and run; bad input exits with code 2."""
    from app import arguments

    parser = arguments.OneLineParser(prog="vcreature", description="A creature that notices you.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scenario", help="run a scenario headless and write a JSONL trace")
    p.add_argument("file")
    p.add_argument("--trace", required=True, help="output JSONL file, one line per control tick")
    p.add_argument("--profile", help="config profile name (config/NAME.toml) or path")
    p.add_argument("--seed", type=arguments.seed)
    p.set_defaults(func=cmd_scenario)
    p = sub.add_parser("run", help="open the exhibit window; the mouse is the player's hand")
    p.add_argument("--profile", help="config profile name (config/NAME.toml) or path")
    p.add_argument("--size", default="1280x720", help="window size WIDTHxHEIGHT (default 1280x720)")
    p.add_argument("--fullscreen", action="store_true", help="fullscreen on the primary monitor")
    p.add_argument("--operator", action="store_true", help="operator view: overlay and visual aids shown")
    p.add_argument("--backend", default="glfw", choices=("glfw", "null"),
                   help="window backend: glfw (a real window) or null (EGL offscreen, for tests)")
    p.add_argument("--render-scale", type=arguments.number("--render-scale", 0.0, 4.0, low_open=True), default=None,
                   help="draw the 3D scene at this share of the window size (default: 0.5 on software "
                        "OpenGL, else 1)")
    p.add_argument("--physics", default="process", choices=("process", "inline"),
                   help="run the physics in a process of its own (default) or in the window's process")
    p.add_argument("--device", default="auto",
                   help="what drives the hand: auto (a connected haptic or 6-DOF device, else the mouse), "
                        "mouse, simulated, or a device profile name / vvvv:pppp (see `vcreature devices`)")
    p.add_argument("--headless", action="store_true", help="no window: play --scenario and print the focus")
    p.add_argument("--scenario", help="with --headless: scenario file (default: config/scenarios/demo.toml)")
    p.add_argument("--seed", type=arguments.seed, help="with --headless: the scenario's random seed")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("screenshot", help="play a scenario headless to --at and write one frame as a PNG")
    p.add_argument("out", help="output PNG file")
    p.add_argument("--scenario", help="scenario file (default: nobody at the exhibit)")
    p.add_argument("--at", type=arguments.number("--at", 0.0, MAX_DURATION), default=0.0,
                   help="simulated seconds to play before the frame")
    p.add_argument("--profile", help="config profile name (config/NAME.toml) or path")
    p.add_argument("--size", default="1280x720", help="image size WIDTHxHEIGHT (default 1280x720)")
    p.add_argument("--overlay", action="store_true", help="draw the operator overlay over the frame")
    p.add_argument("--aids", action="store_true", help="draw the visual aids (cone, gaze, focus, contacts)")
    p.add_argument("--seed", type=arguments.seed)
    p.set_defaults(func=cmd_screenshot)
    p = sub.add_parser("devices", help="list connected HID devices and their profiles; --test NAME shows one live")
    p.add_argument("--test", metavar="NAME",
                   help="show NAME's live readings on one line (a force device also plays a gentle test "
                        "force); Ctrl-C stops, with zero force")
    p.add_argument("--seconds", type=arguments.seconds, default=None,
                   help="with --test: stop after this many seconds of the running loop")
    p.add_argument("--decode", nargs="+", metavar=("NAME", "HEX"),
                   help="decode raw reports (hex, report id first) with profile NAME (or vvvv:pppp): "
                        "one JSON line each, axes in the device's own counts")
    p.set_defaults(func=cmd_devices)
    from app.entry.study_commands import add_commands as add_study_commands

    add_study_commands(sub)
    from app.entry.kiosk_commands import add_commands as add_kiosk_commands

    add_kiosk_commands(sub)
    args = parser.parse_args(argv)
    from app.scenario import ScenarioError

    bad_input = (SettingsError, RenderUnavailable, DeviceError, ScenarioError)
    try:
        return int(args.func(args))
    except bad_input as error:
        print(f"vcreature: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a folder that cannot be written, a file in the way, a full disk
        print(f"vcreature: {os_error_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
