"""What the world looks like at one instant: the data that senses, motion and rendering read.

A `WorldState` is read from the simulation once per control tick and never changes; the
renderer draws from the latest one, so nothing outside the runtime touches pybullet.
Link arrays are indexed by pybullet link index + 1 (row 0 is the fixed waist).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.world.body import Shape


@dataclass(frozen=True)
class ContactReading:
    """One contact point on the creature's body, as the simulator reports it."""

    part: str              # the creature's body part touched
    link: int              # its pybullet link index (-1: waist)
    other: str             # name of the touching environment object
    label: str             # its label ("pointer", "redapple", ...)
    position: np.ndarray   # (3,) contact point on the creature's surface, world frame
    normal: np.ndarray     # (3,) unit normal, pointing from the other body into the creature
    force: float           # N: normal force
    other_position: np.ndarray  # (3,) contact point on the other body's surface, world frame
    gripped: bool = False  # the player's hand holds this part (a grip, not a bump or a rest)


@dataclass(frozen=True)
class WorldState:
    """The simulation at time `t`: creature links and joints, environment objects, contacts.

    Environment arrays are aligned with `names`/`labels`:
    obj_pos, obj_vel, obj_angvel (N, 3); obj_orn (N, 4) quaternions (x, y, z, w);
    obj_radius (N,) the bounding radius of each object; obj_shapes their collision shapes.
    Creature arrays: link_com, frame_pos, lin_vel, ang_vel (L+1, 3); frame_rot (L+1, 3, 3).
    Joints, in `Creature.joints` order within each kind: ball_q (B, 4) quaternions and
    ball_w (B, 3) angular velocities in the child frame; hinge_q, hinge_w (H,) angles and
    rates; eye_q, eye_w (4,) the eye hinges' angles and rates (yaw_l, pitch_l, yaw_r, pitch_r).
    """

    t: float
    step: int
    names: tuple[str, ...]
    labels: tuple[str, ...]
    obj_pos: np.ndarray
    obj_orn: np.ndarray
    obj_vel: np.ndarray
    obj_angvel: np.ndarray
    obj_radius: np.ndarray
    obj_shapes: tuple[Shape, ...]
    link_com: np.ndarray
    frame_pos: np.ndarray
    frame_rot: np.ndarray
    lin_vel: np.ndarray
    ang_vel: np.ndarray
    ball_q: np.ndarray
    ball_w: np.ndarray
    hinge_q: np.ndarray
    hinge_w: np.ndarray
    eye_q: np.ndarray
    eye_w: np.ndarray
    contacts: tuple[ContactReading, ...]
    pointer_target: np.ndarray  # (3,) where the input wants the hand
    pointer_force: np.ndarray   # (3,) coupling force on the hand (the device gets minus this)
    held: str | None            # the object (or body part) the player's hand is holding, if any
    #: What the creature's hands hold: {"left": name or None, "right": name or None}.
    holding: Mapping[str, str | None] = field(default_factory=lambda: {"left": None, "right": None})
    #: What happened in the world since the last state: (kind, subject, detail) per event
    #: (grasp, let_go, bite, eat, taken, return).
    events: tuple[tuple[str, str | None, Mapping[str, Any]], ...] = ()

    def index(self, name: str) -> int:
        """Row of the named environment object (KeyError if it is not in the world)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def position(self, name: str) -> np.ndarray:
        """Position (3,) of the named environment object."""
        return self.obj_pos[self.index(name)]
