"""Grasping and handling: the hand that arrives at what the creature reaches for closes on it,
lifts it before the eyes, looks at it, and then eats it (edible labels) or puts it down.

The reach rule brings a palm to the focus; when the palm is within `hands.arrive_gap` of an
object's surface, or the paw touches it with its palm within `hands.touch_gap` (a free object,
or one the visitor holds out slower than `hands.offer_still_speed`), the hand closes
(the world's grasp constraint, its force limit ramped up over `hands.close_time`: the `grip` of
0 open .. 1 closed).  The handling then runs in stages, each a minimum-jerk path of every
holding palm that carries the object to a point:

    close -> lift (to `look_point`) -> look (`look_time`) -> mouth -> eat (bites) | put_down

An object big or heavy enough (`hands.both_hands_radius`, `both_hands_mass`: an apple) is held
in both hands: while it is lifted, looked at and brought to the mouth, the free hand comes to
its other side and closes on it too, and both carry it.  A second hand that arrives at the held
object grasps it too and carries it along.  The
handling's actions (grasp, grip, release, bite, eat) are carried out by the world after the
tick; it reads back what each hand holds from `WorldState.holding`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.config import Config
from app.mind import Decision
from app.motion.reach import HANDS, Plan
from app.rotations import dot, norm
from app.world.body import Creature
from app.world.state import WorldState

#: A carried object within this distance (m) of its stage's goal has arrived there.
ARRIVED_WITHIN = 0.04
#: A stage whose paths ended this long ago (s) goes on even if the object is not quite there.
SETTLE_AFTER = 0.5
#: Held objects are brought a little in front of the mouth's surface (m) past their radius.
MOUTH_CLEARANCE = 0.005
#: The joining hand's palm centre aims this far (m) beside the held object's surface: half a
#: palm's thickness and a little, inside `hands.arrive_gap`, so it closes as it gets there.
JOIN_CLEARANCE = 0.015
#: Which way (+y or -y) each hand lies from the midline: the side of the object it comes to.
SIDE = {"left": 1.0, "right": -1.0}
#: Stages in which a free hand comes to help hold the object (not while it is bitten or put down).
JOIN_STAGES = ("lift", "look", "mouth")


@dataclass(frozen=True)
class HandAction:
    """One thing the world is asked to do with a hand: grasp, grip, release, bite or eat."""

    kind: str
    hand: str | None = None
    name: str | None = None
    value: float = 0.0  # grasp/grip: the force limit (N); bite: the new radius (m)


@dataclass(frozen=True)
class Handling:
    """What the hands do this tick, beyond the reach rule.

    goals: per holding hand, the palm's (position, velocity, final aim), each (3,);
    look: where the eyes should look instead of the focus (3,), or None;
    grip: (left, right) 0 open .. 1 closed; stage: the handling stage or None."""

    goals: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    look: np.ndarray | None = None
    actions: tuple[HandAction, ...] = ()
    grip: tuple[float, float] = (0.0, 0.0)
    stage: str | None = None
    item: str | None = None


class Hands:
    """Keeps the grasps' closing, the handled object's stage and the palms' paths between ticks."""

    def __init__(self, creature: Creature, config: Config) -> None:
        self.config = config
        self.head_row = creature.part_link["head"] + 1
        head = next(p for p in creature.parts if p.name == "head")
        #: The mouth at rest (3,): food is brought here, not after a head that bends away from it.
        self.rest_mouth = np.asarray(head.com(), dtype=float) + np.asarray(config.hands.mouth_offset, dtype=float)
        self.closing: dict[str, float] = {}   # hand -> time the grasp started closing
        self.item: str | None = None          # the object being handled
        self.stage: str | None = None
        self.stage_t0 = 0.0
        self.picked_at = np.zeros(3)          # where the object was when first grasped
        self.radius0 = 0.0
        self.bites = 0
        self.plans: dict[str, Plan] = {}
        self.joining: dict[str, Plan] = {}      # a free hand's path to the held object's other side
        self.rest_until: dict[str, float] = {}  # name -> time before which it is not grasped again
        self.speed = 1.0                        # how quickly the arms move (the mood sets it)

    # ------------------------------------------------------------------------------------
    def update(self, t: float, state: WorldState, decision: Decision,
               palms: dict[str, np.ndarray]) -> Handling:
        """One control tick: start grasps, ramp grips, run the handling stages."""
        hc = self.config.hands
        actions: list[HandAction] = []
        holding = state.holding
        for hand in list(self.closing):
            if holding.get(hand) is None and t - self.closing[hand] > self.config.physics.control_dt * 1.5:
                del self.closing[hand]  # the grasp was lost (taken away, eaten)
        if hc.grasp:
            actions += self._start_grasps(t, state, decision, palms)
        grip = []
        for hand in HANDS:
            if hand in self.closing:
                g = min((t - self.closing[hand]) / hc.close_time, 1.0)
                if holding.get(hand) is not None:
                    actions.append(HandAction("grip", hand, holding[hand], g * hc.grip_force))
            else:
                g = 1.0 if holding.get(hand) is not None else 0.0
            grip.append(g)
        goals: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        look = None
        if self.item is not None:
            look, more = self._handle(t, state, palms, goals)
            actions += more
        return Handling(goals, look, tuple(actions), (grip[0], grip[1]), self.stage, self.item)

    def _start_grasps(self, t: float, state: WorldState, decision: Decision,
                      palms: dict[str, np.ndarray]) -> list[HandAction]:
        """A free palm that has arrived at the object the reach rule fired on closes on it."""
        name = decision.focus
        kinds = self.config.scene.kinds
        if not decision.reach or name is None or name not in state.names:
            return []
        i = state.index(name)
        if state.labels[i] not in kinds or self.put_down_lately(name, t):
            return []
        if self.item is not None:
            return []  # one hand handles one object; the other may come to it, but does not take it
        if self.stage in ("put_down",):
            return []
        out = []
        hc = self.config.hands
        # A paw touching an object it reaches for closes on it there: a free one it would push ahead
        # (its fingers come first), and one the visitor holds out still it would press on with its
        # fingertips, its palm 6 cm off and never within arrive_gap, bending its trunk back further
        # and further.  One the visitor is still bringing is taken at arrive_gap: closed on where the
        # fingers met it, it was pulled out of the paw by the hand moving on and closed on again.
        held_out = state.held != name or float(norm(state.obj_vel[i])) < hc.offer_still_speed
        touching = {c.part for c in state.contacts if c.other == name} if held_out else set()
        for hand in HANDS:
            if state.holding.get(hand) is not None or hand in self.closing:
                continue
            gap = float(norm(palms[hand] - state.obj_pos[i]) - state.obj_radius[i])
            if gap < hc.arrive_gap or (gap < hc.touch_gap and f"hand_{hand}" in touching):
                out.append(HandAction("grasp", hand, name, 1e-3))
                self.closing[hand] = t
                if self.item is None:
                    self.item, self.radius0, self.bites = name, float(state.obj_radius[i]), 0
                    self.picked_at = state.obj_pos[i].copy()
                    self._enter("close", t)
        return out

    def _enter(self, stage: str | None, t: float) -> None:
        self.stage, self.stage_t0 = stage, t
        self.plans.clear()
        self.joining.clear()

    def _finish(self) -> None:
        self.item = None
        self._enter(None, 0.0)

    def _handle(self, t: float, state: WorldState, palms: dict[str, np.ndarray],
                goals: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray | None, list[HandAction]]:
        """Carry the handled object through its stages; fills `goals`, returns the gaze target."""
        hc = self.config.hands
        name = self.item
        assert name is not None
        holders = [h for h in HANDS if state.holding.get(h) == name]
        in_world = name in state.names
        if not in_world or (not holders and not self.closing):
            self._finish()  # eaten, taken away, or slipped out of the hand
            return None, []
        i = state.index(name)
        obj = state.obj_pos[i]
        radius = float(state.obj_radius[i])
        elapsed = t - self.stage_t0
        actions: list[HandAction] = []
        edible = self.config.scene.kinds[state.labels[i]].edible
        if self.stage == "close":
            goal = None
            if elapsed >= hc.close_time:
                self._enter("lift", t)
        if self.stage == "lift":
            goal = np.asarray(hc.look_point, dtype=float)
            if self._arrived(t, obj, goal) or elapsed > hc.give_up_after:
                self._enter("look", t)
        if self.stage == "look":
            goal = np.asarray(hc.look_point, dtype=float)
            if t - self.stage_t0 >= hc.look_time:
                self._enter("mouth" if edible else "put_down", t)
        mouth, forward = self.mouth(state)
        at_mouth = self.rest_mouth + np.asarray([radius + MOUTH_CLEARANCE, 0.0, 0.0])
        if self.stage == "mouth":
            goal = at_mouth
            near = float(norm(obj - mouth)) - radius
            if near < hc.bite_gap:
                self._enter("eat", t)
            elif t - self.stage_t0 > hc.give_up_after:
                self._enter("eat" if near < 2.0 * hc.bite_gap else "put_down", t)
        if self.stage == "eat":
            goal = at_mouth
            interval = hc.eat_time / max(hc.bites - 1, 1)
            due = 1 + int((t - self.stage_t0) / interval + 1e-9)
            if due > self.bites:
                self.bites += 1
                if self.bites >= hc.bites:
                    actions.append(HandAction("eat", None, name))
                else:
                    left = (hc.bites - self.bites) / hc.bites
                    actions.append(HandAction("bite", None, name, self.radius0 * left ** (1.0 / 3.0)))
        if self.stage == "put_down":
            goal = self.picked_at + np.asarray([0.0, 0.0, hc.put_down_lift])
            if self._arrived(t, obj, goal) or t - self.stage_t0 > hc.give_up_after:
                for hand in holders:
                    actions.append(HandAction("release", hand, name))
                self.rest_until[name] = t + hc.regrasp_after
                self.closing.clear()
                self._finish()
                return goal, actions
        for hand in holders:
            goals[hand] = self._follow(hand, t, palms[hand], obj, goal)
        if self.stage in JOIN_STAGES and state.held != name and self._two_handed(state, i):
            actions += self._join(t, state, palms, obj, radius, goal, goals)
        if self.stage in ("mouth", "eat"):
            look = np.asarray(hc.look_point, dtype=float)  # too near to fixate: it looks past it
        elif self.stage == "put_down":
            look = goal
        else:
            look = obj.copy()
        return look, actions

    def _two_handed(self, state: WorldState, i: int) -> bool:
        """Whether object row i is big or heavy enough to be held in both hands."""
        hc = self.config.hands
        kind = self.config.scene.kinds[state.labels[i]]
        radius = float(state.obj_radius[i])
        return radius >= hc.both_hands_radius or kind.mass * (radius / kind.radius) ** 3 >= hc.both_hands_mass

    def _join(self, t: float, state: WorldState, palms: dict[str, np.ndarray], obj: np.ndarray, radius: float,
              goal: np.ndarray | None, goals: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
              ) -> list[HandAction]:
        """Bring each free hand to the held object's side towards it (where the object is going
        in this stage) and close it there once its palm is within ARRIVED_WITHIN of that side."""
        out = []
        for hand in HANDS:
            if state.holding.get(hand) is not None or hand in self.closing:
                continue
            beside = np.array([0.0, SIDE[hand] * (radius + JOIN_CLEARANCE), 0.0])
            if float(norm(palms[hand] - (obj + beside))) < ARRIVED_WITHIN:  # at its side, not under it
                out.append(HandAction("grasp", hand, self.item, 1e-3))
                self.closing[hand] = t
                self.joining.pop(hand, None)
                continue
            aim = (obj if goal is None else goal) + beside
            plan = self.joining.get(hand)
            if plan is None:
                rc = self.config.reach
                duration = (rc.duration_min + rc.duration_per_m * float(norm(aim - palms[hand]))) / self.speed
                plan = self.joining[hand] = Plan(palms[hand].copy(), aim - palms[hand], t, duration, aim)
            goals[hand] = (*plan.at(t), plan.aim)
        return out

    def _arrived(self, t: float, obj: np.ndarray, goal: np.ndarray) -> bool:
        """Every palm's path has ended, and the object is at the goal or has had time to settle."""
        if not self.plans or not all(p.done(t) for p in self.plans.values()):
            return False
        ended = max(p.t0 + p.duration for p in self.plans.values())
        return float(norm(obj - goal)) < ARRIVED_WITHIN or t > ended + SETTLE_AFTER

    def _follow(self, hand: str, t: float, palm: np.ndarray, obj: np.ndarray,
                goal: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The palm's minimum-jerk path, planned when the stage starts (or the hand joins), that
        carries the object to `goal` (None: stay where it is), keeping the grip's offset."""
        rc = self.config.reach
        plan = self.plans.get(hand)
        if plan is None:
            aim = palm.copy() if goal is None else goal + (palm - obj)
            delta = aim - palm
            duration = (rc.duration_min + rc.duration_per_m * float(norm(delta))) / self.speed
            plan = self.plans[hand] = Plan(palm.copy(), delta, t, duration, aim)
        position, velocity = plan.at(t)
        return position, velocity, plan.aim

    def put_down_lately(self, name: str | None, t: float) -> bool:
        """Whether `name` was put down less than `hands.regrasp_after` ago (it is not taken again yet)."""
        return name is not None and t < self.rest_until.get(name, -1.0)

    def mouth(self, state: WorldState) -> tuple[np.ndarray, np.ndarray]:
        """The mouth (3,) on the head's front and the head's forward axis (3,), world frame."""
        rot = state.frame_rot[self.head_row]
        centre = state.link_com[self.head_row]
        return centre + dot(rot, self.config.hands.mouth_offset), rot[:, 0]
