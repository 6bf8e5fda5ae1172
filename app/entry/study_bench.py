"""`python -m app.entry.study_bench`: what session logging costs, and how fast a session replays.

Two runtimes play a scripted hand (wave, dropped apple) side by side in one process, one bare and one recorded
into a session database (schedule, input record, tick log, writer thread), in alternating
blocks of ticks so that both see the same machine state; the figure is the recorded tick
time over the bare one (target: at most 5 % more).  The recorded session is then replayed
headless, plain and with the full check, as multiples of real time (target: at least 2x).
Last, the frame time of the exhibit window (EGL offscreen, the runtime in the window's process,
where logging costs the frame loop most) with the session logging on and off: one window
switching between two sims, one of them a study, in alternating half-second blocks.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from app.render.common import RenderUnavailable
from app.scenario import ScenarioDriver, load_scenario
from app.study.protocol import load_protocol
from app.study.recording import ScheduledDriver
from app.study.replay import Replay, check
from app.study.session import StudySession, build_runtime, setup_for

#: The bench's input: a hand that comes in, waves, drops an apple from above and takes it away again.
INPUT_TEXT = """name = "bench-input"
duration = 16.0
[[events]]
t = 0.0
pointer = [0.60, -0.40, -0.15]
[[events]]
t = 3.0
pointer = [0.45, -0.05, -0.12]
[[events]]
t = 3.5
shake = { amplitude = 0.08, frequency = 2.0, axis = [0.0, 1.0, 0.0], duration = 2.5 }
[[events]]
t = 7.0
spawn = { label = "greenapple", position = [0.42, 0.0, 0.25], name = "dropped" }
[[events]]
t = 8.0
pointer = [0.40, 0.15, -0.10]
[[events]]
t = 12.0
remove = "dropped"
[[events]]
t = 13.5
pointer = [0.60, -0.40, -0.15]
"""
PROTOCOL_TEXT = """name = "bench"
duration = {duration}
seed = 0
[[ramp]]
key = "attention.top_down.greenapple"
start = 0.0
step = 0.0
every = 2.0
"""


@dataclass(frozen=True)
class Overhead:
    """Tick times with and without logging, measured side by side."""

    bare_ms: float
    recorded_ms: float
    overhead_pct: float
    log_us: float
    session: Path


def logging_overhead(seconds: float = 16.0, block: int = 25, root: Path | None = None) -> Overhead:
    """Bare and recorded tick times over `seconds` of the scripted hand, blocks alternating ABBA.

    The overhead is the median over block pairs of recorded / bare time, which cancels the
    drift of a machine whose load changes; `log_us` is the time inside `session.log` alone."""
    root = root or Path(tempfile.mkdtemp(prefix="vcreature-bench-"))
    protocol_path = root / "bench.toml"
    protocol_path.write_text(PROTOCOL_TEXT.format(duration=seconds), encoding="utf-8")
    protocol = load_protocol(protocol_path)
    input_path = root / "bench-input.toml"
    input_path.write_text(INPUT_TEXT, encoding="utf-8")
    scenario = load_scenario(input_path)
    setup = setup_for(protocol, scenario)
    session = StudySession.start(root / "sessions", "B01", protocol, setup, "scenario", {"kind": "scenario"})
    recorded = build_runtime(setup, session.wrap(ScenarioDriver(scenario, setup.config.pointer.start)))
    bare = build_runtime(setup, ScheduledDriver(ScenarioDriver(scenario, setup.config.pointer.start),
                                                protocol.steps_for("B01")))
    ticks = round(seconds / setup.config.physics.control_dt)
    bare_times: list[float] = []
    rec_times: list[float] = []
    log_time = 0.0

    def run_bare(n: int) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            bare.tick()
        return (time.perf_counter() - t0) / n

    def run_recorded(n: int) -> float:
        nonlocal log_time
        t0 = time.perf_counter()
        for _ in range(n):
            snapshot = recorded.tick()
            t1 = time.perf_counter()
            session.log(snapshot, recorded.world.creature)
            log_time += time.perf_counter() - t1
        return (time.perf_counter() - t0) / n

    done = 0
    try:
        while done < ticks:
            n = min(block, ticks - done)
            if len(bare_times) % 2 == 0:
                bare_times.append(run_bare(n))
                rec_times.append(run_recorded(n))
            else:
                rec_times.append(run_recorded(n))
                bare_times.append(run_bare(n))
            done += n
        session.close()
    finally:
        bare.close()
        recorded.close()
    ratios = [r / b for r, b in zip(rec_times, bare_times, strict=True)]
    return Overhead(1e3 * statistics.median(bare_times), 1e3 * statistics.median(rec_times),
                    100.0 * (statistics.median(ratios) - 1.0), 1e6 * log_time / ticks, session.path)


@dataclass(frozen=True)
class FrameOverhead:
    """Median frame times of the window with and without a session logging every tick."""

    bare_ms: float
    logged_ms: float
    overhead_pct: float
    size: tuple[int, int]


def window_overhead(seconds: float = 20.0, block: float = 0.5, size: tuple[int, int] = (960, 540),
                    root: Path | None = None) -> FrameOverhead:
    """Frame time with and without logging over `seconds`, blocks of `block` s alternating ABBA."""
    from app.host.start import local_sim, study_config
    from app.study.live import StudySpec
    from app.window.app import ExhibitApp, Options
    from app.window.backends import NullWindow

    root = root or Path(tempfile.mkdtemp(prefix="vcreature-bench-"))
    protocol_path = root / "window.toml"
    protocol_path.write_text(PROTOCOL_TEXT.format(duration=10 * seconds), encoding="utf-8")
    spec = StudySpec("B02", str(protocol_path), str(root / "sessions"))
    config = study_config(spec)
    bare, logged = local_sim(config), local_sim(config, study=spec)
    window = NullWindow(size)
    app = ExhibitApp(bare, window, Options(hint=False))
    times: dict[str, list[float]] = {"bare": [], "logged": []}
    try:
        for k in range(max(2, round(seconds / block))):
            name = "bare" if k % 4 in (0, 3) else "logged"  # A B B A A B B A ...
            sim = bare if name == "bare" else logged
            app.sim, app.mouse = sim, sim.mouse
            app.frame_times = []
            app.options.max_seconds = block
            app.run()
            times[name].append(statistics.median(app.frame_times[1:]))
    finally:
        app.close()
        bare.close()
        logged.close()
    pairs = [g / b for g, b in zip(times["logged"], times["bare"], strict=False)]
    return FrameOverhead(1e3 * statistics.median(times["bare"]), 1e3 * statistics.median(times["logged"]),
                         100.0 * (statistics.median(pairs) - 1.0), size)


def replay_speed(session: Path) -> tuple[float, float]:
    """(plain replay, replay with --check) as multiples of real time."""
    replay = Replay.open(session)
    simulated = replay.ticks * replay.setup.config.physics.control_dt
    t0 = time.perf_counter()
    for _ in replay.run():
        pass
    plain = simulated / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    _, mismatch = check(session)
    checked = simulated / (time.perf_counter() - t0)
    if mismatch is not None:
        raise AssertionError(f"replay differs from the log at tick {mismatch.tick}: {mismatch.what}")
    return plain, checked


def main() -> int:
    """Print the figures."""
    o = logging_overhead()
    plain, checked = replay_speed(o.session)
    print("session logging (scripted hand, 16 s, blocks of 25 ticks alternating with a bare runtime, same run):")
    print(f"  tick without logging   {o.bare_ms:7.3f} ms   ({20.0 / o.bare_ms:.2f}x real time: the ceiling for replay)")
    print(f"  tick with logging      {o.recorded_ms:7.3f} ms")
    print(f"  overhead               {o.overhead_pct:+7.1f} %   (median of block pairs; target <= +5 %)")
    share = 100 * o.log_us / (1e3 * o.bare_ms)
    print(f"  time in session.log    {o.log_us:7.0f} us per tick ({share:.1f} % of a bare tick)")
    print("headless replay of the recorded session:")
    print(f"  replay                 {plain:7.2f}x real time  (target >= 2x)")
    print(f"  replay --check         {checked:7.2f}x real time")
    try:
        f = window_overhead()
    except RenderUnavailable as error:
        print(f"window frame time with logging: not measured ({error})")
        return 0
    print(f"exhibit window frame time, {f.size[0]}x{f.size[1]} EGL offscreen, runtime in the window's process:")
    print(f"  frame without logging  {f.bare_ms:7.2f} ms")
    print(f"  frame with logging     {f.logged_ms:7.2f} ms")
    print(f"  overhead               {f.overhead_pct:+7.1f} %   (median of block pairs; target <= +5 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
