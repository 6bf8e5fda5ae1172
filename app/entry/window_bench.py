"""`python -m app.entry.window_bench`: the exhibit window's frame rate with the overlay shown.

Opens the real window (glfw; under Xvfb when there is no display: the bench starts one on a
free display number itself) with the overlay shown (F1) and the physics in its own process,
as `vcreature run` does (`--aids` adds the visual aids of the operator view), moves the hand
in a slow circle so that the creature keeps looking and reaching, and prints the median
frames per second, the 99th percentile frame time, the runtime's real-time factor over the same
wall time (the physics must keep real time while the frames are drawn) and the window process's
CPU time per frame (comparable between runs on a shared, loaded machine, where wall time is not).
The first two seconds (shader compilation, the first catch-up) are not counted.

Motion-to-photon latency: every LATENCY_EVERY_S the hand's target jumps LATENCY_STEP_M sideways,
as a mouse event handled by the window would move it; the latency is the wall time from that
event to the end of the first frame whose drawn hand has moved at least LATENCY_SEEN_M (through
the physics process and back, the snapshot drawn and the frame handed to the display).  The
operating system's input path and the display's scan-out come on top.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from app.entry.terminal import parse_size

WARMUP_S = 2.0
#: Latency probe: a sideways jump of the target this often (s) and this far (m); a frame counts as
#: showing it once its drawn hand moved this far (a few pixels at 1280x720 across the table).
LATENCY_EVERY_S = 0.5
LATENCY_STEP_M = 0.05
LATENCY_SEEN_M = 0.01


def circle(t: float) -> np.ndarray:
    """The hand's target at wall time t: a slow circle in front of the creature, bobbing up and down."""
    a = 2 * math.pi * t / 6.0
    return np.array([0.45 + 0.05 * math.cos(a), 0.25 * math.sin(a), -0.12 + 0.06 * math.sin(2 * a)])


def hand_of(snapshot: Any) -> np.ndarray:
    """Where the hand is drawn in a snapshot (3,)."""
    state = snapshot.state
    return np.asarray(state.obj_pos[state.names.index("pointer")], dtype=float)


def free_display() -> int:
    """A display number with no X server socket."""
    for n in range(90, 200):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            return n
    raise RuntimeError("no free X display number between :90 and :199")


def start_xvfb(size: tuple[int, int]) -> tuple[subprocess.Popen[bytes], str]:
    """An Xvfb server big enough for `size`, and its DISPLAY."""
    display = f":{free_display()}"
    proc = subprocess.Popen(["Xvfb", display, "-screen", "0", f"{size[0]}x{size[1]}x24", "-nolisten", "tcp",
                             "-noreset"],  # no reset (and refused connections) as the last client leaves
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(100):
        if os.path.exists(f"/tmp/.X11-unix/X{display[1:]}"):
            break
        time.sleep(0.05)
    return proc, display


@contextlib.contextmanager
def bench_display(backend: str, size: tuple[int, int]) -> Iterator[tuple[str, bool]]:
    """A display for a windowed bench: the current one, an Xvfb of its own (second value True),
    or none, falling back to the null (EGL offscreen) backend."""
    if backend != "glfw" or os.environ.get("DISPLAY"):
        yield backend, False
        return
    if shutil.which("Xvfb") is None:
        print("no DISPLAY and no Xvfb: benchmarking the null (EGL offscreen) backend instead")
        yield "null", False
        return
    xvfb, display = start_xvfb(size)
    os.environ["DISPLAY"] = display
    try:
        yield backend, True
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def bench(size: tuple[int, int], seconds: float, backend: str, overlay: bool,
          render_scale: float | None, physics: str, aids: bool = False) -> dict[str, float | str]:
    """Run the window for WARMUP_S + `seconds` and return the figures."""
    from app.host.remote import favour_physics
    from app.host.start import start_sim
    from app.window.app import ExhibitApp, Options

    class CircleApp(ExhibitApp):
        """The exhibit with the hand moved along `circle` as if by a steady mouse, with a sideways
        jump every LATENCY_EVERY_S whose way to the screen is timed (`latencies`, seconds)."""

        latencies: list[float] = []
        _event: tuple[float, np.ndarray] | None = None  # (wall time, drawn hand then) of the jump
        _next = 0.0
        _seen = False
        _side = 0.0  # the jump's side: 0 or LATENCY_STEP_M

        def handle(self, events: list) -> None:
            super().handle(events)
            now = time.perf_counter()
            if now >= self._next and self._event is None:  # the jump: this event is timed
                self._event = (now, hand_of(self.sim.snapshot))
                self._side = LATENCY_STEP_M - self._side
                self._next = now + LATENCY_EVERY_S
            self.mouse.target = circle(now) + np.array([0.0, self._side, 0.0])

        def draw_scene(self, snapshot: Any) -> None:
            super().draw_scene(snapshot)
            if self._event is not None:
                self._seen = float(np.linalg.norm(hand_of(snapshot) - self._event[1])) >= LATENCY_SEEN_M

        def draw_front(self, snapshot: Any, dt: float) -> None:
            super().draw_front(snapshot, dt)
            if self._event is not None and self._seen:
                self.latencies.append(time.perf_counter() - self._event[0])
                self._event, self._seen = None, False

    sim = start_sim(None, physics)
    if physics == "process":
        favour_physics()
    window = bench_window(sim, backend, size)
    app = CircleApp(sim, window, Options(operator=overlay, render_scale=render_scale, max_seconds=WARMUP_S))
    app.aids_shown = aids
    try:
        app.run()
        app.frame_times.clear()
        app.latencies.clear()
        app.options.max_seconds = seconds
        t0, wall0, cpu0 = sim.snapshot.state.t, time.perf_counter(), time.process_time()
        app.run()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        sim_seconds = sim.snapshot.state.t - t0
        frames = np.asarray(app.frame_times[1:])
        latency = np.asarray(app.latencies) if app.latencies else np.full(1, np.nan)
        renderer = str(window.ctx.info.get("GL_RENDERER", "?"))
        scale = app.render_scale
    finally:
        app.close()
        sim.close()
    return {"fps_median": float(1.0 / np.median(frames)), "p99_ms": float(1000 * np.percentile(frames, 99)),
            "realtime_factor": sim_seconds / wall, "frames": float(len(frames)), "renderer": renderer,
            "render_scale": float(scale), "latency_median_ms": float(1000 * np.median(latency)),
            "latency_p95_ms": float(1000 * np.percentile(latency, 95)), "latency_samples": float(len(app.latencies)),
            "cpu_ms_per_frame": float(1000 * cpu / max(len(app.frame_times), 1))}


def bench_window(sim: Any, backend: str, size: tuple[int, int]) -> Any:
    """The benches' window for `sim` (which is closed if no window opens), drawing as fast as the
    machine can: the figures are the machine's, not the monitor's refresh rate."""
    from app.window.backends import open_window

    try:
        window = open_window(backend, size)
    except BaseException:
        sim.close()
        raise
    if window.kind == "glfw":
        window.glfw.swap_interval(0)
    return window


def window_bench_parser(module: str, description: str) -> argparse.ArgumentParser:
    """The options every bench of the running exhibit window takes (this one and the device loop's,
    `devices_bench`): --size, --seconds, --backend, --no-overlay, --physics."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=description)
    parser.add_argument("--size", default="1280x720", help="window size WIDTHxHEIGHT (1920x1080 on a GPU)")
    parser.add_argument("--seconds", type=float, default=10.0, help="measured wall seconds (after 2 s warm-up)")
    parser.add_argument("--backend", default="glfw", choices=("glfw", "null"))
    parser.add_argument("--no-overlay", action="store_true", help="the exhibit view without the overlay")
    parser.add_argument("--physics", default="process", choices=("process", "inline"),
                        help="physics in its own process (as `vcreature run`) or in the window's")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse the options, start Xvfb when needed, run the bench and print the figures."""
    parser = window_bench_parser("app.entry.window_bench", __doc__.splitlines()[0])
    parser.add_argument("--aids", action="store_true", help="also draw the visual aids (as --operator does)")
    parser.add_argument("--render-scale", type=float, default=None)
    args = parser.parse_args(argv)
    width, height = parse_size(args.size)
    with bench_display(args.backend, (width, height)) as (args.backend, own_xvfb):
        r = bench((width, height), args.seconds, args.backend, not args.no_overlay, args.render_scale, args.physics,
                  args.aids)
    where = f"{args.backend} window under Xvfb" if own_xvfb else f"{args.backend} window"
    print(f"exhibit window {width}x{height}, overlay {'off' if args.no_overlay else 'on'}, "
          f"aids {'on' if args.aids else 'off'}, {where}, "
          f"physics {args.physics}, renderer: {r['renderer']}, 3D scene at {r['render_scale']:.2f} of the window size")
    print(f"frames per second, median:  {r['fps_median']:6.1f}   (target >= 30)")
    print(f"frame time p99:             {r['p99_ms']:6.1f} ms")
    print(f"motion-to-photon, median:   {r['latency_median_ms']:6.1f} ms   (target <= 60; p95 "
          f"{r['latency_p95_ms']:.1f} ms over {int(r['latency_samples'])} jumps of the hand)")
    print(f"physics real-time factor:   {r['realtime_factor']:6.2f}   (target 1.00 while drawing; "
          f"{int(r['frames'])} frames)")
    print(f"window CPU per frame:       {r['cpu_ms_per_frame']:6.1f} ms   (all its threads, the software "
          "rasteriser's included: what a frame costs however loaded the machine)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
