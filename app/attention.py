"""Attention, Eq. 4 to 7: bottom-up salience of every sensed item plus the character's
top-down interest; the focus is the argmax.

Visual items (Eq. 5) draw attention by their optical flow: translational k_T |v - d(d.v)|,
scaling k_S |d.v| and rotational k_R |d.omega|, with d the unit direction from the eyes.
Touch items (Eq. 6) by pressure, k_P p.  Every item also gets the top-down attention the
character AI gives its label.  Everything is vectorised over the items.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from app.config import AttentionConfig
from app.senses.touch import TouchPercept
from app.senses.vision import VisualPercept

VISUAL, TOUCH = "visual", "touch"


@dataclass(frozen=True)
class AttentionState:
    """Every sensed item with its attention; `focus` indexes the winner (-1: nothing sensed).

    names, kinds, parts ("" for visual items), labels: (K,) tuples;
    a_bot, a_top (K,); target (K, 3) where the item is (the seen body, or the toucher);
    size (K,) the item's bounding radius as seen (0 for touches);
    visible (K,) the visible fraction of a visual item (1 for other kinds);
    familiarity (K,) 0 new ... 1 fully habituated; surprise (K,) the part of a_bot that
    prediction error and novelty add (both all zeros where memory is off).
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    parts: tuple[str, ...]
    labels: tuple[str, ...]
    a_bot: np.ndarray
    a_top: np.ndarray
    target: np.ndarray
    size: np.ndarray
    focus: int
    visible: np.ndarray | None = None
    familiarity: np.ndarray | None = None
    surprise: np.ndarray | None = None

    def column(self, name: str) -> np.ndarray:
        """visible, familiarity or surprise per item, (K,), with its default where unset."""
        value = getattr(self, name)
        if value is not None:
            return value
        return np.ones(len(self.names)) if name == "visible" else np.zeros(len(self.names))

    @property
    def total(self) -> np.ndarray:
        """A_bot + A_top per item, (K,)."""
        return self.a_bot + self.a_top

    def key(self, i: int) -> tuple[str, str, str]:
        """Identity of item i across ticks: (kind, name, part)."""
        return (self.kinds[i], self.names[i], self.parts[i])

    @property
    def focus_key(self) -> tuple[str, str, str] | None:
        """Identity of the focus, or None."""
        return self.key(self.focus) if self.focus >= 0 else None


def visual_salience(percept: VisualPercept, config: AttentionConfig) -> np.ndarray:
    """Eq. 5 for every visible body, (K,), weighted by how much of it is visible (a body half
    hidden behind another shows half its flow)."""
    d = percept.pos - percept.eyes.position
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    along = np.sum(d * percept.vel, axis=1)
    across = np.linalg.norm(percept.vel - d * along[:, None], axis=1)
    spin = np.abs(np.sum(d * percept.angvel, axis=1))
    return (config.k_T * across + config.k_S * np.abs(along) + config.k_R * spin) * percept.fraction


def attend(visual: VisualPercept, touch: TouchPercept, config: AttentionConfig,
           interests: Mapping[str, float],
           previous: tuple[str, str, str] | None = None) -> AttentionState:
    """Eq. 4 and 7: score every item and pick the focus (the previous one wins ties within
    `focus_hysteresis`)."""
    names = visual.names + touch.others
    kinds = (VISUAL,) * len(visual.names) + (TOUCH,) * len(touch.others)
    parts = ("",) * len(visual.names) + touch.parts
    labels = visual.labels + touch.labels
    a_bot = np.concatenate([visual_salience(visual, config), config.k_P * touch.pressure])
    a_top = np.asarray([interests.get(label, 0.0) for label in labels], dtype=float)
    target = np.concatenate([visual.pos.reshape(-1, 3), touch.other_pos.reshape(-1, 3)])
    size = np.concatenate([visual.radius, np.zeros(len(touch.others))])
    focus = -1
    if len(names):
        score = a_bot + a_top
        if previous is not None:
            for i in range(len(names)):
                if (kinds[i], names[i], parts[i]) == previous:
                    score = score.copy()
                    score[i] += config.focus_hysteresis
                    break
        focus = int(np.argmax(score))
    visible = np.concatenate([visual.fraction, np.ones(len(touch.others))])
    return AttentionState(names, kinds, parts, labels, a_bot, a_top, target, size, focus, visible)
