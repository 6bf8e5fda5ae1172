"""Vision, Eq. 1 and 3: the environment bodies inside the eyes' field of view that a line of
sight reaches.

Only environment bodies are seen (never the creature's own), only inside the cone of half
angle fov/2 around the mean gaze and within `max_range`; nothing behind the creature or out
of view reaches attention.  With `line_of_sight` on, rays from both eyes to a few points of
each body in the cone (its centre and points around it at `POINT_SPREAD` of its radius,
across the line of sight) decide how much of it is visible: the table, other objects, the
player's hand and the creature's own body block them.  A body no ray reaches is not seen;
the percept carries each seen body's visible fraction.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from app.config import AttentionConfig, Config, VisionConfig
from app.rotations import dot, norm, unit
from app.senses.items import Sense, SensedItems
from app.senses.vision_kernels import aim_points, flow
from app.world.body import Creature
from app.world.state import WorldState

#: The kind of what is seen, in attention, traces and logs.
VISUAL = "visual"

#: The off-centre sample points lie this share of the radius from the centre: well inside
#: the silhouette, so a ray to them grazes no edge of the body it aims at.
POINT_SPREAD = 0.7
_UP = np.array([0.0, 0.0, 1.0])
_FORWARD = np.array([1.0, 0.0, 0.0])


class LineOfSight(Protocol):
    """Ray tests in the world (`app.world.sight.RayCaster`)."""

    def reaches(self, starts: np.ndarray, ends: np.ndarray, targets: Sequence[str]) -> np.ndarray:
        """(R,) bool: does the ray from starts[r] to ends[r] first meet the body targets[r]?"""
        ...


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
    its apparent size (the creature sees how big a thing is); visible (K,) the share of its
    lines of sight that reach it, in (0, 1]."""

    eyes: Eyes
    names: tuple[str, ...]
    labels: tuple[str, ...]
    pos: np.ndarray
    orn: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    radius: np.ndarray
    visible: np.ndarray | None = None

    @property
    def fraction(self) -> np.ndarray:
        """The visible fraction per body, (K,) (all ones where nothing was ray tested)."""
        return self.visible if self.visible is not None else np.ones(len(self.names))

    def items(self, config: AttentionConfig) -> SensedItems:
        """Every seen body, drawing attention by its optical flow (Eq. 5): a body partly hidden
        still shows its whole motion."""
        pull = optical_flow(self.pos, self.vel, self.angvel, self.eyes.position, config)
        return SensedItems.of(VISUAL, self.names, self.labels, pull, self.pos, size=self.radius,
                              visible=self.fraction)

    def logged(self) -> dict[str, Any]:
        """Nothing beyond the attention items (and the gaze every trace line holds)."""
        return {}


def optical_flow(pos: np.ndarray, vel: np.ndarray, angvel: np.ndarray, eyes: np.ndarray,
                 config: AttentionConfig) -> np.ndarray:
    """Eq. 5 for bodies at pos (K, 3) moving with vel, angvel (K, 3), seen from eyes (3,): (K,),
    translational k_T |v - d(d.v)|, scaling k_S |d.v| and rotational k_R |d.omega|, with d the unit
    direction from the eyes."""
    return flow(pos, vel, angvel, eyes, config.k_T, config.k_S, config.k_R)


def eyes_of(state: WorldState, creature: Creature) -> Eyes:
    """The eyes' mean position and unit gaze (the eyeballs' local +x axes)."""
    rows = [creature.part_link["eye_left"] + 1, creature.part_link["eye_right"] + 1]
    each_pos = state.frame_pos[rows]
    each_gaze = state.frame_rot[rows][:, :, 0]
    return Eyes(each_pos.mean(axis=0), unit(each_gaze.sum(axis=0)), each_pos, each_gaze)


def in_view(state: WorldState, eyes: Eyes, config: VisionConfig) -> np.ndarray:
    """Eq. 3: rows of the bodies whose direction from the eyes is within fov/2 of the gaze."""
    offset = state.obj_pos - eyes.position
    distance = norm(offset)
    cosine = dot(offset, eyes.gaze) / np.maximum(distance, 1e-9)
    return np.flatnonzero((cosine >= np.cos(np.radians(config.fov_deg) / 2.0)) & (distance <= config.max_range))


def _picked(values: tuple[str, ...], rows: np.ndarray) -> tuple[str, ...]:
    """values[rows] of a tuple of names or labels, (K,) (one C-level pass, not a Python loop)."""
    return tuple(map(values.__getitem__, rows.tolist()))


def _percept(state: WorldState, eyes: Eyes, rows: np.ndarray, visible: np.ndarray | None) -> VisualPercept:
    return VisualPercept(
        eyes=eyes,
        names=_picked(state.names, rows),
        labels=_picked(state.labels, rows),
        pos=state.obj_pos[rows], orn=state.obj_orn[rows],
        vel=state.obj_vel[rows], angvel=state.obj_angvel[rows], radius=state.obj_radius[rows],
        visible=visible,
    )


def see(state: WorldState, creature: Creature, config: VisionConfig) -> VisualPercept:
    """Eq. 3 alone: every body in the cone is seen whole (the paper's vision)."""
    eyes = eyes_of(state, creature)
    rows = in_view(state, eyes, config)
    return _percept(state, eyes, rows, None)


@functools.cache
def _rim(count: int) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin (count - 1,) of the angles of `sample_points`' off-centre points, each
    taken once per count (the same scalar calls as per point, so the same values)."""
    angles = [2.0 * np.pi * k / (count - 1) for k in range(count - 1)]
    return np.array([np.cos(a) for a in angles]), np.array([np.sin(a) for a in angles])


def sample_points(centre: np.ndarray, radius: np.ndarray, eyes: np.ndarray, count: int) -> np.ndarray:
    """`count` points per body and eye, (K, E * count, 3), eye after eye: for each eye (E, 3) the
    centre, then count - 1 points evenly around it at POINT_SPREAD of its radius, on the disc
    facing that eye (first to its side); `vision_kernels.aim_points` works them out."""
    if count <= 1:
        return np.repeat(centre[:, None, :], len(eyes), axis=1)
    cos, sin = _rim(count)
    return aim_points(centre, radius, eyes, cos, sin, POINT_SPREAD, _UP, _FORWARD)


class Vision:
    """Eq. 1 and 3 with lines of sight.  Casts at most `config.max_rays` rays a tick: when the
    bodies in view need more, it tests them in turn and keeps each sample's latest answer, so a
    crowded scene costs the same and each sample is at most a few ticks old."""

    def __init__(self, creature: Creature, config: VisionConfig, sight: LineOfSight | None) -> None:
        self.creature = creature
        self.config = config
        self.sight = sight
        # The latest answers, (N, 2 * ray_points) bool, one row per object of the world's listing
        # `_listed` (all True for an object that was out of view last tick: not tested yet).
        self._answers = np.ones((0, 0), dtype=bool)
        self._listed: tuple[str, ...] = ()
        self._cursor = 0

    def reconfigure(self, config: Config) -> None:
        """New `[vision]` tuning; the latest ray answers carry on."""
        self.config = config.vision

    def sense(self, state: WorldState) -> VisualPercept:
        """`see`, as every sensor is asked."""
        return self.see(state)

    def _known(self, names: tuple[str, ...], per_body: int) -> np.ndarray:
        """The latest answers, (N, per_body), aligned with the world's `names` (N,): while the
        objects stay the same, last tick's array; when one comes or goes, each object keeps its
        row by name (a new one: all True).  A new `ray_points` starts every object afresh."""
        known = self._answers
        if names == self._listed and known.shape[1:] == (per_body,):
            return known
        aligned = np.ones((len(names), per_body), dtype=bool)
        if known.shape[1:] == (per_body,):
            row = {n: k for k, n in enumerate(self._listed)}
            for k, n in enumerate(names):
                if n in row:
                    aligned[k] = known[row[n]]
        return aligned

    def see(self, state: WorldState) -> VisualPercept:
        """The bodies in view that some line of sight from either eye reaches."""
        config = self.config
        if self.sight is None or not config.line_of_sight:
            return see(state, self.creature, config)
        eyes = eyes_of(state, self.creature)
        rows = in_view(state, eyes, config)
        count = config.ray_points
        per_body = 2 * count
        names = list(_picked(state.names, rows))
        total = len(rows) * per_body
        if total <= config.max_rays:
            chosen = np.arange(total)
        else:
            chosen = (self._cursor + np.arange(config.max_rays)) % total
            self._cursor = int((self._cursor + config.max_rays) % total)
        answers = self._known(state.names, per_body)[rows]  # a body not tested yet counts as seen
        body, sample = np.divmod(chosen, per_body)
        if len(chosen):
            # Sample points only for the bodies tested this tick (a few of 200 in a crowd).
            tested, local = np.unique(body, return_inverse=True)
            centre, radius = state.obj_pos[rows[tested]], state.obj_radius[rows[tested]]
            ends = sample_points(centre, radius, eyes.each_position, count)      # (T, 2*count, 3)
            starts = np.repeat(eyes.each_position, count, axis=0)                # (2*count, 3)
            answers[body, sample] = self.sight.reaches(
                starts[sample], ends[local, sample], [names[b] for b in body])
        latest = np.ones((len(state.names), per_body), dtype=bool)
        latest[rows] = answers
        self._answers, self._listed = latest, state.names
        fraction = answers.mean(axis=1) if names else np.zeros(0)
        seen = fraction > 0.0
        return _percept(state, eyes, rows[seen], fraction[seen])


def _vision(creature: Creature, config: Config, sight: LineOfSight | None) -> Vision:
    return Vision(creature, config.vision, sight)


#: Vision in the registry of senses: its items may be partly hidden, so traces log how much is seen.
VISION = Sense(VISUAL, _vision, partial=True)
