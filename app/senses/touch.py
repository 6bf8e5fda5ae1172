"""Touch, Eq. 2: every contact on the creature's bodies, with a real pressure.

Pressure is the contact's normal force over an estimated contact area.  For a single contact
point the area comes from Hertz contact between the two surfaces' local radii (a box edge or
corner has the small `edge_radius`, a face is flat, spheres and capsules their radius), so a
sharp edge presses harder than a broad push of the same force.  Several points of one pair
(a face lying on a face) spread the force over the patch they span.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.config import AttentionConfig, Config, TouchConfig
from app.rotations import cross, dot, norm, quat_to_matrix, transposed_times
from app.rounding import rounded
from app.senses.items import Episode, Sense, SensedItems
from app.world.body import Creature, Shape
from app.world.state import WorldState

if TYPE_CHECKING:
    from app.senses.vision import LineOfSight

#: The kind of what is felt, in attention, traces and logs (its session events: touch_on, touch_off).
TOUCH = "touch"

#: Poisson's ratio of skin and apples, both nearly incompressible.
POISSON = 0.45
#: Radius standing in for a flat face in Hertz's formula: a patch no wider than a hand.
FLAT_RADIUS = 0.05
#: How close to a box face a point must be to lie on it (m).
ON_FACE = 2e-3


@dataclass(frozen=True)
class TouchPercept:
    """T of Eq. 2: one row per touching pair (creature part, other body), at the pair's peak
    over the control tick (the world keeps each pair's hardest step, so a 5 ms hit is felt).

    pressure, force (M,); position (M, 3) contact centre on the skin (world frame);
    other_pos (M, 3) the toucher's position r(s_other) (world frame); local (M, 3)
    q(s_vc)^-1 (r(s_other) - r(s_vc)), the toucher in the touched part's coordinates;
    at (M, 3) where the touch is, what the eyes turn to: the force-weighted contact point on the
    toucher's surface moved towards its centre by at most its bounding radius; resting (M,) bool: the toucher
    moves slower than `touch.resting_speed` there, so the creature made the touch itself (an arm
    lying on or brushing the table), nothing came at it; gripped (M,) bool: the player's hand
    holds that part (never resting, never the creature's own act, however slowly it leads).
    """

    parts: tuple[str, ...]
    others: tuple[str, ...]
    labels: tuple[str, ...]
    pressure: np.ndarray
    force: np.ndarray
    position: np.ndarray
    other_pos: np.ndarray
    local: np.ndarray
    at: np.ndarray
    resting: np.ndarray
    gripped: np.ndarray

    def items(self, config: AttentionConfig) -> SensedItems:
        """Every touching pair, drawing attention by its pressure (Eq. 6, k_P p), where the
        toucher is; a resting touch is the creature's own doing."""
        return SensedItems.of(TOUCH, self.others, self.labels, config.k_P * self.pressure, self.at,
                              parts=self.parts, resting=self.resting)

    def logged(self) -> dict[str, Any]:
        """The contacts: part, toucher, force (N) and pressure (Pa, to 0.1)."""
        return {"contacts": [{"part": p, "other": o, "force": rounded(f), "pressure": rounded(pr, 1)}
                             for p, o, f, pr in zip(self.parts, self.others, self.force, self.pressure,
                                                    strict=True)]}


def length(v: np.ndarray) -> float:
    """|v| of a vector (3,): numpy's norm (the square root of v.v), without its checks."""
    return math.sqrt(float(dot(v, v)))


def local_radius(shape: Shape, point_local: np.ndarray, edge_radius: float) -> float:
    """Curvature radius of a shape's surface at a point given in the shape's link frame."""
    if shape.kind in ("sphere", "capsule"):
        return shape.radius
    p = point_local - np.asarray(shape.offset)
    if shape.orientation != (0.0, 0.0, 0.0, 1.0):
        p = transposed_times(quat_to_matrix(np.asarray(shape.orientation)), p)
    near = np.abs(np.abs(p) - np.asarray(shape.half_extents)) < ON_FACE
    return edge_radius if int(near.sum()) >= 2 else np.inf


def hertz_area(force: float, r1: float, r2: float, e1: float, e2: float) -> float:
    """Contact area (m^2) of two elastic bodies of radii r1, r2 (inf = flat) pressed by force."""
    curvature = (0.0 if math.isinf(r1) else 1.0 / r1) + (0.0 if math.isinf(r2) else 1.0 / r2)
    radius = min(1.0 / curvature, FLAT_RADIUS) if curvature > 0 else FLAT_RADIUS
    modulus = 1.0 / ((1 - POISSON**2) / e1 + (1 - POISSON**2) / e2)
    a = (3.0 * force * radius / (4.0 * modulus)) ** (1.0 / 3.0)
    return float(np.pi * a * a)


def spanned_area(points: np.ndarray, normal: np.ndarray) -> float:
    """Area (m^2) of the polygon that contact points (K, 3) span across a normal (3,)."""
    if len(points) < 3:
        return 0.0
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= norm(u)
    v = np.cross(normal, u)
    flat = np.stack([dot(points - points.mean(0), u), dot(points - points.mean(0), v)], axis=1)
    order = np.argsort(np.arctan2(flat[:, 1], flat[:, 0]))
    x, y = flat[order, 0], flat[order, 1]
    return float(0.5 * abs(dot(x, np.roll(y, 1)) - dot(y, np.roll(x, 1))))


def feel(state: WorldState, creature: Creature, config: TouchConfig) -> TouchPercept:
    """Group the contacts on the creature by (part, other) and estimate each pair's pressure."""
    groups: dict[tuple[str, str], list] = defaultdict(list)
    for contact in state.contacts:
        groups[(contact.part, contact.other)].append(contact)
    edge = creature.spec.edge_radius
    skin = creature.spec.skin_modulus
    parts, others, labels = [], [], []
    pressure, force, position, other_pos, local, at, resting, gripped = [], [], [], [], [], [], [], []
    for (part, other), contacts in groups.items():
        row = creature.part_link[part] + 1
        rot, origin = state.frame_rot[row], state.frame_pos[row]
        oi = state.index(other)
        total = sum(c.force for c in contacts)
        points = np.asarray([c.position for c in contacts])
        weights = np.asarray([c.force for c in contacts]) / total
        centre = transposed_times(points, weights)
        strongest = max(contacts, key=lambda c: c.force)
        r_skin = local_radius(creature.shapes[part], transposed_times(rot, strongest.position - origin), edge)
        other_shape = state.obj_shapes[oi]
        r_other = other_shape.radius
        if other_shape.kind == "box":
            other_rot = quat_to_matrix(state.obj_orn[oi])
            seen = transposed_times(other_rot, strongest.other_position - state.obj_pos[oi])
            r_other = local_radius(other_shape, seen, edge)
        area = max(hertz_area(total, r_skin, r_other, skin, config.object_modulus),
                   spanned_area(points, strongest.normal))
        parts.append(part)
        others.append(other)
        labels.append(strongest.label)
        pressure.append(total / area)
        force.append(total)
        position.append(centre)
        other_pos.append(state.obj_pos[oi])
        local.append(transposed_times(rot, state.obj_pos[oi] - origin))
        # Where the touch is, as the eyes should see it: the toucher itself when it is small
        # (its centre lies within its radius of the contact: a hand, an apple), else the contact
        # point (a table's centre would be in the lap), so it does not jump between contacts.
        point = transposed_times(np.asarray([c.other_position for c in contacts]), weights)
        toward = state.obj_pos[oi] - point
        span = length(toward)
        at.append(point + toward * min(1.0, float(state.obj_radius[oi]) / max(span, 1e-9)))
        toucher = state.obj_vel[oi] + cross(state.obj_angvel[oi], centre - state.obj_pos[oi])
        held = any(c.gripped for c in contacts)
        gripped.append(held)
        resting.append(not held and length(toucher) < config.resting_speed)
    def rows(values: list) -> np.ndarray:
        return np.asarray(values, dtype=float).reshape(len(values), 3)

    return TouchPercept(tuple(parts), tuple(others), tuple(labels), np.asarray(pressure, float),
                        np.asarray(force, float), rows(position), rows(other_pos), rows(local), rows(at),
                        np.asarray(resting, dtype=bool), np.asarray(gripped, dtype=bool))


class Touch:
    """Touch at work for one creature: `feel` under the present `[touch]` tuning."""

    def __init__(self, creature: Creature, config: TouchConfig) -> None:
        self.creature = creature
        self.config = config

    def reconfigure(self, config: Config) -> None:
        """New `[touch]` tuning."""
        self.config = config.touch

    def sense(self, state: WorldState) -> TouchPercept:
        """This tick's touches."""
        return feel(state, self.creature, self.config)


def contact_episodes(line: Mapping[str, Any]) -> dict[tuple, Episode]:
    """A touch begins and ends per (part, toucher) pair: on the part, with the toucher, its force
    and pressure at onset."""
    return {(c["part"], c["other"]): (c["part"], {"other": c["other"], "force": c["force"],
                                                  "pressure": c["pressure"]}, {"other": c["other"]})
            for c in line["contacts"]}


def _touch(creature: Creature, config: Config, sight: LineOfSight | None) -> Touch:
    return Touch(creature, config.touch)


#: Touch in the registry of senses: the session log counts its contacts' onsets and ends.
TOUCH_SENSE = Sense(TOUCH, _touch, episodes=contact_episodes)
