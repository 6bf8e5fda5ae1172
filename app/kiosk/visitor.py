"""A simulated visitor for headless kiosk runs and soak tests: random, from the runtime's seeded generator.

Visitors arrive after exponentially distributed pauses, stay a while and do what people do
at the exhibit: wave the hand about, poke the creature, shake the hand in front of it, pick up
an apple and throw it.  Like the mouse, the visitor only moves the hand's target (and grabs
and releases); every tick it moves the hand it reports an `Input('move')`, as a window would.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.kiosk.idle import Input
from app.world.scene import POINTER, GrabError, World

#: Where a mouse can put the hand (the window's reach box, app/devices/mouse.py).
BOX_LOW = np.array([0.05, -0.6, -0.28])
BOX_HIGH = np.array([1.0, 0.6, 0.35])
GESTURES = ("wander", "poke", "shake", "throw")


@dataclass
class Segment:
    """Move the target linearly to `end` over `duration` s, optionally shaking, then do `action`."""

    duration: float
    end: np.ndarray | None  # None: stay where the hand is
    action: str = ""        # '', 'grab:<name>' or 'release'
    shake: float = 0.0      # m amplitude of a 3 Hz side-to-side shake


class RandomVisitor:
    """A Driver playing random visitors into the world."""

    def __init__(self, away_mean: float = 20.0, stay: tuple[float, float] = (5.0, 30.0),
                 first_arrival: float = 1.0) -> None:
        self.away_mean = away_mean
        self.stay = stay
        self.present = False
        self.arrive_at = first_arrival
        self.leave_at = 0.0
        self.target: np.ndarray | None = None
        self.plan: list[Segment] = []
        self._seg_start = 0.0
        self._seg_from: np.ndarray | None = None
        self.inputs: list[Input] = []
        self.visits = 0
        self.clock = 0.0  # the visitor's own time: a rebuilt runtime restarts its clock at 0
        self.gestures: dict[str, int] = dict.fromkeys(GESTURES, 0)

    def drain(self) -> list[Input]:
        """This frame's input events (and forget them)."""
        out, self.inputs = self.inputs, []
        return out

    def _apples(self, world: World) -> list[str]:
        return [n for n in world.object_names if world.thing(n).label not in ("table", POINTER)]

    def _position(self, world: World, name: str) -> np.ndarray:
        return world.pose(name)[0]

    def _gesture(self, world: World, rng: np.random.Generator, here: np.ndarray) -> list[Segment]:
        kind = GESTURES[int(rng.integers(len(GESTURES)))]
        apples = self._apples(world)
        if kind == "throw" and not apples:
            kind = "wander"
        self.gestures[kind] += 1
        if kind == "wander":
            return [Segment(float(rng.uniform(0.4, 1.5)), rng.uniform(BOX_LOW, BOX_HIGH)),
                    Segment(float(rng.uniform(0.0, 1.0)), None)]
        if kind == "poke":
            spot = np.array([0.03, rng.uniform(-0.12, 0.12), rng.uniform(-0.25, -0.02)])
            back = spot + np.array([0.25, 0.0, 0.0])
            return [Segment(0.8, back), Segment(0.5, spot), Segment(float(rng.uniform(0.2, 1.0)), None),
                    Segment(0.5, back)]
        if kind == "shake":
            where = np.array([rng.uniform(0.3, 0.6), rng.uniform(-0.3, 0.3), rng.uniform(-0.15, 0.1)])
            return [Segment(0.6, where), Segment(float(rng.uniform(1.0, 3.0)), where, shake=0.05)]
        name = apples[int(rng.integers(len(apples)))]
        apple = self._position(world, name)
        above = np.clip(apple + np.array([0.0, 0.0, 0.01]), BOX_LOW, BOX_HIGH)  # a mouse cannot leave the box
        lift = np.clip(apple + np.array([0.0, 0.0, 0.2]), BOX_LOW, BOX_HIGH)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        fling = np.clip(lift + 0.35 * np.array([math.cos(angle), math.sin(angle), 0.3]), BOX_LOW, BOX_HIGH)
        return [Segment(1.0, above), Segment(0.4, above, action=f"grab:{name}"), Segment(0.6, lift),
                Segment(0.12, fling, action="release"), Segment(0.5, None)]

    def _finish(self, segment: Segment, world: World) -> None:
        if segment.action.startswith("grab:"):
            name = segment.action[5:]
            try:
                world.grab(name)
            except (GrabError, KeyError):
                self.plan = [s for s in self.plan if s.action != "release"]  # missed: no throw
        elif segment.action == "release":
            world.release()

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Come, play, leave; move the hand's target for the coming tick."""
        dt = world.config.physics.control_dt
        t = self.clock
        self.clock += dt
        if self.target is None:
            self.target = np.asarray(world.config.pointer.start, dtype=float)
        if not self.present and t >= self.arrive_at:
            self.present, self.visits = True, self.visits + 1
            self.leave_at = t + float(rng.uniform(*self.stay))
        if self.present and t >= self.leave_at and not self.plan:
            world.release()
            self.present = False
            self.arrive_at = t + float(rng.exponential(self.away_mean))
        before = self.target.copy()
        if self.present:
            if not self.plan:
                self.plan = self._gesture(world, rng, self.target)
                self._seg_start, self._seg_from = t, self.target.copy()
            seg = self.plan[0]
            s = min((t + dt - self._seg_start) / seg.duration, 1.0)
            start = self._seg_from if self._seg_from is not None else self.target
            end = start if seg.end is None else seg.end
            self.target = start + (end - start) * s
            if seg.shake:
                self.target = self.target + np.array([0.0, seg.shake * math.sin(6 * math.pi * (t - self._seg_start)),
                                                      0.0])
            if s >= 1.0:
                self.plan.pop(0)
                self._finish(seg, world)
                self._seg_start, self._seg_from = t + dt, end.copy()
        velocity = (self.target - before) / dt
        world.set_pointer_target(self.target, velocity)
        if float(np.linalg.norm(velocity)) > 1e-6:
            self.inputs.append(Input("move"))
        return {}
