"""Idle life: breathing, blinks, fixational eye movements and small weight shifts.

Without these a creature that has nothing to look at is a statue.  Everything here is drawn
from one generator that the runtime's generator seeds, once per control tick in a fixed order,
so a replay is identical.  Figures (REFERENCE.md section 10): breathing 12-20 a minute at rest;
spontaneous blinks 10-20 a minute, 100-300 ms each, closing faster than opening; large gaze
shifts often carry a blink (gaze-evoked blinking, Peters & Qureshi 2010); during long fixations
the eyes drift slowly and make small micro-saccades.

Other code may raise the breathing rate (`breath_rate`, breaths a minute), ask for a defensive
blink (`blink(now)`) or widen the eyes (`wide_open`, 0 normal .. 1 lids fully up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.config import IdleConfig
from app.rotations import norm

#: Share of a blink spent closing; the rest is the slower opening.
CLOSING_SHARE = 0.3


@dataclass(frozen=True)
class IdleOutput:
    """One tick of idle life.

    breath (rad): the chest and abdomen's forward pitch added to the posture now;
    sway (rad): the abdomen's sideways roll of the current weight shift;
    eye_offset (4,) rad added to the eye angles (yaw_l, pitch_l, yaw_r, pitch_r);
    eyelid: 0 open .. 1 closed (both eyes alike).
    """

    breath: float
    sway: float
    eye_offset: np.ndarray
    eyelid: float


class Idle:
    """Keeps the phases and timers of breathing, blinks, drift and weight shifts."""

    def __init__(self, config: IdleConfig, control_dt: float, rng: np.random.Generator) -> None:
        self.config = config
        self.dt = control_dt
        self.rng = rng
        self.breath_rate = config.breath_rate      # breaths a minute; others may raise it
        self.wide_open = 0.0                       # 0 .. 1: lids raised (a fright), set by others
        self.phase = 0.0
        self.blink_start = -1.0
        self.blink_duration = 0.0
        self.next_blink = self._interval()
        self.drift = np.zeros(2)
        self.next_micro = self._micro_interval()
        self.sway = 0.0
        self.sway_goal = 0.0
        self.next_shift = config.weight_shift_every * float(self.rng.uniform(0.5, 1.5))

    def _interval(self) -> float:
        """Seconds to the next spontaneous blink (gamma-distributed around the configured rate)."""
        mean = 60.0 / self.config.blink_rate
        return float(self.rng.gamma(4.0, mean / 4.0))

    def _micro_interval(self) -> float:
        return float(self.rng.uniform(0.5, 1.5)) * self.config.micro_saccade_every

    def blink(self, now: float, defensive: bool = False) -> None:
        """Blink now (a gaze-evoked one, or with `defensive` the shortest, fastest-closing blink, as
        a startle's is); a blink under way goes on, unless a defensive one cuts it short."""
        low, high = self.config.blink_duration
        if defensive:
            if not now < self.blink_start + self.blink_duration or self.lid(now) < 0.5:
                self.blink_start, self.blink_duration = now, low
            return
        if now < self.blink_start + self.blink_duration:
            return
        self.blink_start, self.blink_duration = now, float(self.rng.uniform(low, high))

    def lid(self, t: float) -> float:
        """Lid closure 0..1 at t: the blink's profile over the resting droop."""
        rest = self.config.lid_rest * (1.0 - self.wide_open)
        s = (t - self.blink_start) / self.blink_duration if self.blink_duration > 0 else 2.0
        if 0.0 <= s < CLOSING_SHARE:
            closed = math.sin(0.5 * math.pi * s / CLOSING_SHARE)
        elif CLOSING_SHARE <= s < 1.0:
            closed = 0.5 + 0.5 * math.cos(math.pi * (s - CLOSING_SHARE) / (1.0 - CLOSING_SHARE))
        else:
            closed = 0.0
        return max(rest, closed)

    def update(self, t: float, saccade_deg: float, fixating: bool) -> IdleOutput:
        """Advance one control tick.  saccade_deg: the size of a saccade starting now (0 if
        none); fixating: the eyes hold a still target (drift and micro-saccades only then)."""
        cfg = self.config
        if not cfg.enabled:
            return IdleOutput(0.0, 0.0, np.zeros(4), 0.0)
        self.phase = (self.phase + self.dt * self.breath_rate / 60.0) % 1.0
        # An inhalation is quicker than the exhalation that follows it.
        breath = cfg.breath_deg * 0.5 * (1.0 - math.cos(2.0 * math.pi * self.phase ** 0.8))
        draw = self.rng.random(3)
        if t >= self.next_blink:
            self.blink(t)
            self.next_blink = t + self._interval()
        if saccade_deg > cfg.gaze_blink_above_deg and draw[0] < cfg.gaze_blink_chance:
            self.blink(t)
        if fixating:
            self.drift += self.rng.normal(0.0, cfg.drift_deg_per_s * math.sqrt(self.dt), 2)
            self.next_micro -= self.dt
            if self.next_micro <= 0.0 or norm(self.drift) > cfg.micro_saccade_deg:
                # A micro-saccade brings the drifting eyes back near the target.
                self.drift = self.rng.normal(0.0, cfg.micro_saccade_deg / 3.0, 2)
                self.next_micro = self._micro_interval()
        else:
            self.drift[:] = 0.0
        if t >= self.next_shift:
            self.sway_goal = float(self.rng.uniform(-1.0, 1.0)) * cfg.weight_shift_deg
            self.next_shift = t + cfg.weight_shift_every * float(0.5 + draw[1])
        self.sway += (self.sway_goal - self.sway) * min(1.0, self.dt / 1.5)  # shifts take ~1.5 s
        yaw, pitch = np.radians(self.drift)
        return IdleOutput(float(np.radians(breath)), float(np.radians(self.sway)),
                          np.asarray([yaw, pitch, yaw, pitch]), self.lid(t))
