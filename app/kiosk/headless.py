"""The kiosk loop without a window: simulated visitors, as fast as the machine runs (soak tests).

`soak` plays `seconds` of simulated time through a `KioskController` whose visitor is
a `RandomVisitor` drawing from the runtime's seeded generator, one frame per control tick,
and returns a `SoakReport`: resets and how well each restored the scene, repairs, non-finite
states seen, and resident memory samples from /proc/self/statm.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.config import Config
from app.headless import run_headless
from app.kiosk.controller import FrameResult, KioskController
from app.kiosk.counters import Counters
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.notify import NullNotifier
from app.kiosk.visitor import RandomVisitor

log = logging.getLogger("vcreature.kiosk")
PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def resident_bytes() -> int:
    """This process's resident memory (Linux /proc/self/statm; 0 elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            return int(handle.read().split()[1]) * PAGE
    except (OSError, ValueError, IndexError):
        return 0


@dataclass
class SoakReport:
    """What a headless kiosk run saw."""

    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    ticks: int = 0
    visits: int = 0
    gestures: dict[str, int] = field(default_factory=dict)
    idle_resets: int = 0
    operator_resets: int = 0
    rebuilds: int = 0
    restores: list[tuple[float, float]] = field(default_factory=list)
    failed_restores: list[str] = field(default_factory=list)
    instability: list[str] = field(default_factory=list)
    non_finite_frames: int = 0
    rss: list[tuple[float, int]] = field(default_factory=list)   # (sim s, bytes)
    counters: dict[str, float] = field(default_factory=dict)
    watchdog_beats: int = 0

    def rss_growth(self, warmup: float) -> float:
        """Relative resident memory growth from the first sample after `warmup` s to the last."""
        after = [b for t, b in self.rss if t >= warmup]
        if len(after) < 2 or after[0] <= 0:
            return 0.0
        return (after[-1] - after[0]) / after[0]

    def lines(self, warmup: float) -> list[str]:
        """A human-readable summary."""
        worst_obj = max((o for o, _ in self.restores), default=0.0)
        worst_joint = max((j for _, j in self.restores), default=0.0)
        rss = [b for _, b in self.rss]
        return [
            f"simulated {self.sim_seconds:.0f} s in {self.wall_seconds:.0f} s wall "
            f"({self.sim_seconds / max(self.wall_seconds, 1e-9):.1f}x real time), {self.ticks} ticks",
            f"visitors {self.visits}, gestures {self.gestures}",
            f"idle resets {self.idle_resets}, rebuilds {self.rebuilds}, failed restores {len(self.failed_restores)}",
            f"worst restore: apple {worst_obj * 1000:.2f} mm from start, joint {worst_joint:.2f} deg from rest",
            f"instability events {len(self.instability)}: {self.instability[:5]}",
            f"non-finite frames {self.non_finite_frames}, watchdog pings {self.watchdog_beats}",
            f"resident memory {min(rss, default=0) / 2**20:.1f}-{max(rss, default=0) / 2**20:.1f} MiB, "
            f"growth after {warmup:.0f} s warm-up {100 * self.rss_growth(warmup):+.2f}%",
            "counters " + ", ".join(f"{k} {v:.0f}" for k, v in self.counters.items()),
        ]


def _finite(controller: KioskController) -> bool:
    s = controller.runtime.snapshot.state
    arrays = (s.obj_pos, s.obj_vel, s.link_com, s.lin_vel, s.ang_vel, s.ball_q, s.ball_w, s.hinge_q, s.hinge_w)
    return all(np.isfinite(a).all() for a in arrays)


def soak(config: Config, kiosk: KioskConfig, seconds: float, counters: Counters | None = None,
         visitor: RandomVisitor | None = None, notifier: NullNotifier | None = None, sample_every: float = 5.0,
         on_frame: Callable[[KioskController, FrameResult], None] | None = None) -> SoakReport:
    """Run the kiosk loop for `seconds` of simulated time with random visitors, one frame per tick
    (through the one headless loop, `app.headless.run_headless`)."""
    visitor = visitor or RandomVisitor()
    controller = KioskController(config, kiosk, visitor, counters=counters, notifier=notifier)
    report = SoakReport()
    start = time.perf_counter()
    next_sample = [0.0]

    def tick() -> None:
        controller.tick()
        if not _finite(controller):
            report.non_finite_frames += 1
        result = controller.frame(visitor.drain(), time.monotonic())
        report.ticks += 1
        if on_frame is not None:
            on_frame(controller, result)
        if controller.now >= next_sample[0]:
            report.rss.append((controller.now, resident_bytes()))
            next_sample[0] += sample_every

    try:
        run_headless(tick, lambda: controller.now >= seconds)
    finally:
        report.wall_seconds = time.perf_counter() - start
        report.sim_seconds = controller.now
        report.visits = visitor.visits
        report.gestures = dict(visitor.gestures)
        stats = controller.stats
        report.idle_resets, report.operator_resets, report.rebuilds = (stats.idle_resets, stats.operator_resets,
                                                                       stats.rebuilds)
        report.restores, report.failed_restores = list(stats.restores), list(stats.failed_restores)
        report.instability = list(stats.instability)
        report.watchdog_beats = controller.heartbeat.beats
        controller.close()
        if counters is not None:
            report.counters = counters.totals()
    return report
