"""The safety filter every force passes before `set_wrench`.

Rules, in the order they are checked:
- zero force on disconnect, on pause, on exit and on any exception (a fault); each of these
  also disengages, so force comes back only through the engage and ramp rules below;
- zero force while the simulation's coupling state is stale (older than `stale_after`, or
  none yet): a simulation that stopped must not leave the device pushing; when it is fresh
  again the force ramps back in, so it never steps up: after a short spell (at most
  `resume_within`: a slow control tick, the kernel pausing the physics process) to where the
  ramp is by then, over `resume_ramp`; after a longer one from zero over `ramp_time`;
- engage only once the commanded force has stayed under `engage_below` for `engage_hold`,
  so a device that starts inside the creature is not thrown out of it;
- ramp in linearly over `ramp_time` after engaging (start and reconnect);
- clamp the magnitude to the device's max_force (and torque to max_torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.devices.base import DeviceSpec
from app.settings import rule

ZERO = np.zeros(3)
ZERO.flags.writeable = False


@dataclass(frozen=True)
class SafetySettings:
    """Thresholds of the safety rules (seconds and newtons)."""

    ramp_time: float = field(default=2.0, metadata=rule(0.0, 60.0))
    engage_below: float = field(default=0.2, metadata=rule(0.0, 100.0, low_open=True))
    engage_hold: float = field(default=0.1, metadata=rule(0.0, 10.0))
    # s: a state older than this is stale.  Just over one control period (20 ms): the paper's own
    # set-up ran its physics every 20 ms under a 1 ms haptic loop, and the coupling's spring to
    # the pointer where the simulation last put it is passive however old that is; a simulation
    # that misses a whole tick has stopped.  (5 ms zeroed the force in every tick that took
    # longer to think than that, about twice a second on a busy 2-core machine.)
    stale_after: float = field(default=0.025, metadata=rule(0.0, 1.0, low_open=True))
    # A stale spell this short (s) resumes at the ramp's level, not from zero: a hiccup of the
    # simulation (a control tick's 5-9 ms on a busy 2-core machine, the kernel's 50 ms pause of
    # a real-time process) must not cost the visitor `ramp_time` of faded force.
    resume_within: float = field(default=0.25, metadata=rule(0.0, 10.0))
    # s to ramp back to that level: fast, but not a step (one control period of the simulation).
    resume_ramp: float = field(default=0.02, metadata=rule(0.0, 1.0))


REASONS = ("ok", "ramping", "waiting to engage", "stale", "paused", "disconnected", "exit", "fault",
           "no force")
"""Why the last output was what it was; its index is what the device loop publishes."""


def finite(vector: np.ndarray) -> bool:
    """Whether every component is a finite number."""
    return bool(np.isfinite(vector).all())


def clamp(vector: np.ndarray, limit: float) -> np.ndarray:
    """The vector with its magnitude capped at `limit` (direction kept)."""
    magnitude = float(np.linalg.norm(vector))
    return vector * (limit / magnitude) if magnitude > limit else vector


class SafetyFilter:
    """Turns a commanded wrench into the one that is safe to send now; `reason` says why."""

    def __init__(self, spec: DeviceSpec, settings: SafetySettings = SafetySettings()) -> None:
        self.spec, self.settings = spec, settings
        self.restart()

    def restart(self, reason: str = "waiting to engage") -> None:
        """Back to not engaged (start, reconnect, pause, fault): force must engage and ramp again."""
        self.engaged = False
        self._below_since: float | None = None
        self._ramp_start: float | None = None
        self._stale_since: float | None = None  # when the present stale spell began
        self._resume: float | None = None       # when force came back after a short spell
        self.level = 0.0
        self.reason = reason

    def _zero(self, reason: str, disengage: bool) -> tuple[np.ndarray, np.ndarray]:
        if disengage:
            self.restart(reason)
        else:
            self._ramp_start, self.level, self.reason = None, 0.0, reason
        return ZERO, ZERO

    def exit(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrench to send on the way out: zero."""
        return self._zero("exit", True)

    def fault(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrench to send after an exception: zero, and disengaged."""
        return self._zero("fault", True)

    def disconnected(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrench for a device that went away: zero, and disengaged for when it is back."""
        return self._zero("disconnected", True)

    def apply(self, force: np.ndarray, torque: np.ndarray, now: float, *, state_age: float | None,
              paused: bool = False, connected: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The safe (force, torque) for a commanded one at time `now` (s, monotonic)."""
        if not self.spec.has_force:
            return self._zero("no force", True)
        if not connected:
            return self.disconnected()
        if paused:
            return self._zero("paused", True)
        force, torque = np.asarray(force, dtype=float), np.asarray(torque, dtype=float)
        if not (finite(force) and finite(torque)):
            return self.fault()
        if state_age is None or not math.isfinite(state_age) or state_age > self.settings.stale_after:
            if self._stale_since is None:
                self._stale_since = now
            self.level, self.reason = 0.0, "stale"
            return ZERO, ZERO
        if self._stale_since is not None:  # fresh again: ramp back in after a short spell, else start over
            if now - self._stale_since <= self.settings.resume_within and self._ramp_start is not None:
                self._resume = now
            else:
                self._ramp_start, self._resume = None, None
            self._stale_since = None
        if not self.engaged:
            if float(np.linalg.norm(force)) >= self.settings.engage_below:
                self._below_since = None
                return self._zero("waiting to engage", True)
            if self._below_since is None:
                self._below_since = now
            if now - self._below_since < self.settings.engage_hold:
                self.reason = "waiting to engage"
                return ZERO, ZERO
            self.engaged = True
        if self._ramp_start is None:
            self._ramp_start = now
        ramp = self.settings.ramp_time
        self.level = 1.0 if ramp <= 0.0 else min(max((now - self._ramp_start) / ramp, 0.0), 1.0)
        if self._resume is not None:  # back to where the ramp would be, over resume_ramp
            back = self.settings.resume_ramp
            share = 1.0 if back <= 0.0 else min(max((now - self._resume) / back, 0.0), 1.0)
            if share >= 1.0:
                self._resume = None
            else:
                self.level *= share
        self.reason = "ok" if self.level >= 1.0 else "ramping"
        return (clamp(force * self.level, self.spec.max_force),
                clamp(torque * self.level, self.spec.max_torque))
