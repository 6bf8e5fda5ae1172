"""`make bench`: the headless core's figures, each a ratio or rate measured in one run.

- real-time factor of the full loop (physics + senses + attention + AI + controllers) with
  the creature, 3 apples and the hand;
- cost of everything that is not pybullet's stepSimulation, over the bare step of the same
  scene in the same run;
- senses + attention + AI for 200 sensed objects, as a share of one control period: the
  paper's model (no lines of sight, no memory) and the default profile's (vision rays from both
  eyes, working memory, prediction and habituation), each alone, with the median share of
  each part of it (reading the world, vision, touch, attention, the character AI).  Each is
  given with and without reading the world (`World.read_state`): that read is the world's
  snapshot of the tick, which the renderer, the trace and the session log take too, so it is
  paid whether or not anything senses it; what the creature's mind adds is the figure without.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from app.config import ObjectSpec, load_config
from app.runtime import Runtime
from app.settings import SettingsError
from app.world.scene import SpawnError

#: Draws per object before the bench gives up finding it a free place (a few are ever needed).
PLACE_TRIES = 100


def _scene() -> tuple[ObjectSpec, ...]:
    return (ObjectSpec("redapple", (0.40, 0.15, -0.26)), ObjectSpec("greenapple", (0.40, -0.15, -0.26)),
            ObjectSpec("redapple", (0.55, 0.0, -0.26)))


def full_loop(seconds: float = 10.0, profile: str | None = None) -> tuple[float, float]:
    """(real-time factor, non-step overhead / bare step) over `seconds` simulated, with the
    default profile or the named one laid over it (e.g. a file that sets 1 kHz physics)."""
    config = load_config(profile)
    runtime = Runtime(config, _scene())
    ticks = int(seconds / config.physics.control_dt)
    for _ in range(25):  # settle
        runtime.tick()
    step_time = 0.0
    physics = runtime.physics
    original = physics.step

    def timed_step() -> None:
        nonlocal step_time
        t0 = time.perf_counter()
        original()
        step_time += time.perf_counter() - t0

    physics.step = timed_step  # type: ignore[method-assign]
    start = time.perf_counter()
    for _ in range(ticks):
        runtime.tick()
    wall = time.perf_counter() - start
    runtime.close()
    return seconds / wall, (wall - step_time) / step_time


#: The parts of the 200-object figure, in the order a tick runs them.
PARTS = ("world read", "senses", "attention", "mind")


#: The totals of the 200-object figure: every part, and every part but the world read, in wall
#: time (the figure) and in the bench thread's CPU time (the same on a quiet core; on a busy
#: machine it leaves out the time other processes take the core, so runs there compare).
TOTALS = ("with world read", "without world read", "with world read, CPU time", "without world read, CPU time")


def senses_share(n_objects: int = 200, profile: str | None = None) -> float:
    """World read + senses + attention + AI time for n objects, over one control period (the
    profile's vision and attention: rays and memory with the default, neither with `paper`)."""
    return senses_parts(n_objects, profile)[0][TOTALS[0]]


def senses_parts(n_objects: int = 200, profile: str | None = None) -> tuple[dict[str, float], dict[str, float]]:
    """The median share of each of `TOTALS` and of each of its `PARTS`, from the same ticks."""
    config = load_config(profile)
    runtime = Runtime(config, ())
    rng = np.random.default_rng(0)
    for _ in range(n_objects):
        for _ in range(PLACE_TRIES):  # a point inside the creature, the table or another apple: draw again
            position = (float(rng.uniform(0.15, 0.75)), float(rng.uniform(-0.45, 0.45)), float(rng.uniform(-0.25, 0.3)))
            try:
                runtime.world.spawn("greenapple", position)
                break
            except SpawnError:
                continue
        else:
            raise RuntimeError(f"no room for {n_objects} apples above the table")
    agent = runtime.agent
    samples = []
    wall, cpu = time.perf_counter, time.thread_time

    def clock() -> tuple[float, float]:
        return wall(), cpu()

    for _ in range(30):
        runtime.tick()
        t0 = clock()
        state = runtime.world.read_state(runtime.clock.t, runtime.clock.step)
        t1 = clock()
        percepts = agent.sense(state)  # every registered sense (vision's rays, touch)
        t2 = clock()
        attention = agent.attention.update(state.t + 1e-3, percepts, agent.mind.interests)
        t3 = clock()
        agent.mind.decide(attention)
        samples.append((t0, t1, t2, t3, clock()))
    runtime.close()
    marks = np.asarray(samples)  # (ticks, 5 marks, wall and CPU)
    period = config.physics.control_dt

    def share(first: int, last: int, kind: int = 0) -> float:
        return float(np.median(marks[:, last, kind] - marks[:, first, kind])) / period

    parts = {name: share(k, k + 1) for k, name in enumerate(PARTS)}
    totals = dict(zip(TOTALS, (share(0, 4), share(1, 4), share(0, 4, 1), share(1, 4, 1)), strict=True))
    return totals, parts


def main(argv: list[str] | None = None) -> None:
    """Print the figures with their targets (the loop figures are medians of three runs);
    `--only objects` measures just the 200-object figures (a few seconds, not minutes)."""
    parser = argparse.ArgumentParser(prog="python -m app.entry.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("loop", "objects"), default=None,
                        help="measure only the full loop's figures or only the 200-object ones")
    parser.add_argument("--profile", default=None,
                        help="profile (name or .toml file) laid over default.toml for the full loop")
    args = parser.parse_args(argv)
    try:
        load_config(args.profile)  # a bad profile is one line and exit 2, before any figure
    except SettingsError as error:
        print(f"bench: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    cores = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(cores)})  # the figures are for one core
    if args.only != "objects":
        runs = [full_loop(5.0, args.profile) for _ in range(3)]
        rtf = float(np.median([r for r, _ in runs]))
        overhead = float(np.median([o for _, o in runs]))
    if args.only != "loop":
        paper_share, paper_parts = senses_parts(profile="paper")
        share, parts = senses_parts()
    os.sched_setaffinity(0, cores)
    if args.only != "objects":
        print(f"full headless loop real-time factor: {rtf:6.2f}x   (target >= 2x)")
        print(f"non-step cost / bare step:           {overhead:6.3f}    (target <= 0.35)")
    if args.only == "loop":
        return
    print("senses+attention+AI, 200 objects, share of a control period (target <= 10%):")
    print(f"  {'':31s}{'paper.toml':>12s}  {'default (rays, memory)':>24s}")
    for name in TOTALS:
        print(f"  {name + ':':31s}{100 * paper_share[name]:11.2f}%  {100 * share[name]:23.2f}%")
    for name in PARTS:
        print(f"    {name + ':':29s}{100 * paper_parts[name]:11.2f}%  {100 * parts[name]:23.2f}%")


if __name__ == "__main__":
    main()
