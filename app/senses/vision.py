"""Vision, Eq. 1 and 3: the environment bodies inside the eyes' field of view.

Only environment bodies are seen (never the creature's own), only inside the cone of half
angle fov/2 around the mean gaze and within `max_range`; nothing behind the creature or out
of view reaches attention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import VisionConfig
from app.rotations import unit
from app.world.body import Creature
from app.world.state import WorldState


@dataclass(frozen=True)
class Eyes:
    """Where the eyes are and where they look: r_eye (3,), e_eye (3,) unit, per eye (2, 3)."""

    position: np.ndarray
    gaze: np.ndarray
    each_position: np.ndarray
    each_gaze: np.ndarray


@dataclass(frozen=True)
class VisualPercept:
    """V of Eq. 1: one row per visible body.  pos, vel, angvel (K, 3); orn (K, 4); radius (K,)
    its apparent size (the creature sees how big a thing is)."""

    eyes: Eyes
    names: tuple[str, ...]
    labels: tuple[str, ...]
    pos: np.ndarray
    orn: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    radius: np.ndarray


def eyes_of(state: WorldState, creature: Creature) -> Eyes:
    """The eyes' mean position and unit gaze (the eyeballs' local +x axes)."""
    rows = [creature.part_link["eye_left"] + 1, creature.part_link["eye_right"] + 1]
    each_pos = state.frame_pos[rows]
    each_gaze = state.frame_rot[rows][:, :, 0]
    return Eyes(each_pos.mean(axis=0), unit(each_gaze.sum(axis=0)), each_pos, each_gaze)


def see(state: WorldState, creature: Creature, config: VisionConfig) -> VisualPercept:
    """Eq. 3: keep the bodies whose direction from the eyes is within fov/2 of the gaze."""
    eyes = eyes_of(state, creature)
    offset = state.obj_pos - eyes.position
    distance = np.linalg.norm(offset, axis=1)
    cosine = (offset @ eyes.gaze) / np.maximum(distance, 1e-9)
    visible = (cosine >= np.cos(np.radians(config.fov_deg) / 2.0)) & (distance <= config.max_range)
    rows = np.flatnonzero(visible)
    return VisualPercept(
        eyes=eyes,
        names=tuple(state.names[i] for i in rows),
        labels=tuple(state.labels[i] for i in rows),
        pos=state.obj_pos[rows], orn=state.obj_orn[rows],
        vel=state.obj_vel[rows], angvel=state.obj_angvel[rows], radius=state.obj_radius[rows],
    )
