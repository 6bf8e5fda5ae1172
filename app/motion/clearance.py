"""Arms that pass over the table's edge: IK rows lifting an arm segment that nears the near edge.

The creature sits with its elbows below the table top and its hands above it, so a forearm
swung forward over the table meets the table's near edge (x = `scene.table_x[0]`, z =
`scene.table_top`, along y).  Left to contact, the edge catches the forearm, the palm falls
behind its path, and the arm pushing on against the edge turns the soft trunk about its long
axis.  A person lifts the elbow over the edge instead: each segment (upper arm, forearm) of an
arm on its way out to something, whose skin comes within `ik.edge_clearance` + `ik.edge_band`
of the edge, gets one IK row moving its point nearest the edge away from it (and up, above the
table top), faded in over the band (so the row appears with no jolt), asking for `ik.edge_gain`
m/s per m into the band.  Arms resting, carrying or led by the visitor are left be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import IKConfig, SceneConfig
from app.rotations import dot, norm
from app.world.body import Creature
from app.world.state import WorldState

HANDS = ("left", "right")
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class EdgeRows:
    """The arm segments near the edge this tick, one row each.

    hands: the arm each belongs to; rows (P,) the link row (pybullet index + 1) of the segment;
    points (P, 3) its point nearest the edge; away (P, 3) the unit direction it is moved in (from
    the edge to that point in the x-z plane, turned halfway up above the table top); weight (P,)
    0..1 how far into the band; speed (P,) m/s wanted along `away`.
    """

    hands: tuple[str, ...]
    rows: np.ndarray
    points: np.ndarray
    away: np.ndarray
    weight: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True)
class _Segment:
    hand: str
    start: int   # link row whose frame origin is the segment's start (the joint)
    end: int     # link row whose frame origin is its end (the next joint)
    radius: float


class EdgeClearance:
    """Finds the arm segments near the table's near edge; `rows(state)` each control tick."""

    def __init__(self, creature: Creature, scene: SceneConfig, ik: IKConfig) -> None:
        self.edge_x, self.top = float(scene.table_x[0]), float(scene.table_top)
        self.y_range = (float(scene.table_y[0]), float(scene.table_y[1]))
        self.clearance, self.band, self.gain = ik.edge_clearance, ik.edge_band, ik.edge_gain
        by_name = {p.name: p for p in creature.parts}
        row = {name: link + 1 for name, link in creature.part_link.items()}
        self.segments = [
            _Segment(h, row[a], row[b], float(by_name[a].radius))
            for h in HANDS for a, b in ((f"upper_arm_{h}", f"lower_arm_{h}"), (f"lower_arm_{h}", f"hand_{h}"))]

    @property
    def enabled(self) -> bool:
        """Off where the band is zero (the paper's profile: its IK knew no table)."""
        return self.band > 0.0

    def rows(self, state: WorldState, arms: tuple[str, ...] = HANDS) -> EdgeRows:
        """The segments of `arms` ("left", "right") whose skin is within clearance + band of the edge."""
        hands, rows, points, away, weight, speed = [], [], [], [], [], []
        if self.enabled:
            for seg in (s for s in self.segments if s.hand in arms):
                p0, p1 = state.frame_pos[seg.start], state.frame_pos[seg.end]
                span = p1 - p0
                lever = np.array([self.edge_x - p0[0], self.top - p0[2]])
                along = np.array([span[0], span[2]])
                t = float(np.clip(dot(lever, along) / max(float(dot(along, along)), 1e-12), 0.0, 1.0))
                point = p0 + t * span
                if not self.y_range[0] <= point[1] <= self.y_range[1]:
                    continue
                off = np.array([point[0] - self.edge_x, 0.0, point[2] - self.top])
                distance = float(norm(off))
                depth = self.clearance + self.band - (distance - seg.radius)  # into the band, m
                if depth <= 0.0 or distance < 1e-9:
                    continue
                s = min(depth / self.band, 1.0)
                # Above the edge's height, away and up (halfway between): lifting widens the gap without
                # pulling the reach back, which "away" alone would do for a point just behind the edge.
                out = off / distance
                if point[2] > self.top:
                    out = out + UP
                    out /= norm(out)
                hands.append(seg.hand)
                rows.append(seg.start)
                points.append(point)
                away.append(out)
                weight.append(s * s * (3.0 - 2.0 * s))  # smoothstep: fades in with no kink
                speed.append(self.gain * depth)
        return EdgeRows(tuple(hands), np.asarray(rows, dtype=int), np.asarray(points, float).reshape(-1, 3),
                        np.asarray(away, float).reshape(-1, 3), np.asarray(weight, float),
                        np.asarray(speed, float))
