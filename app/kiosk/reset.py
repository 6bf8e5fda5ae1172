"""Putting the scene back the way it started, smoothly: apples and hand glide home, the body relaxes.

`InitialScene` is what the exhibit looked like at start-up (read from the first snapshot).
`SceneReset` is a Driver that, over `blend` seconds, releases any grasp and moves every apple
kinematically along a minimum-jerk path (with a small lift, collisions off so that nothing is
shoved on the way; the creature passes through the table meanwhile, so that a hand caught under
its edge comes home too) to its start pose, glides the hand's target home, and asks for config
changes that silence the creature's rules and strengthen its posture pull, so that the body
controller itself brings the body back to the rest pose.  Apples are then held at home for
`settle` seconds and until the caller has checked the result (`finish`); the creature touches
nothing until then.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.motion.trajectory import min_jerk
from app.world.scene import POINTER, World
from app.world.state import WorldState

log = logging.getLogger("vcreature.kiosk")

#: While resetting: no rule fires (nothing is looked at or reached for), the posture pull is
#: about eight times the default so the body is home within the blend, and the gaze relaxes at once.
RESET_OVERRIDES: Mapping[str, Any] = {
    "mind.t_look": 1e6,
    "mind.t_touch": 1e6,
    "ik.null_space_gain": 4.0,
    "gaze.rest_after": 0.1,
}
#: Height of the lift in the middle of an apple's path home (m): it floats over what lies on the table.
LIFT = 0.08
SCENERY = ("table", POINTER)


@dataclass(frozen=True)
class InitialScene:
    """Poses of the movable objects and the hand at start-up, and the rest joint pose."""

    labels: Mapping[str, str]               # name -> label of every movable object
    positions: Mapping[str, np.ndarray]     # name -> (3,)
    orientations: Mapping[str, np.ndarray]  # name -> (4,) quaternion x, y, z, w
    pointer: np.ndarray                     # (3,) where the hand starts
    link_com: np.ndarray                    # (L+1, 3) creature links at rest

    @classmethod
    def capture(cls, state: WorldState) -> InitialScene:
        """Read the start-up scene from the first snapshot."""
        movable = [i for i, label in enumerate(state.labels) if label not in SCENERY]
        names = [state.names[i] for i in movable]
        return cls(
            labels={state.names[i]: state.labels[i] for i in movable},
            positions={n: state.obj_pos[i].copy() for n, i in zip(names, movable, strict=True)},
            orientations={n: state.obj_orn[i].copy() for n, i in zip(names, movable, strict=True)},
            pointer=state.obj_pos[state.index(POINTER)].copy(),
            link_com=state.link_com.copy(),
        )

    def displacement(self, state: WorldState) -> float:
        """Largest distance of a start-up object from its start (inf if one is missing), m."""
        worst = 0.0
        for name, home in self.positions.items():
            try:
                worst = max(worst, float(np.linalg.norm(state.position(name) - home)))
            except KeyError:
                return float("inf")
        return worst

    def extra_objects(self, state: WorldState) -> list[str]:
        """Objects present now that were not there at start-up."""
        return [n for n, label in zip(state.names, state.labels, strict=True)
                if label not in SCENERY and n not in self.positions]


def joint_deviation_deg(state: WorldState) -> float:
    """Largest angle of any body joint from its rest pose (identity / zero), in degrees."""
    w = np.clip(np.abs(state.ball_q[:, 3]), 0.0, 1.0) if len(state.ball_q) else np.zeros(0)
    ball = np.degrees(2.0 * np.arccos(w)) if len(w) else np.zeros(0)
    hinge = np.degrees(np.abs(state.hinge_q))
    return float(max(np.max(ball, initial=0.0), np.max(hinge, initial=0.0)))


def restored(state: WorldState, initial: InitialScene, object_tolerance: float,
             joint_tolerance_deg: float) -> tuple[bool, str]:
    """Whether the scene is back in its start-up state, and if not, why."""
    moved = initial.displacement(state)
    if moved > object_tolerance:
        return False, f"an apple is {moved:.3f} m from its start (tolerance {object_tolerance} m)"
    extra = initial.extra_objects(state)
    if extra:
        return False, f"objects not in the start-up scene remain: {', '.join(extra)}"
    bent = joint_deviation_deg(state)
    if bent > joint_tolerance_deg:
        return False, f"a joint is {bent:.1f} deg from rest (tolerance {joint_tolerance_deg} deg)"
    return True, ""


def _slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions."""
    dot = float(np.dot(a, b))
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:
        q = a + s * (b - a)
    else:
        theta = np.arccos(dot)
        q = (np.sin((1 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)
    return q / np.linalg.norm(q)


class SceneReset:
    """A Driver that glides the scene back to `initial` over `blend` s, then holds it there."""

    def __init__(self, initial: InitialScene, blend: float, settle: float) -> None:
        self.initial = initial
        self.blend = blend
        self.settle = settle
        self.phase = "start"  # start -> glide -> settle -> hold -> done
        self._t0 = 0.0
        self._paths: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self._hand: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def overrides(self) -> Mapping[str, Any]:
        """Config keys the reset needs while it runs (none once it is done)."""
        return {} if self.phase == "done" else RESET_OVERRIDES

    @property
    def holding(self) -> bool:
        """True once everything is home and waiting for `finish`."""
        return self.phase == "hold"

    def held_for(self, t: float) -> float:
        """Seconds the scene has been held at home past the settle time (0 before)."""
        return max(t - self._t0 - self.blend - self.settle, 0.0) if self.phase == "hold" else 0.0

    def finish(self, world: World) -> None:
        """Let go of the held scene: the creature touches things again and may look and reach."""
        for name in self._paths:
            if name in world.object_names:
                world.set_collisions(name, True, scenery=False)
        world.set_collisions(world.pointer.name, True, scenery=False)
        world.set_creature_table_collisions(True)
        world.held_still = set()
        self.phase = "done"

    def _begin(self, t: float, world: World) -> None:
        world.release()
        for hand in ("left", "right"):
            world.hand_release(hand, "reset")  # the creature's own hands open too
        present = set(world.object_names)
        for name in list(world.object_names):
            if world.thing(name).label not in SCENERY and name not in self.initial.positions:
                world.remove(name)  # a spawned extra: not part of the start-up scene
        for name, label in self.initial.labels.items():
            if name not in present:  # lost: it reappears at home, held still while the rest glides
                world.spawn(label, self.initial.positions[name], name=name, clear=False)  # collisions off below
        world.held_still = set(self.initial.positions)  # the creature's hands leave them be meanwhile
        for name, home in self.initial.positions.items():
            pos, orn = world.pose(name)
            world.set_collisions(name, False)
            self._paths[name] = (pos, home, orn, self.initial.orientations[name])
        hand = world.hand_position()
        world.set_collisions(world.pointer.name, False)
        world.set_creature_table_collisions(False)
        self._hand = (hand, self.initial.pointer)
        self._t0 = t
        self.phase = "glide"
        log.info("scene reset: %d objects glide home over %.1f s", len(self._paths), self.blend)

    def _place(self, world: World, s: float) -> None:
        """Put every object at phase s of its path, with the path's velocity."""
        m, dm = min_jerk(s)
        bump, dbump = 4.0 * s * (1.0 - s), 4.0 * (1.0 - 2.0 * s)
        for name, (p0, p1, q0, q1) in self._paths.items():
            pos = p0 + (p1 - p0) * m
            vel = (p1 - p0) * dm / self.blend
            if s < 1.0:
                pos = pos + np.array([0.0, 0.0, LIFT * bump])
                vel = vel + np.array([0.0, 0.0, LIFT * dbump / self.blend])
            else:
                vel = np.zeros(3)
            world.move(name, pos.tolist(), _slerp(q0, q1, m).tolist(), vel.tolist())
        if self._hand is not None:
            h0, h1 = self._hand
            world.set_pointer_target(h0 + (h1 - h0) * m, (h1 - h0) * dm / self.blend if s < 1.0 else (0, 0, 0))

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Advance the glide; hold everything at home once there."""
        if self.phase == "done":
            return {}
        if self.phase == "start":
            self._begin(t, world)
        s = (t - self._t0) / self.blend
        if self.phase == "glide" and s >= 1.0:
            self._place(world, 1.0)
            # Apples and hand collide with the scenery again; with the creature only at `finish`,
            # once its body is home, so that nothing it passes on the way can trap a limb.
            for name in self._paths:
                world.set_collisions(name, True, creature=False)
            world.set_collisions(world.pointer.name, True, creature=False)
            world.stop(world.pointer.name)
            self.phase = "settle"
        elif self.phase == "glide":
            self._place(world, s)
        else:
            self._place(world, 1.0)
            if self.phase == "settle" and t - self._t0 >= self.blend + self.settle:
                self.phase = "hold"
        return {}
