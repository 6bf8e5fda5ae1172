"""The character AI (paper section 4.5): top-down interests and if-then rules on the focus.

It reads only what the senses and attention give it (no super sense): the focus's
attention values and where the focused item is.  The rules are data in the config:
Rule 1 `look` (A_bot + A_top > t_look -> gaze controller) and Rule 2 `reach`
(A_top > t_touch -> reaching controller); both may fire at once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from app.attention import AttentionState
from app.config import AttentionConfig, MindConfig


@dataclass(frozen=True)
class Decision:
    """What the AI chose this tick: which rules fired and the focus they act on."""

    rules: tuple[str, ...]
    look: bool
    reach: bool
    focus: str | None
    focus_kind: str | None
    focus_part: str | None
    target: np.ndarray | None  # (3,) where the focused item is
    target_size: float = 0.0   # its radius (m), so a hand stops at its surface


NOTHING = Decision((), False, False, None, None, None, None)


class Mind:
    """Holds the character's interests and applies its rules to the attention state."""

    def __init__(self, mind: MindConfig, attention: AttentionConfig) -> None:
        self.config = mind
        self.interests: Mapping[str, float] = attention.top_down

    def decide(self, attention: AttentionState) -> Decision:
        """Fire every rule whose signal of the focus exceeds its threshold."""
        i = attention.focus
        if i < 0:
            return NOTHING
        signals = {
            "total": float(attention.a_bot[i] + attention.a_top[i]),
            "top_down": float(attention.a_top[i]),
            "bottom_up": float(attention.a_bot[i]),
        }
        thresholds = {"t_look": self.config.t_look, "t_touch": self.config.t_touch}
        fired = [r for r in self.config.rules if signals[r.signal] > thresholds[r.above]]
        controllers = {r.controller for r in fired}
        return Decision(
            rules=tuple(r.name for r in fired),
            look="gaze" in controllers,
            reach="reach" in controllers,
            focus=attention.names[i],
            focus_kind=attention.kinds[i],
            focus_part=attention.parts[i] or None,
            target=attention.target[i].copy(),
            target_size=float(attention.size[i]),
        )
