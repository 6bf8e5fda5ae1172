"""`python -m app.entry.devices_bench`: the device loop's timing while the window renders and the physics runs.

Opens the exhibit window as `vcreature run --device simulated` does (glfw, under Xvfb when
there is no display: a server is started on a free display number; the overlay shown; the
physics in its own process, stepped against the wall clock; the device loop in its own
process), with the simulated handle moved in a slow circle by its scripted hand so that the
creature keeps looking and reaching.  Every 2 s (the loop's statistics window) it takes the
loop's figures; it prints the achieved rate over the whole run, the period's p50 and p99
(median of the windows, and the worst window), and the age of the coupling state the loop
used, how often the safety filter's force was at full level and how often it fell (a state
older than its stale limit zeroes it until the state is fresh), with the frame rate and the
physics' real-time factor.  The first 2 s are not counted.  `--no-realtime`: no real-time
scheduling asked for, as for a user without an rtprio limit.  Then the unplug figure: a
replayed haptic device (the example
profile's reports) drives the hand of a runtime stepped against the wall clock, is unplugged,
and the wall time from the last poll that still saw it connected to the first poll that finds
the mouse driving is taken (an upper bound of the switch's delay; target < 100 ms).
"""

from __future__ import annotations

import os
import struct
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.devices.choice import DeviceChoice
from app.devices.loop import LoopSettings, LoopStats
from app.devices.simulated import SIMULATED_SPEC, HandScript
from app.entry.terminal import parse_size

WARMUP_S = 2.0
SAMPLE_EVERY_S = 2.0
#: The scripted hand: a slow circle of 4 cm (device frame) so the hand sweeps in front of the creature.
SCRIPT = HandScript(circle_radius=0.04, circle_hz=0.15)
TARGETS = {"rate_hz": 950.0, "period_p99_ms": 2.0, "age_p99_ms": 3.0, "unplug_ms": 100.0}
#: Where Linux keeps the share of each second that real-time tasks may take (microseconds of
#: 1000000; -1: no limit).  With the default 950000 the kernel stops a real-time physics process
#: that starves normal tasks (the window, its rasteriser, the X server) for up to 50 ms a second,
#: and the coupling state's age p99 shows it (README, Benchmarks).
RT_RUNTIME = Path("/proc/sys/kernel/sched_rt_runtime_us")
#: Reports the replayed haptic device sends before it is unplugged (two reads each: a report, then none).
UNPLUG_AFTER = 300


def haptic_report(x_mm: float) -> bytes:
    """The example haptic profile's input report: the handle at x mm, upright, no buttons."""
    return struct.pack("<B3f4fB", 1, x_mm, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0)


def unplug_to_mouse(repeats: int = 3, timeout: float = 30.0) -> list[float]:
    """Wall milliseconds from the device's unplug to the mouse driving the hand, once per
    repeat: the time between the last poll (after each advance of a runtime stepped against
    the wall clock, as the physics process steps it) that saw the device connected and the
    first that finds the mouse driving."""
    from app.config import load_config
    from app.devices.coupling import coupling_for_pointer
    from app.devices.driver import DeviceDriver, exhibit_workspace
    from app.devices.hid import UNPLUG
    from app.devices.loop import DeviceLoop
    from app.devices.mouse import MouseDriver
    from app.devices.profiles import PROFILE_DIR, load_profile
    from app.runtime import Runtime

    config = load_config()
    profile = load_profile(PROFILE_DIR / "example-haptic.toml")
    p = config.pointer
    script = tuple([haptic_report(10.0), None] * UNPLUG_AFTER + [UNPLUG])  # then it stays away (no opens)
    delays = []
    for _ in range(repeats):
        loop = DeviceLoop(DeviceChoice(profile.spec, profile, replay=script, replay_fail_opens=1000000),
                          exhibit_workspace(profile.spec), coupling_for_pointer(p.stiffness, p.damping_ratio, p.mass),
                          settings=LoopSettings(reopen_every=0.05))
        mouse = MouseDriver(p.start)
        driver = DeviceDriver(loop, mouse, profile.spec)
        runtime = Runtime(config, driver=driver)
        driver.attach(runtime.world, runtime.clock)
        connected_at = None
        loop.start()
        try:
            deadline = time.monotonic() + timeout
            last = time.perf_counter()
            while time.monotonic() < deadline:
                now = time.perf_counter()
                runtime.advance_steps(now - last)
                last = now = time.perf_counter()
                if driver.using_device:
                    connected_at = now
                elif connected_at is not None:
                    delays.append(1e3 * (now - connected_at))
                    break
                time.sleep(runtime.next_step_in())
        finally:
            loop.stop()
            runtime.close()
    return delays


def bench(size: tuple[int, int], seconds: float, backend: str, overlay: bool, physics: str,
          realtime: bool = True) -> dict[str, Any]:
    """Run the window with the simulated device for WARMUP_S + `seconds`; the figures."""
    from app.entry.window_bench import bench_window
    from app.host.remote import DEVICE_WINDOW_NICENESS, favour_physics
    from app.host.start import start_sim
    from app.window.app import ExhibitApp, Options

    samples: list[tuple[float, LoopStats, str]] = []
    levels: list[tuple[float, str]] = []  # the force ramp and the safety filter's reason, every frame

    class SamplingApp(ExhibitApp):
        """The exhibit, taking the device loop's figures every SAMPLE_EVERY_S."""

        next_sample = 0.0

        def handle(self, events: list) -> None:
            super().handle(events)
            now = time.perf_counter()
            sample = self.sim.device.latest() if self.sim.device is not None else None
            if sample is None:
                return
            levels.append((sample.level, sample.reason))
            if now >= self.next_sample:
                self.next_sample = now + SAMPLE_EVERY_S
                samples.append((now, sample.stats, self.sim.input_status))

    settings = LoopSettings() if realtime else LoopSettings(realtime_priority=0)
    sim = start_sim(None, physics, DeviceChoice(SIMULATED_SPEC, script=SCRIPT), settings)
    if physics == "process":
        favour_physics(DEVICE_WINDOW_NICENESS)
    window = bench_window(sim, backend, size)
    app = SamplingApp(sim, window, Options(operator=overlay, max_seconds=WARMUP_S))
    try:
        app.run()
        app.frame_times.clear()
        samples.clear()
        levels.clear()
        app.next_sample = 0.0
        app.options.max_seconds = seconds
        t0, wall0 = sim.snapshot.state.t, time.perf_counter()
        app.run()
        wall = time.perf_counter() - wall0
        sim_seconds = sim.snapshot.state.t - t0
        final = sim.device.latest() if sim.device is not None else None
        if final is not None:
            samples.append((time.perf_counter(), final.stats, sim.input_status))
        frames = np.asarray(app.frame_times[1:])
        renderer = str(window.ctx.info.get("GL_RENDERER", "?"))
    finally:
        app.close()
        sim.close()
    if len(samples) < 2:
        raise RuntimeError("the device loop published too few figures to measure")
    (w0, s0, _), (w1, s1, _) = samples[0], samples[-1]
    windows = [s for _, s, _ in samples[1:]]
    return {
        "rate_hz": (s1.iterations - s0.iterations) / (w1 - w0),
        "period_p50_ms": 1e3 * float(np.median([s.period_p50 for s in windows])),
        "period_p99_ms": 1e3 * float(np.median([s.period_p99 for s in windows])),
        "period_p99_worst_ms": 1e3 * max(s.period_p99 for s in windows),
        "period_max_ms": 1e3 * max(s.period_max for s in windows),
        "age_p50_ms": 1e3 * float(np.median([s.age_p50 for s in windows])),
        "age_p99_ms": 1e3 * float(np.median([s.age_p99 for s in windows])),
        "age_p99_worst_ms": 1e3 * max(s.age_p99 for s in windows),
        "overruns": s1.overruns - s0.overruns, "ticks": s1.iterations - s0.iterations,
        "inputs": sorted({status for _, _, status in samples}),
        "fps_median": float(1.0 / np.median(frames)) if frames.size else 0.0, "realtime": s1.realtime,
        "realtime_factor": sim_seconds / wall, "renderer": renderer, "windows": len(windows),
        "full_force_share": float(np.mean([level >= 1.0 for level, _ in levels])) if levels else 0.0,
        "force_drops": int(sum(b < a for (a, _), (b, _) in zip(levels, levels[1:], strict=False))),
        "stale_share": float(np.mean([reason == "stale" for _, reason in levels])) if levels else 0.0,
    }


def rt_runtime() -> str:
    """The kernel's real-time limit, said in words (or why it is not known)."""
    try:
        value = int(RT_RUNTIME.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return f"not known ({RT_RUNTIME} unreadable)"
    if value < 0:
        return "none (kernel.sched_rt_runtime_us = -1)"
    return (f"{value / 1e4:.0f} % of each second (kernel.sched_rt_runtime_us = {value}): a real-time physics "
            f"process that starves other tasks is stopped for up to {(1e6 - value) / 1e3:.0f} ms a second")


def main(argv: list[str] | None = None) -> int:
    """Parse the options, start Xvfb when needed, run the bench and print the figures."""
    from app.entry.window_bench import bench_display, window_bench_parser

    parser = window_bench_parser("app.entry.devices_bench", __doc__.splitlines()[0])
    parser.add_argument("--no-realtime", action="store_true",
                        help="ask no real-time scheduling for the device loop and the physics (as for a user "
                             "without an rtprio limit)")
    args = parser.parse_args(argv)
    width, height = parse_size(args.size)
    with bench_display(args.backend, (width, height)) as (args.backend, own_xvfb):
        r = bench((width, height), args.seconds, args.backend, not args.no_overlay, args.physics, not args.no_realtime)
    where = f"{args.backend} window under Xvfb" if own_xvfb else f"{args.backend} window"
    print(f"device loop, simulated device, while the exhibit window renders ({width}x{height}, {where}, overlay "
          f"{'off' if args.no_overlay else 'on'}, renderer: {r['renderer']}) and the physics runs ({args.physics}); "
          f"device loop scheduling {'real-time (SCHED_FIFO)' if r['realtime'] else 'normal'} (the physics "
          f"process asks for the same); "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    ok = {True: "ok", False: "MISSED"}
    print(f"device loop rate:            {r['rate_hz']:7.1f} Hz   (target >= {TARGETS['rate_hz']:.0f}: "
          f"{ok[r['rate_hz'] >= TARGETS['rate_hz']]}; {r['ticks']} ticks, {r['overruns']} overruns)")
    print(f"period p50 / p99:            {r['period_p50_ms']:7.3f} / {r['period_p99_ms']:.3f} ms   (p99 target < "
          f"{TARGETS['period_p99_ms']:.0f} ms: {ok[r['period_p99_ms'] < TARGETS['period_p99_ms']]}; worst 2 s window "
          f"{r['period_p99_worst_ms']:.3f} ms, max {r['period_max_ms']:.2f} ms)")
    print(f"coupling state age p50 / p99: {r['age_p50_ms']:6.3f} / {r['age_p99_ms']:.3f} ms   (p99 target < "
          f"{TARGETS['age_p99_ms']:.0f} ms: {ok[r['age_p99_ms'] < TARGETS['age_p99_ms']]}; worst 2 s window "
          f"{r['age_p99_worst_ms']:.3f} ms)")
    if r["realtime"]:
        print(f"kernel real-time limit:      {rt_runtime()}")
    print(f"force at full level in {100 * r['full_force_share']:.0f} % of frames, 'stale' in "
          f"{100 * r['stale_share']:.1f} %; it fell {r['force_drops']} times between frames (a stale state "
          f"zeroes it; a short spell ramps back in 20 ms, a long one over the whole ramp)")
    print(f"window: {r['fps_median']:.1f} fps median; physics real-time factor {r['realtime_factor']:.2f}; "
          f"input: {', '.join(r['inputs'])}; {r['windows']} windows of {SAMPLE_EVERY_S:.0f} s")
    delays = unplug_to_mouse()
    if delays:
        print(f"unplug -> mouse, at most:    {max(delays):7.1f} ms   (target < {TARGETS['unplug_ms']:.0f} ms: "
              f"{ok[max(delays) < TARGETS['unplug_ms']]}; {len(delays)} unplugs, each "
              f"{', '.join(f'{d:.1f}' for d in delays)} ms; runtime stepped against the wall clock)")
    else:
        print("unplug -> mouse: the replayed device never drove the hand (no figure)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
