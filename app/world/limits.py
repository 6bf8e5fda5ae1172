"""Joint limits that hold: a restoring torque that rises near every limit, applied in the physics step.

pybullet's spherical joints have no limits of their own, and the PD springs that pose the body
are soft (1-4 Hz), so a hard push or a pile of apples could bend a neck or a shoulder far past
`assets/creature.toml`'s swing and twist limits.  `JointLimits` adds, every `every_steps`
physics steps, a torque that is zero inside the limit less a soft zone, rises quadratically
across the soft zone (a growing resistance, like stretched tissue) and linearly and stiffly
past the limit, with damping of the outward motion.  Hinges (elbows, knees) also get
pybullet's own limit constraint as the hard stop (see `World.set_joint_limits`).

A ball joint q = swing * twist (twist about the joint's `twist_axis`): the twist angle is
limited to +-twist, the swing angle to the swing cone.  Torques are in the child link's frame,
as pybullet takes them for spherical joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LimitSpec:
    """Per-joint limit springs, in body-joint order split by kind.

    ball_axis (B, 3) unit twist axes; ball_swing, ball_twist (B,) limits in rad;
    ball_stiffness, ball_damping (B,) N m/rad and N m s/rad past the limit;
    hinge_low, hinge_high (H,) rad; hinge_stiffness, hinge_damping (H,);
    soft (rad): width of the zone inside each limit where the torque starts to rise.
    """

    ball_axis: np.ndarray
    ball_swing: np.ndarray
    ball_twist: np.ndarray
    ball_stiffness: np.ndarray
    ball_damping: np.ndarray
    hinge_low: np.ndarray
    hinge_high: np.ndarray
    hinge_stiffness: np.ndarray
    hinge_damping: np.ndarray
    soft: float


def _rise(depth: float, soft: float) -> float:
    """Spring extension (rad) for a depth past the soft zone's start: x^2 / (2 soft) across the
    zone (no jolt where it starts), then linear past the limit (depth > soft)."""
    if depth < soft:
        return depth * depth / (2.0 * soft)
    return soft / 2.0 + depth - soft


class JointLimits:
    """Computes the limit torques from one joint's measured state.

    Plain floats, one joint at a time: it runs inside the physics step for the few joints near
    a limit, where numpy's per-call cost on 3-vectors would be larger than the arithmetic."""

    def __init__(self, spec: LimitSpec) -> None:
        self.spec = spec
        self.axes = [tuple(float(x) for x in a) for a in spec.ball_axis]

    def ball_torque(self, i: int, q: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, float, float]:
        """Torque (3,) in the child frame of ball joint i for its quaternion q (x, y, z, w) and
        child-frame angular velocity w."""
        s = self.spec
        soft = s.soft
        x, y, z, qw = q
        if qw < 0.0:
            x, y, z, qw = -x, -y, -z, -qw
        ax, ay, az = self.axes[i]
        along = x * ax + y * ay + z * az
        twist = 2.0 * math.atan2(along, qw)                      # signed, about the axis
        norm = max(math.sqrt(along * along + qw * qw), 1e-12)
        tx, ty, tz, tw = ax * along / norm, ay * along / norm, az * along / norm, qw / norm
        # Swing sw = q * tw^-1 (vector part: tw v - qw t + t x v; scalar part: qw tw + v.t).
        sx = tw * x - qw * tx + (ty * z - tz * y)
        sy = tw * y - qw * ty + (tz * x - tx * z)
        sz = tw * z - qw * tz + (tx * y - ty * x)
        sin_half = math.sqrt(sx * sx + sy * sy + sz * sz)
        swing = 2.0 * math.atan2(sin_half, qw * tw + along * along / norm)
        wx, wy, wz = w
        out_x = out_y = out_z = 0.0
        depth = abs(twist) - (float(s.ball_twist[i]) - soft)
        if depth > 0.0:
            sign = 1.0 if twist > 0.0 else -1.0
            outward = sign * (wx * ax + wy * ay + wz * az)
            mag = float(s.ball_stiffness[i]) * _rise(depth, soft) + float(s.ball_damping[i]) * max(outward, 0.0)
            out_x, out_y, out_z = -sign * mag * ax, -sign * mag * ay, -sign * mag * az
        depth = swing - (float(s.ball_swing[i]) - soft)
        if depth > 0.0 and sin_half > 1e-12:
            # The swing axis d is in the parent frame; in the child frame it is R(q)^T d, and as d
            # is perpendicular to the twist axis a that is d turned by -twist about a.
            dx, dy, dz = sx / sin_half, sy / sin_half, sz / sin_half
            c, n = math.cos(twist), math.sin(twist)
            cx, cy, cz = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
            dx, dy, dz = dx * c - cx * n, dy * c - cy * n, dz * c - cz * n
            outward = wx * dx + wy * dy + wz * dz
            mag = float(s.ball_stiffness[i]) * _rise(depth, soft) + float(s.ball_damping[i]) * max(outward, 0.0)
            out_x, out_y, out_z = out_x - mag * dx, out_y - mag * dy, out_z - mag * dz
        return out_x, out_y, out_z

    def hinge_torque(self, i: int, angle: float, rate: float) -> float:
        """Torque of hinge i at an angle and rate."""
        s = self.spec
        high = angle - (float(s.hinge_high[i]) - s.soft)
        if high > 0.0:
            return -(float(s.hinge_stiffness[i]) * _rise(high, s.soft) + float(s.hinge_damping[i]) * max(rate, 0.0))
        low = (float(s.hinge_low[i]) + s.soft) - angle
        if low > 0.0:
            return float(s.hinge_stiffness[i]) * _rise(low, s.soft) + float(s.hinge_damping[i]) * max(-rate, 0.0)
        return 0.0
