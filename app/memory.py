"""Working memory and a forward model: what the creature has sensed, where it expects it now,
and how much what it senses differs from what it expected.

Every object sensed (seen or felt) is remembered by name: its label, where it was, how it
moved and when it was last sensed.  A forward model predicts each remembered object's state:
in flight it falls (ballistic), on the table it rolls or slides to a stop, still it stays,
near the player's hand it moves with the hand, and the hand itself keeps its velocity for a
moment.  The prediction error of what is seen, beyond the error the object usually shows (a
shake is always a little off; a struck apple once), is its surprise.  An object no longer
sensed is recalled for `give_up` seconds at its predicted position.

Records are rows of arrays (in the order objects were first sensed), so a tick costs a few
vectorised operations however many objects there are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import MemoryConfig, SceneConfig
from app.forward_model import CARRIED, FLIGHT, HAND, STILL, TABLE, predict_rows
from app.senses.touch import TouchPercept
from app.senses.vision import VisualPercept

#: m: an object whose bottom is this close to the table top (or the floor) rests or rolls on it
ON_TABLE_GAP = 0.01


@dataclass(frozen=True)
class Recall:
    """Remembered objects not sensed now, still in attention: names, labels (M,); pos, vel (M, 3)
    predicted; radius (M,); weight (M,) the share of their interest they keep (fading to 0);
    rows (M,) their rows in the memory."""

    names: tuple[str, ...]
    labels: tuple[str, ...]
    pos: np.ndarray
    vel: np.ndarray
    radius: np.ndarray
    weight: np.ndarray
    rows: np.ndarray


class WorkingMemory:
    """The remembered objects and their forward model (state carried between ticks).

    Rows: names, labels (N,); pos, vel (N, 3); radius, seen_at, first_seen, error_mean,
    surprise (N,); mode (N,) int; is_hand, is_table (N,) bool."""

    def __init__(self, config: MemoryConfig, scene: SceneConfig) -> None:
        self.config = config
        self.scene = scene
        self.names: list[str] = []
        self.labels: list[str] = []
        self.row: dict[str, int] = {}
        self.pos = np.zeros((0, 3))
        self.vel = np.zeros((0, 3))
        self.radius = np.zeros(0)
        self.seen_at = np.zeros(0)
        self.first_seen = np.zeros(0)
        self.error_mean = np.zeros(0)
        self.surprise = np.zeros(0)
        self.mode = np.zeros(0, dtype=int)
        self.is_hand = np.zeros(0, dtype=bool)   # the player's hand (label "pointer")
        self.is_table = np.zeros(0, dtype=bool)  # the creature knows its table
        self._hand_vel = np.zeros(3)
        #: The table's top for the forward model: x0, x1, y0, y1 (m) and its height.
        self._table = np.array([*scene.table_x, *scene.table_y, scene.table_top], dtype=float)

    def _rows(self, names: tuple[str, ...], labels: tuple[str, ...], t: float) -> np.ndarray:
        """Rows of the named objects, adding the ones never sensed before."""
        known = self.row.__contains__
        new = [] if all(map(known, names)) else [(n, lab) for n, lab in zip(names, labels, strict=True)
                                                   if not known(n)]
        if new:
            k = len(new)
            for n, lab in new:
                self.row[n] = len(self.names)
                self.names.append(n)
                self.labels.append(lab)
            self.pos = np.concatenate([self.pos, np.zeros((k, 3))])
            self.vel = np.concatenate([self.vel, np.zeros((k, 3))])
            self.radius = np.concatenate([self.radius, np.zeros(k)])
            self.seen_at = np.concatenate([self.seen_at, np.full(k, t)])
            self.first_seen = np.concatenate([self.first_seen, np.full(k, t)])
            self.error_mean = np.concatenate([self.error_mean, np.zeros(k)])
            self.surprise = np.concatenate([self.surprise, np.zeros(k)])
            self.mode = np.concatenate([self.mode, np.full(k, -1)])  # -1: no prediction yet
            self.is_hand = np.concatenate([self.is_hand, [lab == "pointer" for _, lab in new]])
            self.is_table = np.concatenate([self.is_table, [lab == "table" for _, lab in new]])
        return self.rows_of(names)

    def rows_of(self, names: tuple[str, ...]) -> np.ndarray:
        """Rows (K,) of objects already remembered (KeyError for one never sensed)."""
        return np.fromiter(map(self.row.__getitem__, names), dtype=int, count=len(names))

    def _on_table(self, pos: np.ndarray, radius: np.ndarray) -> np.ndarray:
        scene = self.scene
        return ((scene.table_x[0] <= pos[:, 0]) & (pos[:, 0] <= scene.table_x[1])
                & (scene.table_y[0] <= pos[:, 1]) & (pos[:, 1] <= scene.table_y[1])
                & (np.abs(pos[:, 2] - radius - scene.table_top) < ON_TABLE_GAP))

    def _modes(self, rows: np.ndarray, hand: np.ndarray | None, hand_radius: float) -> np.ndarray:
        """The forward model's mode for each row from its latest state, (R,)."""
        pos, vel, radius = self.pos[rows], self.vel[rows], self.radius[rows]
        speed = np.linalg.norm(vel, axis=1)
        moving = speed >= self.config.still_speed
        on_floor = pos[:, 2] - radius <= self.scene.floor + ON_TABLE_GAP
        mode = np.where(self._on_table(pos, radius), np.where(moving, TABLE, STILL),
                        np.where(~moving & on_floor, STILL, FLIGHT))
        if hand is not None:
            near = np.linalg.norm(pos - hand, axis=1) < radius + hand_radius + self.config.contact_gap
            mode = np.where(near, CARRIED, mode)
        mode = np.where(self.is_hand[rows], HAND, mode)
        return np.where(self.is_table[rows], STILL, mode)  # the creature knows its table

    def predict(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The forward model (`app.forward_model`): (positions (R, 3), velocities (R, 3)) of
        rows `tau` (R,) seconds after each was last sensed."""
        p, v = self.pos[rows], self.vel[rows]
        if not len(rows):  # nothing remembered out of sight: the usual case, at no cost
            return p, v  # (fancy indexing made both copies already)
        config = self.config
        return predict_rows(p, v, self.mode[rows], self.radius[rows], np.asarray(tau, dtype=float),
                            self._hand_vel, config.hand_coast, config.table_deceleration,
                            self._table, self.scene.floor, ON_TABLE_GAP)

    def observe(self, t: float, visual: VisualPercept, touch: TouchPercept) -> tuple[np.ndarray, np.ndarray]:
        """Take this tick's percepts; returns (surprise (K,), novelty (K,)) for the visual rows:
        the prediction error above the usual error (m/s, decaying over `surprise_decay`) and
        the novelty of things first sensed lately (1 new, fading over `novelty_time`)."""
        config = self.config
        rows = self._rows(visual.names, visual.labels, t)
        known = self.mode[rows] >= 0
        hand_k = visual.names.index("pointer") if "pointer" in visual.names else -1
        if hand_k >= 0:
            self._hand_vel = visual.vel[hand_k].copy()
        dt = np.maximum(t - self.seen_at[rows], 0.0)
        if known.any():
            old = rows[known]
            expected = self.predict(old, dt[known])[1]
            error = np.linalg.norm(visual.vel[known] - expected, axis=1)
            keep = np.exp(-dt[known] / config.surprise_decay)
            jump = np.minimum(error - self.error_mean[old], config.surprise_cap)  # surprise saturates
            self.surprise[old] = np.maximum(np.maximum(jump, self.surprise[old] * keep), 0.0)
            mean_keep = np.exp(-dt[known] / config.expect_time)
            self.error_mean[old] = mean_keep * self.error_mean[old] + (1.0 - mean_keep) * error
        self.pos[rows], self.vel[rows], self.radius[rows], self.seen_at[rows] = \
            visual.pos, visual.vel, visual.radius, t
        hand = visual.pos[hand_k] if hand_k >= 0 else None
        self.mode[rows] = self._modes(rows, hand, float(visual.radius[hand_k]) if hand_k >= 0 else 0.0)
        novelty = np.exp(-(t - self.first_seen[rows]) / config.novelty_time)
        surprise = self.surprise[rows].copy()
        felt = [(n, lab, p) for n, lab, p in zip(touch.others, touch.labels, touch.other_pos, strict=True)
                if n not in visual.names]
        if felt:  # felt, not seen: it is where it touches, and stays there
            frows = self._rows(tuple(n for n, _, _ in felt), tuple(lab for _, lab, _ in felt), t)
            self.pos[frows] = [p for _, _, p in felt]
            self.vel[frows], self.seen_at[frows], self.mode[frows] = 0.0, t, STILL
        return surprise, novelty

    def recall(self, t: float) -> Recall:
        """The remembered objects not sensed at t and sensed less than `give_up` ago."""
        config = self.config
        age = t - self.seen_at
        rows = np.flatnonzero((age > 0.0) & (age < config.give_up) & (self.mode >= 0))
        pos, vel = self.predict(rows, age[rows])
        index = rows.tolist()
        return Recall(tuple(map(self.names.__getitem__, index)), tuple(map(self.labels.__getitem__, index)),
                      pos, vel, self.radius[rows].copy(), config.weight * (1.0 - age[rows] / config.give_up), rows)
