"""The body controller's ball-joint arithmetic, compiled (numba), one joint at a time.

The controller keeps a reference pose per ball joint (B unit quaternions) and every control
tick advances it by the IK step, clamps it to the joint's swing cone and twist range, keeps it
within `ik.max_lead_deg` of the measured pose, and turns the gap to the measured pose into the
PD spring's error.  As numpy array operations on B (about a dozen) rows that is some forty
calls whose fixed cost is most of the tick's motion time; here each is one compiled loop.

Each kernel does, row by row, exactly the arithmetic of `app.rotations`' functions (the same
operations in the same order, no fast-math), so it gives the same bits:
`tests/test_ball_kernels.py` holds them to those functions on random poses.
"""

from __future__ import annotations

import math

import numpy as np

from app.compiled import compiled

#: Below this a rotation vector's length, or a vector part's, counts as zero (as in app.rotations).
TINY = 1e-12


@compiled
def _multiply(ax: float, ay: float, az: float, aw: float,
              bx: float, by: float, bz: float, bw: float) -> tuple[float, float, float, float]:
    """Hamilton product a*b, the terms added left to right as `quat_multiply` adds them."""
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


@compiled
def _to_quat(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """`rotvec_to_quat` of one rotation vector."""
    angle = math.sqrt(x * x + y * y + z * z)
    half = angle / 2.0
    scale = math.sin(half) / max(angle, TINY) if angle > TINY else 0.5
    return x * scale, y * scale, z * scale, math.cos(half)


@compiled
def _to_rotvec(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """`quat_to_rotvec` of one quaternion."""
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    angle = 2.0 * math.atan2(s, w)
    scale = angle / max(s, TINY) if s > TINY else 2.0
    return x * scale, y * scale, z * scale


@compiled
def _shorten(x: float, y: float, z: float, most: float) -> tuple[float, float, float]:
    """A rotation vector scaled down to length `most` if longer (as `clamp_swing_twist` and the
    lead limit do it: times min(size, most) / max(size, TINY))."""
    size = math.sqrt(x * x + y * y + z * z)
    factor = min(size, most) / max(size, TINY)
    return x * factor, y * factor, z * factor


@compiled
def _clamp(x: float, y: float, z: float, w: float, ax: float, ay: float, az: float,
           swing: float, twist: float) -> tuple[float, float, float, float]:
    """`clamp_swing_twist` of one quaternion about its unit twist axis."""
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    along = x * ax + y * ay + z * az
    tx, ty, tz, tw = ax * along, ay * along, az * along, w
    size = max(math.sqrt(tx * tx + ty * ty + tz * tz + tw * tw), TINY)
    tx, ty, tz, tw = tx / size, ty / size, tz / size, tw / size
    sx, sy, sz, sw = _multiply(x, y, z, w, -tx, -ty, -tz, tw)
    vx, vy, vz = _to_rotvec(tx, ty, tz, tw)
    vx, vy, vz = _shorten(vx, vy, vz, twist)
    tx, ty, tz, tw = _to_quat(vx, vy, vz)
    vx, vy, vz = _to_rotvec(sx, sy, sz, sw)
    vx, vy, vz = _shorten(vx, vy, vz, swing)
    sx, sy, sz, sw = _to_quat(vx, vy, vz)
    return _multiply(sx, sy, sz, sw, tx, ty, tz, tw)


@compiled
def advance_reference(ref: np.ndarray, step: np.ndarray, measured: np.ndarray, axes: np.ndarray,
                      swing: np.ndarray, twist: np.ndarray, max_lead: float) -> np.ndarray:
    """The next reference (B, 4): ref (B, 4) turned by the IK step's rotation vectors (B, 3),
    clamped to each joint's swing cone and twist range (radians (B,), about unit `axes` (B, 3)),
    then brought within `max_lead` rad of the measured pose (B, 4)."""
    out = np.empty_like(ref)
    for i in range(ref.shape[0]):
        dx, dy, dz, dw = _to_quat(step[i, 0], step[i, 1], step[i, 2])
        x, y, z, w = _multiply(ref[i, 0], ref[i, 1], ref[i, 2], ref[i, 3], dx, dy, dz, dw)
        x, y, z, w = _clamp(x, y, z, w, axes[i, 0], axes[i, 1], axes[i, 2], swing[i], twist[i])
        x, y, z, w = _to_quat(*_to_rotvec(x, y, z, w))
        mx, my, mz, mw = measured[i, 0], measured[i, 1], measured[i, 2], measured[i, 3]
        lx, ly, lz = _to_rotvec(*_multiply(-mx, -my, -mz, mw, x, y, z, w))
        lx, ly, lz = _shorten(lx, ly, lz, max_lead)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = _multiply(mx, my, mz, mw, *_to_quat(lx, ly, lz))
    return out


@compiled
def reference_error(measured: np.ndarray, ref: np.ndarray, lean: np.ndarray, leaning: bool) -> np.ndarray:
    """The PD spring's error (B, 3): the rotation vector from the measured pose (B, 4) to the
    reference (B, 4), the reference first turned by the rotation vectors `lean` (B, 3) when
    `leaning` (the controller's lean and its lean towards a hand held out)."""
    out = np.empty((ref.shape[0], 3))
    for i in range(ref.shape[0]):
        x, y, z, w = ref[i, 0], ref[i, 1], ref[i, 2], ref[i, 3]
        if leaning:
            x, y, z, w = _multiply(x, y, z, w, *_to_quat(lean[i, 0], lean[i, 1], lean[i, 2]))
        out[i, 0], out[i, 1], out[i, 2] = _to_rotvec(
            *_multiply(-measured[i, 0], -measured[i, 1], -measured[i, 2], measured[i, 3], x, y, z, w))
    return out


@compiled
def rotvecs(q: np.ndarray) -> np.ndarray:
    """`quat_to_rotvec` of quaternions (B, 4): rotation vectors (B, 3)."""
    out = np.empty((q.shape[0], 3))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _to_rotvec(q[i, 0], q[i, 1], q[i, 2], q[i, 3])
    return out
