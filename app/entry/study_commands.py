"""The study commands for a command line: `add_commands(subparsers)` registers them.

    study --participant CODE --protocol FILE [--device NAME] [--headless --input SCENARIO.toml]
    export SESSION --format csv|parquet OUT/
    replay SESSION [--check | --window [--speed X --size WxH --fullscreen]]
    render-video SESSION OUT.mp4 [--from S --to S --size WxH --fps N --overlay]
    report SESSION [SESSION ...] OUT/ [--pdf] [--png]
    sessions [--close]

Every handler turns a bad protocol, participant code, session path or output into one line
on stderr and exit code 2 (a SettingsError names the file and the key); nothing is written
over without --force.  `replay --check` exits 1 on any difference from the log.
"""

from __future__ import annotations

import argparse
import sqlite3
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from app.arguments import seed as seed_arg
from app.bounds import MAX_DURATION
from app.settings import SettingsError
from app.study.report import MIN_BIN

Handler = Callable[[argparse.Namespace], int]


def _errors() -> tuple[type[BaseException], ...]:
    """The errors that mean bad input (exit 2), not a bug."""
    from app.entry.video import VideoError
    from app.render.common import RenderUnavailable
    from app.scenario import ScenarioError
    from app.study.export import ExportError
    from app.study.recording import ReplayError
    from app.study.report import ReportError
    from app.study.store import SessionError
    from app.study.streams import StreamsUnavailable

    return (SettingsError, SessionError, ExportError, ReportError, VideoError, ReplayError, ScenarioError,
            RenderUnavailable, StreamsUnavailable, sqlite3.DatabaseError)


def guarded(handler: Handler) -> Handler:
    """Run a handler; bad input becomes one line on stderr and exit code 2."""
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except _errors() as error:
            print(f"vcreature {getattr(args, 'command', 'study')}: {error}", file=sys.stderr)
            return 2
        except OSError as error:  # a folder that cannot be written, a file in the way, a full disk
            from app.entry.terminal import os_error_line

            print(f"vcreature {getattr(args, 'command', 'study')}: {os_error_line(error)}", file=sys.stderr)
            return 2
    run.__doc__ = handler.__doc__
    return run


def _sessions_root(args: argparse.Namespace) -> Path:
    from app.study.session import default_sessions_dir

    return Path(args.sessions) if getattr(args, "sessions", None) else default_sessions_dir()


def cmd_study(args: argparse.Namespace) -> int:
    """Run one participant's session; prints the session folder."""
    from app.study.protocol import check_code, resolve_protocol
    from app.study.session import check_protocol_file, run_session, unfinished

    check_code(args.participant)
    protocol_path = resolve_protocol(args.protocol)
    check_protocol_file(protocol_path)
    root = _sessions_root(args)
    for path in unfinished(root):
        print(f"vcreature study: unfinished session {path} (cut off, no end row); close and keep it with "
              f"'sessions --close', export it with 'export {path} ...'", file=sys.stderr)
    if args.lsl:
        from app.study.streams import check_lsl

        check_lsl()
    if not args.headless:
        return _study_window(args, protocol_path, root)
    if args.device not in (None, "scenario"):
        raise SettingsError("--device", "", "a headless study is driven by --input; leave --device out")
    input_path = Path(args.input) if args.input else None
    if input_path is not None and input_path.is_dir():
        raise SettingsError(str(input_path), "", "is a directory; --input needs a scenario TOML file")
    path = run_session(args.participant, protocol_path, root, input_path, args.seed, args.realtime, lsl=args.lsl)
    print(path)
    return 0


def _study_window(args: argparse.Namespace, protocol_path: Path, root: Path) -> int:
    """The windowed session: the exhibit window with the experimenter panel; prints the folder."""
    from app.devices.base import DeviceError
    from app.devices.choice import choose_device
    from app.entry.terminal import parse_size
    from app.host.child import StartError
    from app.study.live import StudySpec
    from app.study.store import SessionError
    from app.window.app import run_window

    if args.input:
        raise SettingsError("--input", "", "is for --headless runs (a scenario file drives the session)")
    if args.realtime:
        raise SettingsError("--realtime", "", "is for --headless runs (a window always runs in real time)")
    device_name = args.device or "mouse"
    try:
        device = choose_device(device_name)
    except DeviceError as error:
        raise SettingsError("--device", "", str(error)) from None
    if root.exists() and not root.is_dir():
        raise SessionError(f"{root}: is not a folder; --sessions needs a folder for the session databases")
    from app.settings import to_plain

    info = {"device_spec": to_plain(device.spec),
            "device_profile": None if device.profile is None else to_plain(device.profile)}
    spec = StudySpec(args.participant, str(protocol_path), str(root), device.spec.name, args.seed, info, args.lsl)
    from app.study.store import find_sessions

    def latest() -> Path | None:
        started = [s for s in find_sessions(root) if s.participant == args.participant]
        return max(started, key=lambda s: s.start_wall).path if started else None

    try:
        code = run_window(None, parse_size(args.size), args.fullscreen, False, args.backend, None, args.physics,
                          device, spec, args.max_seconds)
    except StartError as error:
        raise SessionError(f"the session could not start: {error}") from None
    except RuntimeError as error:  # the physics process died: what it logged is on disk
        print(f"vcreature study: {error}; the session logged until then is in {latest()} "
              "(close it with 'vcreature sessions --close', export it as it is)", file=sys.stderr)
        return 1
    path = latest()
    if path is not None:
        print(path)
    return code


def cmd_export(args: argparse.Namespace) -> int:
    """Export a session's tables."""
    from app.study.export import SKIPPED_FILE, export

    written = export(args.session, Path(args.out), args.format, args.force)
    for path in written:
        print(path)
    notes = [p for p in written if p.name == SKIPPED_FILE]
    skipped = notes[0].read_text(encoding="utf-8").splitlines() if notes else []
    if skipped:
        print(f"vcreature export: the session is damaged: {len(skipped)} row(s) or value(s) skipped, everything "
              f"else exported; first: {skipped[0]} (all in {Path(args.out) / 'skipped.txt'})", file=sys.stderr)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """Re-simulate a session headless; with --check compare with the log (exit 1 on any difference)."""
    import time

    from app.entry.terminal import Progress
    from app.study.replay import Replay, check, other_arithmetic

    if args.window:
        if args.check:
            raise SettingsError("--window", "", "plays the session to watch; leave --check out (or --window)")
        from app.entry.terminal import parse_size
        from app.study.store import database_path
        from app.window.replay_app import run_replay_window

        database_path(args.session)  # a bad session path is reported before any window opens
        Replay.open(args.session)
        return run_replay_window(args.session, parse_size(args.size), args.fullscreen, args.backend, args.operator,
                                 args.max_seconds, args.speed)
    start = time.perf_counter()
    replay = Replay.open(args.session)
    bar = Progress(replay.ticks, "replay")
    if args.check:
        ticks, mismatch = check(args.session, lambda k, n: bar.update(k))
        bar.close()
        wall = time.perf_counter() - start
        if mismatch is not None:
            t = mismatch.tick * replay.setup.config.physics.control_dt
            print(f"replay differs from the log at tick {mismatch.tick} (t={t:.2f} s): {mismatch.what}",
                  file=sys.stderr)
            why = other_arithmetic(replay.manifest)
            if why is not None:
                print(f"  {why}", file=sys.stderr)
            return 1
        print(f"replay matches the log: {ticks} ticks, {ticks * replay.setup.config.physics.control_dt:.2f} s "
              f"simulated in {wall:.2f} s")
        return 0
    ticks = 0
    for k, _runtime, _snapshot in replay.run():
        ticks = k
        bar.update(k)
    bar.close()
    wall = time.perf_counter() - start
    print(f"replayed {ticks} ticks ({ticks * replay.setup.config.physics.control_dt:.2f} s) in {wall:.2f} s")
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SettingsError("--size", "", f"{text!r} is not WIDTHxHEIGHT, e.g. 640x360") from None
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise SettingsError("--size", "", f"{text!r}: width and height must be 16 to 8192 pixels")
    return width, height


def cmd_render_video(args: argparse.Namespace) -> int:
    """Render a session to MP4 offline."""
    from app.entry.video import render_video

    path, frames = render_video(args.session, Path(args.out), args.start, args.end, _size(args.size), args.fps,
                                args.overlay, args.force)
    print(f"{path}: {frames} frames")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Write the HTML report and the summary CSVs."""
    from app.study.report import write_report

    for path in write_report(args.sessions_in, Path(args.out), args.bin, args.force, args.pdf, args.png):
        print(path)
    return 0


def cmd_sessions(args: argparse.Namespace) -> int:
    """List sessions; flag (and with --close, close) unfinished ones."""
    from app.study.store import close_session, find_sessions

    root = _sessions_root(args)
    found = find_sessions(root)
    if not found:
        print(f"no sessions in {root}")
        return 0
    for s in found:
        flag = ("finished" if s.complete else "finished, incomplete") if s.finished else "UNFINISHED"
        if s.end_reason is not None and s.end_reason.startswith("unreadable"):
            print(f"{s.session_id:<28} UNREADABLE ({s.end_reason})")
            continue
        if not s.finished and args.close:
            close_session(s.path)
            flag = "UNFINISHED, now closed"
        reason = "" if s.end_reason is None else f" ({s.end_reason})"
        print(f"{s.session_id:<28} {s.participant:<6} {s.protocol:<16} {s.start_wall[:19]:<19} "
              f"{s.ticks:>7} ticks {s.last_t:8.2f} s  {flag}{reason}")
    return 0


def _float(name: str, low: float | None = 0.0, high: float | None = MAX_DURATION,
           low_open: bool = False) -> Callable[[str], float]:
    """A finite number option within its range (seconds unless said otherwise)."""
    from app.arguments import number

    return number(name, low, high, low_open)


def _speed(text: str) -> float:
    from app.study.player import SPEEDS

    speed = _float("--speed")(text)
    if speed not in SPEEDS:
        raise argparse.ArgumentTypeError(f"--speed: {text!r} is not one of {', '.join(f'{s:g}' for s in SPEEDS)}")
    return speed


def add_commands(subparsers: Any) -> None:
    """Register study, export, replay, render-video, report and sessions on an argparse subparsers object."""
    p = subparsers.add_parser("study", help="run a participant's study session and record it")
    p.add_argument("--participant", required=True, help="participant code such as P01 (never a name)")
    p.add_argument("--protocol", required=True, help="protocol name (config/studies/NAME.toml) or file")
    p.add_argument("--device", help="what drives the hand (windowed: mouse, simulated, a device profile)")
    p.add_argument("--headless", action="store_true", help="no window: --input drives the session")
    p.add_argument("--input", help="with --headless: scenario file whose inputs drive the session")
    p.add_argument("--realtime", action="store_true", help="with --headless: pace ticks to the wall clock")
    p.add_argument("--seed", type=seed_arg, help="seed (default: the protocol's)")
    p.add_argument("--lsl", action="store_true",
                   help="send markers and the focus on Lab Streaming Layer streams (needs pylsl)")
    p.add_argument("--sessions", help="folder of session databases (default: $VCREATURE_SESSIONS or out/sessions)")
    p.add_argument("--size", default="1280x720", help="windowed: window size WIDTHxHEIGHT (default 1280x720)")
    p.add_argument("--fullscreen", action="store_true", help="windowed: fullscreen on the primary monitor")
    p.add_argument("--backend", default="glfw", choices=("glfw", "null"),
                   help="windowed: glfw (a real window) or null (EGL offscreen, for tests)")
    p.add_argument("--physics", default="process", choices=("process", "inline"),
                   help="windowed: the simulation (and the session's log) in its own process, or in the window's")
    p.add_argument("--max-seconds", type=_float("--max-seconds", low_open=True), default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=guarded(cmd_study))
    p = subparsers.add_parser("export", help="export a session's tables as CSV or Parquet")
    p.add_argument("session", help="session folder or its session.sqlite")
    p.add_argument("out", help="output folder")
    p.add_argument("--format", default="csv", choices=("csv", "parquet"))
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(func=guarded(cmd_export))
    p = subparsers.add_parser("replay", help="re-simulate a session (headless, or --window to watch it)")
    p.add_argument("session", help="session folder or its session.sqlite")
    p.add_argument("--check", action="store_true", help="compare with the logged trace; exit 1 on any difference")
    p.add_argument("--window", action="store_true",
                   help="watch it in the exhibit window: seek, pause, speed (Space, Left/Right, [ ])")
    p.add_argument("--speed", type=_speed, default=1.0, help="with --window: playback speed (default 1)")
    p.add_argument("--operator", action="store_true", help="with --window: overlay and visual aids shown")
    p.add_argument("--size", default="1280x720", help="with --window: window size WIDTHxHEIGHT")
    p.add_argument("--fullscreen", action="store_true", help="with --window: fullscreen on the primary monitor")
    p.add_argument("--backend", default="glfw", choices=("glfw", "null"), help="with --window: glfw or null (tests)")
    p.add_argument("--max-seconds", type=_float("--max-seconds", low_open=True), default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=guarded(cmd_replay))
    p = subparsers.add_parser("render-video", help="render a session offline to MP4 (EGL)")
    p.add_argument("session", help="session folder or its session.sqlite")
    p.add_argument("out", help="output .mp4 file")
    p.add_argument("--from", dest="start", type=_float("--from"), default=0.0, help="start, simulated seconds")
    p.add_argument("--to", dest="end", type=_float("--to"), default=None, help="end, simulated seconds")
    p.add_argument("--size", default="640x360", help="WIDTHxHEIGHT, even numbers (default 640x360)")
    p.add_argument("--fps", type=_float("--fps", 1.0, 240.0), default=30.0, help="frames per second (default 30)")
    p.add_argument("--overlay", action="store_true", help="draw the visual aids and a time bar")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=guarded(cmd_render_video))
    p = subparsers.add_parser("report", help="HTML report with figures and summary CSVs across sessions")
    p.add_argument("sessions_in", nargs="+", metavar="SESSION", help="session folders (then OUT)")
    p.add_argument("out", help="output folder")
    p.add_argument("--bin", type=_float("--bin", MIN_BIN, MAX_DURATION), default=60.0,
                   help=f"summary bin in seconds, {MIN_BIN:g} to {MAX_DURATION:g} (default 60)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--pdf", action="store_true", help="also figures.pdf: every session's figures, a page each")
    p.add_argument("--png", action="store_true", help="also SESSION.png: each session's figures as one image")
    p.set_defaults(func=guarded(cmd_report))
    p = subparsers.add_parser("sessions", help="list sessions and flag unfinished ones")
    p.add_argument("--sessions", help="folder of session databases (default: $VCREATURE_SESSIONS or out/sessions)")
    p.add_argument("--close", action="store_true", help="write the end row of unfinished sessions")
    p.set_defaults(func=guarded(cmd_sessions))


def main(argv: list[str] | None = None) -> int:
    """`python -m app.study COMMAND ...`: the study commands on their own."""
    from app.arguments import OneLineParser

    parser = OneLineParser(prog="vcreature", description="Study sessions: record, replay, export, report.")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130
