"""Noticing when nobody is there, and what the creature does meanwhile.

`IdleMonitor` reads snapshots and input events: the hand's target moving, an apple being
picked up, and any mouse, touch or device input count as a visitor interacting (a hand left
lying still, even against the creature or holding an apple, does not).  It
also counts touches, grabs, throws and estimated visitor sessions (bursts of interaction
separated by `session_gap`).  `IdleBehaviour` is what the kiosk driver does while idle: the
hand drifts slowly back to its start place (out of the way), and the creature's bottom-up
attention gains are raised, so that it follows whatever moves; it gets no sense it lacks.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.kiosk.kiosk_config import IdleConfig
from app.motion.trajectory import min_jerk
from app.world.scene import POINTER, World
from app.world.state import WorldState

#: Input kinds that mean a person is at the exhibit.
INTERACTIONS = ("move", "button", "scroll", "touch", "device")
#: Gains raised while idle: motion across the view and towards the eyes.
IDLE_GAINS = ("attention.k_T", "attention.k_S")
#: A touch that stops for less than this (s) and starts again is the same touch.
TOUCH_DEBOUNCE = 0.2
#: A touch is the visitor's only if they moved the hand within this many seconds.
TOUCH_RECENT = 1.0


@dataclass(frozen=True)
class Input:
    """One input event the window (or a simulated visitor) passes to the kiosk each frame.

    kind: 'move', 'button', 'scroll', 'touch', 'device' (a 3D device moved the hand),
    'device_lost', 'device_found'; `device` names the device for the last three.
    """

    kind: str
    device: str = ""


@dataclass(frozen=True)
class Activity:
    """What one observation found."""

    interacted: bool
    touches: int = 0
    grabs: int = 0
    throws: int = 0
    new_session: bool = False


class IdleMonitor:
    """Tracks the time since the last interaction and counts interactions."""

    def __init__(self, config: IdleConfig, now: float = 0.0) -> None:
        self.config = config
        self.last_interaction = now
        self.interacted_since_reset = False
        self._anyone = False
        self._touching_until = -1e9
        self._held: str | None = None
        self._released: str | None = None
        self._pointer: np.ndarray | None = None
        self._t: float | None = None

    def idle_for(self, now: float) -> float:
        """Seconds since anyone interacted."""
        return max(now - self.last_interaction, 0.0)

    def rebase(self) -> None:
        """Forget per-runtime memory (after the runtime was rebuilt)."""
        self._held, self._released, self._pointer, self._t = None, None, None, None

    def observe(self, now: float, state: WorldState, inputs: Sequence[Input], visitor_drives: bool) -> Activity:
        """Look at the latest snapshot and this frame's inputs at kiosk time `now`.

        `visitor_drives` is False while the kiosk itself moves the hand (parking, resetting):
        then only input events count, not the hand's own motion."""
        interacted = any(i.kind in INTERACTIONS for i in inputs)
        touches = grabs = throws = 0
        pointer = state.pointer_target
        if visitor_drives and self._pointer is not None and self._t is not None and now > self._t:
            speed = float(np.linalg.norm(pointer - self._pointer)) / (now - self._t)
            interacted |= speed > self.config.move_speed
        self._pointer, self._t = pointer.copy(), now
        # A touch counts when the visitor recently moved the hand: the creature reaching out to a
        # hand left lying near it is not somebody playing, and must not keep the exhibit awake.
        touching = any(c.label == POINTER for c in state.contacts)
        if touching and visitor_drives and (interacted or self.idle_for(now) < TOUCH_RECENT):
            if now > self._touching_until:
                touches += 1
            self._touching_until = now + TOUCH_DEBOUNCE
        if self._released is not None:  # the apple let go at the last observation: how fast is it?
            try:
                speed = float(np.linalg.norm(state.obj_vel[state.index(self._released)]))
                throws += int(speed > self.config.throw_speed)
            except KeyError:
                pass
            self._released = None
        if state.held is not None and state.held != self._held and visitor_drives:
            grabs += 1
            interacted = True  # holding still is not playing; picking up is
        if state.held is None and self._held is not None and visitor_drives:
            self._released = self._held
        self._held = state.held
        new_session = False
        if interacted:
            new_session = not self._anyone or self.idle_for(now) >= self.config.session_gap
            self._anyone = True
            self.last_interaction = now
            self.interacted_since_reset = True
        return Activity(interacted, touches, grabs, throws, new_session)


class IdleBehaviour:
    """While idle: park the hand at its start place on a slow minimum-jerk path; raise the
    bottom-up gains so the creature follows anything that moves."""

    def __init__(self, config: IdleConfig, park: Sequence[float]) -> None:
        self.config = config
        self.park = np.asarray(park, dtype=float)
        self._from: np.ndarray | None = None
        self._t0 = 0.0

    def overrides(self, base: Callable[[str], Any]) -> Mapping[str, Any]:
        """Config keys while idle, from the values they have outside the kiosk's changes."""
        return {key: float(base(key)) * self.config.attention_gain for key in IDLE_GAINS}

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Move the hand's target along its parking path (after the visitor's driver ran)."""
        if self._from is None:
            self._from = world.hand_position()
            self._t0 = t
        m, dm = min_jerk((t - self._t0) / self.config.park_duration)
        delta = self.park - self._from
        world.set_pointer_target(self._from + delta * m, delta * dm / self.config.park_duration)
        return {}
