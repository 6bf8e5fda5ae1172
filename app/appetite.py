"""Appetite: eating sates the creature, and food held before its mouth is taken.

After it eats something of a label, its top-down interest in that label drops by
`hands.sated_drop` (a share) and comes back with the time constant `hands.sated_recovery`.
Food (an edible label) seen within `hands.offer_distance` of the mouth is reached for and
looked at whatever its interest, unless the creature is still more than half sated; food it has
begun to take stays taken while within `offer_distance` + `offer_hold` (no flicker between it
and the focus as the head bobs about the threshold).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from app.config import Config
from app.mind import Decision
from app.rotations import norm
from app.senses.vision import VisualPercept
from app.world.state import WorldState

#: The rule name a trace shows when offered food is reached for.
TAKE_RULE = "take"
#: Offered food is refused while the label's interest is below this share of its usual value.
REFUSE_BELOW = 0.5


class Appetite:
    """Holds when each label was last eaten."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.eaten: dict[str, float] = {}  # label -> time it was last eaten
        self.taking: str | None = None     # the food it is taking (reaching for before its mouth)

    def notice(self, state: WorldState) -> None:
        """Take note of what was eaten since the last state."""
        for kind, _, detail in state.events:
            if kind == "eat":
                self.eaten[str(detail["label"])] = state.t

    def share(self, label: str, t: float) -> float:
        """How much of its usual interest the label has now (1: not sated)."""
        if label not in self.eaten:
            return 1.0
        hc = self.config.hands
        return 1.0 - hc.sated_drop * math.exp(-(t - self.eaten[label]) / hc.sated_recovery)

    def interests(self, base: Mapping[str, float], t: float) -> Mapping[str, float]:
        """The top-down interests with the sated labels' lowered."""
        if not self.eaten:
            return base
        out = dict(base)
        for label in self.eaten:
            if label in out and out[label] > 0.0:
                out[label] = out[label] * self.share(label, t)
        return out

    def offered(self, decision: Decision, visual: VisualPercept, mouth: np.ndarray, t: float) -> Decision:
        """Reach for and look at the nearest food seen within `offer_distance` of the mouth."""
        kinds, hc = self.config.scene.kinds, self.config.hands
        best, nearest = -1, np.inf
        for k, label in enumerate(visual.labels):
            if label not in kinds or not kinds[label].edible or self.share(label, t) < REFUSE_BELOW:
                continue
            distance = float(norm(visual.pos[k] - mouth)) - float(visual.radius[k])
            within = hc.offer_distance + (hc.offer_hold if visual.names[k] == self.taking else 0.0)
            if distance < within and distance < nearest:
                best, nearest = k, distance
        self.taking = visual.names[best] if best >= 0 else None
        if best < 0 or (decision.reach and decision.focus == visual.names[best]):
            return decision
        rules = tuple(r for r in decision.rules if r != TAKE_RULE) + (TAKE_RULE,)
        return replace(decision, rules=rules, look=True, reach=True, focus=visual.names[best],
                       focus_kind="visual", focus_part=None, target=visual.pos[best].copy(),
                       target_size=float(visual.radius[best]))
