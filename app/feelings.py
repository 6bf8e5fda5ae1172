"""Feelings: startle, fright and a small mood, driven by what happens and decaying back.

The mood is two numbers, arousal (0 calm .. 1 alarmed) and valence (-1 unpleasant .. 1
pleasant), and a name read from them: calm, curious, startled, scared, content.

- Something coming at the face with a time to contact under `feelings.startle_ttc` startles
  it: a defensive blink at once and the head drawn back (the trunk and neck lean away).
- A push harder than `feelings.fright_force` frightens it: it pulls away for `fright_hold`,
  its attention stays on the pusher, its eyes open wide and its breathing quickens.
- Something new in view makes it curious; eating makes it content; a gentle touch calms it.

The face and breathing are drawn by other parts; `Mood` exposes what they need:
`defensive_blink` (close the lids now), `lid_bias` (-1 narrowed .. 0 normal .. 1 wide) and
`breath_rate_scale` (1 at rest).  The body reads `reach_speed` and `lean_deg`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.attention import AttentionState
from app.config import FeelingsConfig
from app.senses.touch import TouchPercept
from app.senses.vision import VisualPercept
from app.world.state import WorldState

MOODS = ("calm", "curious", "startled", "scared", "content")
#: Parts whose knocks on objects are the creature's own doing while it reaches.
ARM_PARTS = ("hand", "lower_arm", "upper_arm")


@dataclass(frozen=True)
class Mood:
    """How the creature feels this tick, and what that asks of its face and body."""

    name: str
    arousal: float
    valence: float
    defensive_blink: bool = False   # close the lids now (a startle)
    lid_bias: float = 0.0           # -1 narrowed .. 0 normal .. 1 wide open (fright)
    breath_rate_scale: float = 1.0  # breathing rate over its resting rate
    reach_speed: float = 1.0        # how quickly it reaches, over its usual speed
    lean_deg: float = 0.0           # how far trunk and neck draw back, degrees
    pusher: str | None = None       # whom its attention stays on while frightened


CALM = Mood("calm", 0.0, 0.0)


class Feelings:
    """Keeps arousal, valence, the startle and fright timers and what it has seen before."""

    def __init__(self, config: FeelingsConfig) -> None:
        self.config = config
        self.arousal = 0.0
        self.valence = 0.0
        self.t = 0.0
        self.startled_at = -math.inf
        self.fright_at = -math.inf
        self.pusher: str | None = None
        self.seen: set[str] = set()
        self.mood = CALM

    def update(self, state: WorldState, visual: VisualPercept, touch: TouchPercept,
               attention: AttentionState) -> Mood:
        """One control tick: decay, then the events of this tick, then the mood they make."""
        fc = self.config
        t = state.t
        if not fc.enabled:
            self.mood = CALM
            return CALM
        dt = max(t - self.t, 0.0)
        self.t = t
        decay = math.exp(-dt / fc.decay)
        self.arousal *= decay
        self.valence *= decay
        blink = False
        own = {name for name in state.holding.values() if name is not None}  # what its own hands bring
        if self._looming(visual, own) and t - self.startled_at > fc.startle_hold:
            self.startled_at = t
            blink = True
            self._feel(fc.startle_arousal, -fc.startle_arousal * 0.5)
        # The table it sits at is known: its own hand knocking on it is no fright; nor is a
        # visitor's hand leading it by a part (that grip is felt, not a blow); nor its own hand
        # or arm striking what it reaches for (an apple, the visitor's hand): a blow it dealt itself.
        # Frights come from blows to its body and head.
        hard = [k for k in range(len(touch.force)) if touch.force[k] > fc.fright_force
                and touch.labels[k] != "table" and touch.parts[k] != state.held
                and not touch.parts[k].startswith(ARM_PARTS) and touch.others[k] not in own]
        if hard:
            k = max(hard, key=lambda j: touch.force[j])
            if t - self.fright_at > fc.fright_hold * 0.5:
                self._feel(1.0, -0.8)
            self.fright_at, self.pusher = t, touch.others[k]
        elif any(lb == "pointer" and f < fc.gentle_force for lb, f in zip(touch.labels, touch.force, strict=True)):
            self.arousal *= math.exp(-dt / fc.calm_time)   # a gentle touch calms
            self._feel(0.0, fc.gentle_valence * dt)
        for name in visual.names:
            if name not in self.seen:
                self.seen.add(name)
                if t > 0.0:
                    self._feel(fc.novelty_arousal, fc.novelty_arousal * 0.5)
        for kind, _, _ in state.events:
            if kind == "eat":
                self._feel(-0.3, fc.eat_valence)
        frightened = t - self.fright_at < fc.fright_hold
        startled = t - self.startled_at < fc.startle_hold
        if not frightened:
            self.pusher = None
        name = self._name(startled, frightened)
        # The pull-away is a flinch: held for `fright_lean_time` after the last blow, gone a second
        # later, while the watching, wide eyes and quick breath last the whole fright.
        flinch = float(np.clip(1.0 - (t - self.fright_at - fc.fright_lean_time), 0.0, 1.0))
        lean = fc.fright_lean_deg * flinch if frightened else (fc.startle_lean_deg if startled else 0.0)
        self.mood = Mood(
            name=name, arousal=round(self.arousal, 6), valence=round(self.valence, 6),
            defensive_blink=blink or (startled and t - self.startled_at < fc.blink_time),
            lid_bias=1.0 if frightened else (-0.5 if name == "content" else 0.0),
            breath_rate_scale=1.0 + fc.breath_gain * self.arousal,
            reach_speed=0.5 if frightened else float(np.clip(
                1.0 + fc.reach_hurry * (self.arousal if self.valence >= 0.0 else -self.arousal), 0.3, 2.0)),
            lean_deg=lean, pusher=self.pusher)
        return self.mood

    def _feel(self, arousal: float, valence: float) -> None:
        self.arousal = float(np.clip(self.arousal + arousal, 0.0, 1.0))
        self.valence = float(np.clip(self.valence + valence, -1.0, 1.0))

    def _looming(self, visual: VisualPercept, own: set[str]) -> bool:
        """Whether something seen, other than what its own hands hold (`own`), will reach the face
        within `startle_ttc` (and is near)."""
        fc = self.config
        if not len(visual.names):
            return False
        offset = visual.pos - visual.eyes.position
        distance = np.linalg.norm(offset, axis=1)
        gap = distance - visual.radius - fc.face_radius
        closing = -np.sum(offset * visual.vel, axis=1) / np.maximum(distance, 1e-9)
        ttc = np.where(closing > 0.0, gap / np.maximum(closing, 1e-9), np.inf)
        theirs = np.asarray([name not in own for name in visual.names])
        return bool(np.any((ttc < fc.startle_ttc) & (gap < fc.startle_range) & theirs))

    def _name(self, startled: bool, frightened: bool) -> str:
        fc = self.config
        if frightened or (self.arousal > fc.scared_arousal and self.valence < -0.3):
            return "scared"
        if startled:
            return "startled"
        if self.valence > fc.content_valence:
            return "content"
        if self.arousal > fc.curious_arousal and self.valence >= -0.1:
            return "curious"
        return "calm"
