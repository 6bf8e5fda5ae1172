"""Reaching movement controller: minimum-jerk paths of the palms towards the focus.

The nearer hand reaches (both when the target is near the midline).  A path is planned
from the palm's current position to a point `grasp_offset` short of the target, clamped to
the arm's length; a target farther than the arm's length plus `lean_distance` is not reached
for at all; it is re-planned from the current state when the target moves by more
than `replan_distance`, and not while the target moves faster than `wait_speed`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import ReachConfig
from app.motion.trajectory import min_jerk
from app.world.body import Creature
from app.world.state import WorldState

HANDS = ("left", "right")
#: Targets closer than this to the midline (|y|, m) are reached with both hands.
BOTH_HANDS_WITHIN = 0.07
#: After a path has ended, a palm this far (m) from the aim starts a fresh path from where it is.
REPLAN_FROM_PALM = 0.05


@dataclass
class Plan:
    """One hand's minimum-jerk path."""

    start: np.ndarray
    delta: np.ndarray
    t0: float
    duration: float
    aim: np.ndarray

    def done(self, t: float) -> bool:
        """Whether the path has been run to its end."""
        return t >= self.t0 + self.duration

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired palm position and velocity (3,) at time t."""
        fraction, rate = min_jerk((t - self.t0) / self.duration)
        return self.start + self.delta * fraction, self.delta * rate / self.duration


class Reach:
    """Keeps each hand's plan between control ticks."""

    def __init__(self, creature: Creature, config: ReachConfig) -> None:
        self.config = config
        self.palm_rows = {h: creature.part_link[f"hand_{h}"] + 1 for h in HANDS}
        self.shoulder_rows = {h: creature.part_link[f"upper_arm_{h}"] + 1 for h in HANDS}
        self.plans: dict[str, Plan] = {}
        self.last_target: np.ndarray | None = None
        self.last_t = 0.0
        self.speed = 1.0  # how quickly it reaches, over the configured speed (the mood sets it)

    def palms(self, state: WorldState) -> dict[str, np.ndarray]:
        """Palm centres (3,) of both hands."""
        return {h: state.link_com[r] for h, r in self.palm_rows.items()}

    def update(self, t: float, state: WorldState, target: np.ndarray | None,
               size: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Desired (position, velocity, final aim) per reaching hand; empty when not reaching."""
        if target is None:
            self.plans.clear()
            self.last_target = None
            return {}
        speed = 0.0
        if self.last_target is not None and t > self.last_t:
            speed = float(np.linalg.norm(target - self.last_target) / (t - self.last_t))
        self.last_target, self.last_t = target.copy(), t
        shoulders = {h: state.frame_pos[r] for h, r in self.shoulder_rows.items()}
        if abs(target[1]) < BOTH_HANDS_WITHIN:
            hands = HANDS
        else:
            hands = ("left",) if target[1] > 0 else ("right",)
        # Only what the arm can reach, with the little a lean adds: beyond that a hand would only
        # flail (the eyes and head still follow the target).
        limit = self.config.max_distance + self.config.lean_distance
        hands = tuple(h for h in hands
                      if np.linalg.norm(target - shoulders[h]) - size - self.config.grasp_offset <= limit)
        for hand in [h for h in self.plans if h not in hands]:
            del self.plans[hand]
        palms = self.palms(state)
        out = {}
        for hand in hands:
            aim = self._aim(shoulders[hand], target, size)
            plan = self.plans.get(hand)
            if plan is None or (plan.done(t) and np.linalg.norm(aim - palms[hand]) > REPLAN_FROM_PALM):
                plan = self.plans[hand] = self._plan(palms[hand], aim, t)
            elif np.linalg.norm(aim - plan.aim) > self.config.replan_distance and speed <= self.config.wait_speed:
                # Re-plan towards the moved target, keeping the progress already made.
                plan.aim, plan.delta = aim, aim - plan.start
                plan.duration = max(self._duration(plan.delta), t - plan.t0)
            out[hand] = (*plan.at(t), plan.aim)
        return out

    def _duration(self, delta: np.ndarray) -> float:
        return (self.config.duration_min + self.config.duration_per_m * float(np.linalg.norm(delta))) / self.speed

    def _plan(self, start: np.ndarray, aim: np.ndarray, t: float) -> Plan:
        return Plan(start.copy(), aim - start, t, self._duration(aim - start), aim)

    def _aim(self, shoulder: np.ndarray, target: np.ndarray, size: float) -> np.ndarray:
        """The point the palm goes to: short of the target's surface, within the arm's length."""
        offset = target - shoulder
        distance = float(np.linalg.norm(offset))
        direction = offset / max(distance, 1e-9)
        reach = min(distance - size - self.config.grasp_offset, self.config.max_distance)
        return shoulder + direction * max(reach, 0.0)
