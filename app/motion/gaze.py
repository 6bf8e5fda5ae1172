"""Eye movement controller: the eyes lead with saccades and smooth pursuit, the head follows.

Eye angles are solved geometrically in the head's frame (yaw about z, then pitch about y)
for each eye, so the eyes converge on the target.  A new target farther than
`saccade_above_deg` from where the eyes point waits `saccade_latency`, then the eyes jump
along a minimum-jerk profile whose duration follows the main sequence; below
`pursuit_below_deg` they track the target smoothly.  The head joins shifts beyond
`head_join_deg` by asking the IK for an angular velocity of the head.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.config import GazeConfig
from app.motion.trajectory import min_jerk
from app.rotations import angle_between, cross, matrix_product, quat_to_matrix, rotvec_to_quat, transposed_times, unit
from app.world.body import Creature
from app.world.state import WorldState

#: The head stops turning when the eyes are within this angle of the target (rad): the eyes
#: take the last few degrees, as people do.
HEAD_RESIDUAL = np.radians(4.0)


@dataclass(frozen=True)
class GazeCommand:
    """Eye servo angles and rates (4,): yaw_l, pitch_l, yaw_r, pitch_r; head angular velocity (3,)."""

    angles: np.ndarray
    rates: np.ndarray
    head_omega: np.ndarray | None
    mode: str


class Gaze:
    """Keeps the eyes' saccade/pursuit state between control ticks."""

    def __init__(self, creature: Creature, config: GazeConfig, control_dt: float) -> None:
        self.config = config
        self.dt = control_dt
        self.head_row = creature.part_link["head"] + 1
        self.eye_rows = [creature.part_link[n] + 1 for n in ("eye_left", "eye_right")]
        limits = [creature.parts[[p.name for p in creature.parts].index(n)] for n in ("eye_left", "eye_right")]
        self.limits = np.radians([[p.yaw_deg, p.pitch_deg] for p in limits]).reshape(4)
        self.command = np.zeros(4)
        self.mode = "rest"
        #: The world point the eyes hold (None at rest): while a saccade waits its latency the eyes
        #: stay on it as the head and trunk move (the vestibulo-ocular reflex), so the body's own
        #: motion neither drags the gaze off nor counts as the target moving away.
        self.fixation: np.ndarray | None = None
        self.saccade_from_point = np.zeros(3)
        self.saccade_from = np.zeros(4)
        self.saccade_start = 0.0
        self.saccade_duration = 0.0
        self.wait_until = 0.0
        self.unseen_since = 0.0
        self.head_engaged = False
        self.started_deg = 0.0  # size of a saccade that started this tick (0: none), for blinks
        self._ahead_for: WorldState | None = None  # the state `_ahead` was solved for
        self._ahead = np.eye(3)  # the head's rotation half a tick ahead in that state (3, 3)

    def angles_for(self, state: WorldState, target: np.ndarray) -> np.ndarray:
        """Eye angles (4,) that point both eyes at the target, within their range.  The head
        keeps turning while the servo holds these angles for a tick, so they are solved for the
        head's pose half a tick ahead (a feed-forward like the vestibulo-ocular reflex)."""
        if state is not self._ahead_for:  # the same head pose for every target of this tick
            turn = quat_to_matrix(rotvec_to_quat(state.ang_vel[self.head_row] * self.dt / 2.0))
            self._ahead_for, self._ahead = state, matrix_product(turn, state.frame_rot[self.head_row])
        rot = self._ahead
        d = np.empty((3, len(self.eye_rows)))  # each eye's target direction in the head frame, a column each
        for k, row in enumerate(self.eye_rows):
            d[:, k] = transposed_times(rot, target - state.frame_pos[row])
        out = np.empty((len(self.eye_rows), 2))  # (yaw, pitch) per eye
        out[:, 0] = np.arctan2(d[1], d[0])
        out[:, 1] = np.arctan2(-d[2], np.hypot(d[0], d[1]))
        return np.clip(out.ravel(), -self.limits, self.limits)

    def error(self, state: WorldState, target: np.ndarray) -> float:
        """Angle (rad) between the eyes' mean gaze and the direction to the target."""
        pos = state.frame_pos[self.eye_rows].mean(axis=0)
        gaze = unit(state.frame_rot[self.eye_rows][:, :, 0].sum(axis=0))
        return float(angle_between(gaze, target - pos))

    def update(self, t: float, state: WorldState, target: np.ndarray | None) -> GazeCommand:
        """Advance the eyes one control tick towards `target` (None: nothing to look at)."""
        cfg = self.config
        previous = self.command.copy()
        self.started_deg = 0.0
        if target is None:
            self.head_engaged = False
            if t - self.unseen_since > cfg.rest_after:
                self.fixation = None
                self.command += (np.zeros(4) - self.command) * min(1.0, 3.0 * self.dt)
                self.mode = "rest"
            return GazeCommand(self.command.copy(), (self.command - previous) / self.dt, None, self.mode)
        self.unseen_since = t
        desired = self.angles_for(state, target)
        eyes = state.frame_pos[self.eye_rows].mean(axis=0)
        if self.fixation is None:  # from rest: where the eyes point now, a metre out
            self.fixation = eyes + unit(state.frame_rot[self.eye_rows][:, :, 0].sum(axis=0))
        # The saccade's size is the angle, seen from the eyes, between what they hold and the
        # target: the body's own motion moves both alike and starts no saccade.
        shift = float(angle_between(self.fixation - eyes, target - eyes))
        if self.mode in ("rest", "pursuit") and shift > np.radians(cfg.saccade_above_deg):
            self.mode, self.wait_until = "waiting", t + cfg.saccade_latency
        elif self.mode == "rest":
            self.mode = "pursuit"
        if self.mode == "waiting" and t >= self.wait_until - 1e-9:
            amplitude = np.degrees(shift)
            duration = cfg.saccade_base + cfg.saccade_per_deg * amplitude
            duration = max(duration, 1.875 * amplitude / cfg.peak_speed_deg)
            self.mode, self.saccade_from_point = "saccade", self.fixation.copy()
            self.started_deg = float(amplitude)
            self.saccade_start, self.saccade_duration = t, duration
        if self.mode == "waiting":
            self.command = self.angles_for(state, self.fixation)
        elif self.mode == "saccade":
            s = (t + self.dt - self.saccade_start) / self.saccade_duration
            fraction, _ = min_jerk(s)
            start = self.angles_for(state, self.saccade_from_point)
            self.command = start + (desired - start) * fraction
            if s >= 1.0:
                self.mode, self.fixation = "pursuit", target.copy()
        elif self.mode == "pursuit":
            self.command, self.fixation = desired, target.copy()
        return GazeCommand(self.command.copy(), (self.command - previous) / self.dt,
                           self._head(state, target, eyes), self.mode)

    def _head(self, state: WorldState, target: np.ndarray, eyes: np.ndarray) -> np.ndarray | None:
        """Angular velocity (3,) asked of the head, or None while the eyes manage alone (eyes:
        the point between them (3,))."""
        rot = state.frame_rot[self.head_row]
        forward = rot[:, 0]
        to_target = target - eyes
        angle = float(angle_between(forward, to_target))
        if angle > np.radians(self.config.head_join_deg):
            self.head_engaged = True
        if not self.head_engaged or angle < HEAD_RESIDUAL:
            self.head_engaged = self.head_engaged and angle >= HEAD_RESIDUAL
            return None
        axis = unit(cross(forward, to_target))
        return axis * self.config.head_gain * (angle - HEAD_RESIDUAL) * self.config.head_share
