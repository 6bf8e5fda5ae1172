"""Reaching movement controller: minimum-jerk paths of the palms towards the focus.

The nearer hand reaches (both, one to each side of it, when the target is near the midline
and not lying on the table: see `Reach._hands`).  A path is planned
from the palm's current position (arcing up by `arc_height` at mid-movement, over the table's
edge and down onto what it takes) to a point `grasp_offset` short of the target, clamped to
the arm's length; a target farther than the arm's length plus `lean_distance` is not reached
for at all; it is re-planned from the current state when the target moves by more
than `replan_distance`, and not while the target moves faster than `wait_speed`.

A palm passes over what it is not reaching for (`reach.clear_over`; 0 = off): an apple whose
footprint lies within `pass_width` of the straight path raises the path's arc (up to `max_arc`)
so the palm goes `clear_over` above its top, and an aim above such an apple (a visitor's hand
held over one) is lifted as high.  Without it a palm on its way to a hand hovering over an apple
swept the apple off the table (0.8 m/s), the palm lagging and sagging below its path.  What
lies at the target (within `pass_width` of its surface) is what the palm goes to, not in its way.

A target out of reach in front that it wants much (`reach.gesture`: top-down interest at least
`gesture_interest`, beyond arm + lean by `gesture_beyond`, within `gesture_range` and
`gesture_cone_deg` of straight ahead) gets a gesture instead: the nearer
hand is held out towards it, `gesture_reach` from the shoulder's rest position (fixed, so the
lean it brings cannot carry the aim further on), its fingers opening (`open_hands`).  Behind
or beside it, or far away, a target is only watched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import ReachConfig
from app.motion.trajectory import min_jerk
from app.rotations import norm
from app.world.body import Creature
from app.world.state import WorldState

HANDS = ("left", "right")
#: A target this close (m) above the table top lies on it: an apple's centre is 4 cm up, the
#: point touched on it lower; a visitor's hand held out over the table is 10 cm up or more.
ON_TABLE_HEIGHT = 0.06
#: After a path has ended, a palm this far (m) from the aim starts a fresh path from where it is.
REPLAN_FROM_PALM = 0.05
#: A target this much farther (m) from the last tick's is another one: its side is judged afresh
#: (a shaken hand moves at most 3 cm a tick).
NEW_TARGET_JUMP = 0.10
#: Fractions of a path (F,) at which it is checked for what lies under it: its ends left out, where
#: no arc lifts it (the start is where the palm is, and the aim is lifted on its own).
ARC_SAMPLES = np.linspace(0.1, 0.9, 17)


@dataclass
class Plan:
    """One hand's minimum-jerk path, raised by `arc` (m) at mid-movement (4 f (1 - f) of it at
    fraction f of the way: up with no jolt at either end)."""

    start: np.ndarray
    delta: np.ndarray
    t0: float
    duration: float
    aim: np.ndarray
    arc: float = 0.0

    def done(self, t: float) -> bool:
        """Whether the path has been run to its end."""
        return t >= self.t0 + self.duration

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired palm position and velocity (3,) at time t."""
        fraction, rate = min_jerk((t - self.t0) / self.duration)
        position = self.start + self.delta * fraction
        velocity = self.delta * rate / self.duration
        if self.arc:
            position[2] += self.arc * 4.0 * fraction * (1.0 - fraction)
            velocity[2] += self.arc * 4.0 * (1.0 - 2.0 * fraction) * rate / self.duration
        return position, velocity


class Reach:
    """Keeps each hand's plan between control ticks."""

    def __init__(self, creature: Creature, config: ReachConfig, kinds: tuple[str, ...], table_top: float) -> None:
        self.config = config
        self.table_top = table_top
        self.kinds = frozenset(kinds)  # the labels of the things a palm passes over (apples)
        self.palm_rows = {h: creature.part_link[f"hand_{h}"] + 1 for h in HANDS}
        self.shoulder_rows = {h: creature.part_link[f"upper_arm_{h}"] + 1 for h in HANDS}
        by_name = {p.name: p for p in creature.parts}
        #: The shoulders at rest (3,): where a gesture's aim is measured from.
        self.rest_shoulders = {h: np.asarray(by_name[f"upper_arm_{h}"].at, dtype=float) for h in HANDS}
        self.plans: dict[str, Plan] = {}
        self.gesturing: set[str] = set()            # hands held out towards a target out of reach
        self.openness = {h: 0.0 for h in HANDS}     # 0 relaxed .. 1 fingers stretched open
        self._open_t: float | None = None
        self.last_target: np.ndarray | None = None
        self.last_t = 0.0
        self.speed = 1.0  # how quickly it reaches, over the configured speed (the mood sets it)
        self.want = 1.0   # the top-down interest in what it reaches for (the agent sets it each tick)
        self.side = 0.0   # the target's y (m) smoothed over `side_smoothing`: which hands reach

    def palms(self, state: WorldState) -> dict[str, np.ndarray]:
        """Palm centres (3,) of both hands."""
        return {h: state.link_com[r] for h, r in self.palm_rows.items()}

    def update(self, t: float, state: WorldState, target: np.ndarray | None,
               size: float = 0.0) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Desired (position, velocity, final aim) per reaching hand; empty when not reaching."""
        if target is None:
            self.plans.clear()
            self.gesturing = set()
            self.last_target = None
            return {}
        speed = 0.0
        if self.last_target is not None and t > self.last_t:
            speed = float(norm(target - self.last_target) / (t - self.last_t))
        tau = self.config.side_smoothing
        if self.last_target is None or norm(target - self.last_target) > NEW_TARGET_JUMP or tau <= 0.0:
            self.side = float(target[1])  # another target (or no smoothing): judged as it is
        else:
            self.side += (float(target[1]) - self.side) * min(1.0, (t - self.last_t) / tau)
        self.last_target, self.last_t = target.copy(), t
        shoulders = {h: state.frame_pos[r] for h, r in self.shoulder_rows.items()}
        hands = self._hands(target)
        # Only what the arm can reach, with the little a lean adds: beyond that a hand would only
        # flail (the eyes and head still follow the target).
        limit = self.config.max_distance + self.config.lean_distance
        # Decided from the shoulders at rest, so the lean a gesture brings never turns it into a reach.
        gesture = self._gesture(target, size, limit)
        if gesture is not None:
            hands = (gesture[0],)
        else:  # a hand on its way keeps on a little farther (its own movement shifts the shoulder)
            hands = tuple(h for h in hands if norm(target - shoulders[h]) - size - self.config.grasp_offset
                          <= limit + (self.config.keep_beyond if h in self.plans else 0.0))
        self.gesturing = {gesture[0]} if gesture is not None else set()
        for hand in [h for h in self.plans if h not in hands]:
            del self.plans[hand]
        palms = self.palms(state)
        obstacles = self._obstacles(state, target, size)
        out = {}
        for hand in hands:
            if gesture is not None:
                aim = gesture[1]
            elif len(hands) == 2 and self.config.both_hands_apart > 0.0:
                aim = self._aim(shoulders[hand], self._beside(hand, target, size), 0.0)
            else:
                aim = self._aim(shoulders[hand], target, size)
            aim = self._over(aim, obstacles)
            plan = self.plans.get(hand)
            if plan is None or (plan.done(t) and norm(aim - palms[hand]) > REPLAN_FROM_PALM):
                plan = self.plans[hand] = self._plan(palms[hand], aim, t, obstacles)
            elif norm(aim - plan.aim) > self.config.replan_distance and speed <= self.config.wait_speed:
                # Re-plan towards the moved target, keeping the progress already made (and an arc
                # over what lies in the new path's way: raised, never lowered mid-path).
                plan.aim, plan.delta = aim, aim - plan.start
                plan.arc = max(plan.arc, self._arc_over(plan.start, aim, obstacles))
                plan.duration = max(self._duration(plan.delta), t - plan.t0)
            out[hand] = (*plan.at(t), plan.aim)
        return out

    def _hands(self, target: np.ndarray) -> tuple[str, ...]:
        """The hands that reach: both for a target within `both_hands_width` of the midline (the
        visitor's hand held out before it), the nearer one otherwise.  With `one_hand_on_table` a
        target lying on the table gets one hand wherever it is: two paws closing on an apple there
        met over it, both forearms on the table's edge, and pushed it or took 3-6 s; the nearer paw
        takes it in about a second and the other joins once it is lifted.  A hand already on its way
        keeps a target that crosses the midline by less than `both_hands_width` (its paw nudged the
        apple over): the other paw, starting from rest, caught its forearm on the table's edge.
        Both on their way keep on until the target is `both_hands_keep` farther out than that.  The
        side is where the target has been over `side_smoothing` s (`self.side`), not where it is this
        tick: a hand shaken across the band's edge is one held out beside it, not two by turns."""
        width = self.config.both_hands_width
        if len(self.plans) == 2:  # both on their way: kept a little farther out (no flicker on the band's edge)
            width += self.config.both_hands_keep
        middle = abs(self.side) < width
        on_table = self.config.one_hand_on_table and float(target[2]) - self.table_top < ON_TABLE_HEIGHT
        if middle and not on_table:
            return HANDS
        if middle and len(self.plans) == 1:
            return tuple(self.plans)
        return (self._nearer(),)

    def _nearer(self) -> str:
        """The hand on the side the target has been on (`self.side`): +y is the creature's left."""
        return "left" if self.side > 0.0 else "right"

    def _gesture(self, target: np.ndarray, size: float, limit: float) -> tuple[str, np.ndarray] | None:
        """(hand, palm aim (3,)) of an open hand held out towards a target out of reach in front,
        or None where the target is only watched (too near the edge of reach, too far, not in front)."""
        rc = self.config
        if not rc.gesture or self.want < rc.gesture_interest:
            return None
        hand = self._nearer()
        offset = target - self.rest_shoulders[hand]
        distance = float(norm(offset))
        ahead = np.degrees(np.arccos(np.clip(offset[0] / max(distance, 1e-9), -1.0, 1.0)))
        beyond = distance - size - rc.grasp_offset - limit
        if beyond < rc.gesture_beyond or distance > rc.gesture_range or ahead > rc.gesture_cone_deg:
            return None
        return hand, self.rest_shoulders[hand] + offset / distance * rc.gesture_reach

    def open_hands(self, t: float) -> dict[str, float]:
        """How far each hand's fingers are stretched open (0 relaxed .. 1 open) at time t: opening
        over `gesture_open_time` while the hand is held out, closing back as fast after."""
        step = 0.0 if self._open_t is None else max(t - self._open_t, 0.0) / self.config.gesture_open_time
        self._open_t = t
        for hand in HANDS:
            goal = 1.0 if hand in self.gesturing else 0.0
            now = self.openness[hand]
            self.openness[hand] = min(now + step, goal) if goal > now else max(now - step, goal)
        return dict(self.openness)

    def _duration(self, delta: np.ndarray) -> float:
        return (self.config.duration_min + self.config.duration_per_m * float(norm(delta))) / self.speed

    def _plan(self, start: np.ndarray, aim: np.ndarray, t: float,
              obstacles: tuple[np.ndarray, np.ndarray]) -> Plan:
        arc = max(self.config.arc_height, self._arc_over(start, aim, obstacles))
        return Plan(start.copy(), aim - start, t, self._duration(aim - start), aim, arc)

    def _obstacles(self, state: WorldState, target: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, 3) and radii (K,) of what the palm passes over this tick (none with
        `clear_over` 0): every object of `kinds` (apples) but the ones held (by the visitor or by
        its own hands) and the ones at the target, within `pass_width` of its surface (what the
        palm goes to, not what is in its way)."""
        if self.config.clear_over <= 0.0:
            return np.zeros((0, 3)), np.zeros(0)
        held = {state.held, *state.holding.values()}
        rows = [k for k, (name, label) in enumerate(zip(state.names, state.labels, strict=True))
                if label in self.kinds and name not in held]
        centres, radii = state.obj_pos[rows], state.obj_radius[rows]
        away = np.linalg.norm(centres - target, axis=1) - radii - size > self.config.pass_width
        return centres[away], radii[away]

    def _over(self, aim: np.ndarray, obstacles: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """`aim` (3,), raised to `clear_over` above the top of any obstacle under it."""
        centres, radii = obstacles
        if not len(radii):
            return aim
        under = np.linalg.norm(centres[:, :2] - aim[:2], axis=1) < radii + self.config.pass_width
        if not under.any():
            return aim
        top = float(np.max(centres[under, 2] + radii[under])) + self.config.clear_over
        return np.array([aim[0], aim[1], max(float(aim[2]), top)])

    def _arc_over(self, start: np.ndarray, aim: np.ndarray, obstacles: tuple[np.ndarray, np.ndarray]) -> float:
        """The arc (m) that takes a straight path from `start` to `aim` `clear_over` above every
        obstacle it passes within `pass_width` of, at most `max_arc` (0: none in the way)."""
        centres, radii = obstacles
        if not len(radii):
            return 0.0
        f = ARC_SAMPLES
        path = start + f[:, None] * (aim - start)                                       # (F, 3)
        flat = np.linalg.norm(path[:, None, :2] - centres[None, :, :2], axis=2)         # (F, K)
        lift = (centres[:, 2] + radii + self.config.clear_over)[None, :] - path[:, 2:3]  # (F, K)
        need = np.where((flat < radii + self.config.pass_width) & (lift > 0.0), lift, 0.0)
        arc = float(np.max(need / (4.0 * f * (1.0 - f))[:, None]))
        return min(arc, self.config.max_arc)

    def _beside(self, hand: str, target: np.ndarray, size: float) -> np.ndarray:
        """The point (3,) a palm reaching with the other for one target goes to: `both_hands_apart`
        beyond its surface on the palm's own side (+y left, -y right: the creature faces +x), so
        the two paws close on it from either side.  Aimed at one point they met there, crossed
        over and jostled (palms crossed on 40-60 % of the ticks, one pushed up into its face)."""
        side = 1.0 if hand == "left" else -1.0
        return target + np.array([0.0, side * (size + self.config.both_hands_apart), 0.0])

    def _aim(self, shoulder: np.ndarray, target: np.ndarray, size: float) -> np.ndarray:
        """The point the palm goes to: short of the target's surface, within the arm's length."""
        offset = target - shoulder
        distance = float(norm(offset))
        direction = offset / max(distance, 1e-9)
        reach = min(distance - size - self.config.grasp_offset, self.config.max_distance)
        return shoulder + direction * max(reach, 0.0)
