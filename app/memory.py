"""Working memory and a forward model: what the creature has sensed, where it expects it now,
and how much what it senses differs from what it expected.

Every object sensed (seen or felt) is remembered by name: its label, where it was, how it
moved and when it was last sensed.  A forward model predicts each remembered object's state:
in flight it falls (ballistic), on the table it rolls or slides to a stop, still it stays,
near the player's hand it moves with the hand, and the hand itself keeps its velocity.  The
prediction error of what is seen, beyond the error the object usually shows (a shake is
always a little off a straight line; a struck apple once), is its surprise.  An object no
longer sensed is recalled for `give_up` seconds at its predicted position.

Arrays: one row per record, in the order objects were first sensed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import MemoryConfig, SceneConfig
from app.physics import GRAVITY
from app.senses.touch import TouchPercept
from app.senses.vision import VisualPercept

STILL, TABLE, FLIGHT, CARRIED, HAND = "still", "table", "flight", "carried", "hand"
#: m: an object whose bottom is this close to the table top rests or rolls on it
ON_TABLE_GAP = 0.01


@dataclass(frozen=True)
class Recall:
    """Remembered objects not sensed now, still in attention: names, labels (M,); pos (M, 3)
    predicted; radius (M,); weight (M,) the share of their interest they keep (fading to 0)."""

    names: tuple[str, ...]
    labels: tuple[str, ...]
    pos: np.ndarray
    radius: np.ndarray
    weight: np.ndarray


@dataclass
class _Record:
    label: str
    pos: np.ndarray
    vel: np.ndarray
    radius: float
    seen_at: float
    first_seen: float
    mode: str
    error_mean: float = 0.0
    surprise: float = 0.0


class WorkingMemory:
    """The remembered objects and their forward model (state carried between ticks)."""

    def __init__(self, config: MemoryConfig, scene: SceneConfig) -> None:
        self.config = config
        self.scene = scene
        self.records: dict[str, _Record] = {}
        self._t: float | None = None

    def _mode(self, name: str, label: str, pos: np.ndarray, vel: np.ndarray, radius: float,
              hand: np.ndarray | None, hand_radius: float) -> str:
        scene = self.scene
        if label == "pointer":
            return HAND
        if label == "table":  # the creature knows its table: it never moves
            return STILL
        if hand is not None and np.linalg.norm(pos - hand) < radius + hand_radius + self.config.contact_gap:
            return CARRIED
        on_table = (scene.table_x[0] <= pos[0] <= scene.table_x[1] and scene.table_y[0] <= pos[1] <= scene.table_y[1]
                    and abs(pos[2] - radius - scene.table_top) < ON_TABLE_GAP)
        if on_table:
            return TABLE if np.linalg.norm(vel) >= self.config.still_speed else STILL
        if np.linalg.norm(vel) < self.config.still_speed and pos[2] - radius <= scene.floor + ON_TABLE_GAP:
            return STILL
        return FLIGHT

    def predict(self, record: _Record, tau: float, hand_vel: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The forward model: (position (3,), velocity (3,)) `tau` seconds after the record."""
        p, v = record.pos, record.vel
        if record.mode == STILL:
            return p.copy(), np.zeros(3)
        if record.mode == HAND:
            return p + v * min(tau, self.config.hand_coast), v.copy()
        if record.mode == CARRIED:
            w = hand_vel if hand_vel is not None else v
            return p + w * min(tau, self.config.hand_coast), w.copy()
        if record.mode == TABLE:
            speed = float(np.linalg.norm(v[:2]))
            a = self.config.table_deceleration
            run = min(tau, speed / a) if a > 0 else tau
            direction = v[:2] / max(speed, 1e-9)
            moved = speed * run - 0.5 * a * run * run
            new_speed = max(speed - a * tau, 0.0)
            return (np.array([p[0] + direction[0] * moved, p[1] + direction[1] * moved, p[2]]),
                    np.array([direction[0] * new_speed, direction[1] * new_speed, 0.0]))
        g = np.array([0.0, 0.0, GRAVITY])
        pos, vel = p + v * tau + 0.5 * g * tau * tau, v + g * tau
        scene = self.scene
        over_table = scene.table_x[0] <= pos[0] <= scene.table_x[1] and scene.table_y[0] <= pos[1] <= scene.table_y[1]
        ground = (scene.table_top if over_table and p[2] - record.radius >= scene.table_top - ON_TABLE_GAP
                  else scene.floor) + record.radius
        if pos[2] < ground:  # it lands and stays there
            pos[2], vel = ground, np.zeros(3)
        return pos, vel

    def observe(self, t: float, visual: VisualPercept, touch: TouchPercept) -> tuple[np.ndarray, np.ndarray]:
        """Take this tick's percepts; returns (surprise (K,), novelty (K,)) for the visual rows:
        the prediction error above the usual error (m/s, decaying over `surprise_decay`) and
        the novelty of things first sensed lately (0..1, fading over `novelty_time`)."""
        config = self.config
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        hand_row = visual.names.index("pointer") if "pointer" in visual.names else -1
        hand = visual.pos[hand_row] if hand_row >= 0 else None
        hand_radius = float(visual.radius[hand_row]) if hand_row >= 0 else 0.0
        hand_record = self.records.get("pointer")
        hand_vel = visual.vel[hand_row] if hand_row >= 0 else (hand_record.vel if hand_record else None)
        keep = np.exp(-dt / config.surprise_decay) if dt > 0 else 1.0
        mean_keep = np.exp(-dt / config.expect_time) if dt > 0 else 1.0
        surprise = np.zeros(len(visual.names))
        novelty = np.zeros(len(visual.names))
        for k, name in enumerate(visual.names):
            pos, vel, radius = visual.pos[k], visual.vel[k], float(visual.radius[k])
            record = self.records.get(name)
            if record is None:
                mode = self._mode(name, visual.labels[k], pos, vel, radius, hand, hand_radius)
                record = _Record(visual.labels[k], pos.copy(), vel.copy(), radius, t, t, mode)
                self.records[name] = record
            else:
                _, expected = self.predict(record, t - record.seen_at, hand_vel)
                error = float(np.linalg.norm(vel - expected))
                record.surprise = max(error - record.error_mean, record.surprise * keep, 0.0)
                record.error_mean = mean_keep * record.error_mean + (1.0 - mean_keep) * error
                record.pos, record.vel, record.radius, record.seen_at = pos.copy(), vel.copy(), radius, t
                record.mode = self._mode(name, record.label, pos, vel, radius, hand, hand_radius)
            surprise[k] = record.surprise
            novelty[k] = np.exp(-(t - record.first_seen) / config.novelty_time)
        for name, label, pos in zip(touch.others, touch.labels, touch.other_pos, strict=True):
            record = self.records.get(name)
            if record is None:
                self.records[name] = _Record(label, pos.copy(), np.zeros(3), 0.0, t, t, STILL)
            elif record.seen_at < t:  # felt, not seen: it is where it touches, and stays there
                record.pos, record.vel, record.seen_at, record.mode = pos.copy(), np.zeros(3), t, STILL
        return surprise, novelty

    def recall(self, t: float) -> Recall:
        """The remembered objects not sensed at t and sensed less than `give_up` ago."""
        config = self.config
        hand = self.records.get("pointer")
        hand_vel = hand.vel if hand is not None else None
        rows = [(n, r) for n, r in self.records.items() if r.seen_at < t and t - r.seen_at < config.give_up]
        pos = np.empty((len(rows), 3))
        for i, (_, record) in enumerate(rows):
            pos[i] = self.predict(record, t - record.seen_at, hand_vel)[0]
        age = np.asarray([t - r.seen_at for _, r in rows])
        return Recall(tuple(n for n, _ in rows), tuple(r.label for _, r in rows), pos,
                      np.asarray([r.radius for _, r in rows]),
                      config.weight * (1.0 - age / config.give_up) if rows else np.zeros(0))
