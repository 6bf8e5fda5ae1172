"""Vision's per-body arithmetic, compiled (numba): Eq. 5's optical flow and the points the
lines of sight aim at.

Both run every tick over the few bodies in view, where numpy's fixed cost per call was most
of their time.  Body by body they do exactly the arithmetic of the array versions they replace
(the same operations in the same order, no fast-math), so runs are what they were, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from app.compiled import compiled


@compiled
def flow(pos: np.ndarray, vel: np.ndarray, angvel: np.ndarray, eyes: np.ndarray,
         k_t: float, k_s: float, k_r: float) -> np.ndarray:
    """Eq. 5 for bodies at pos (K, 3) moving with vel, angvel (K, 3), seen from eyes (3,): (K,),
    k_T |v - d(d.v)| + k_S |d.v| + k_R |d.omega|, d the unit direction from the eyes."""
    out = np.empty(pos.shape[0])
    for i in range(pos.shape[0]):
        dx, dy, dz = pos[i, 0] - eyes[0], pos[i, 1] - eyes[1], pos[i, 2] - eyes[2]
        size = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
        dx, dy, dz = dx / size, dy / size, dz / size
        along = dx * vel[i, 0] + dy * vel[i, 1] + dz * vel[i, 2]
        ax, ay, az = vel[i, 0] - dx * along, vel[i, 1] - dy * along, vel[i, 2] - dz * along
        across = math.sqrt(ax * ax + ay * ay + az * az)
        spin = abs(dx * angvel[i, 0] + dy * angvel[i, 1] + dz * angvel[i, 2])
        out[i] = k_t * across + k_s * abs(along) + k_r * spin
    return out


@compiled
def _cross(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> tuple[float, float, float]:
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@compiled
def aim_points(centre: np.ndarray, radius: np.ndarray, eyes: np.ndarray, cos: np.ndarray, sin: np.ndarray,
               spread: float, up: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """(K, E * count, 3), eye after eye: for each eye (E, 3) and body (centre (K, 3), radius (K,))
    the centre, then count - 1 points around it at `spread` of the radius, at angles with the
    given cos, sin (count - 1,), on the disc facing that eye: first to its side (across `up`,
    or across `forward` for a body straight above or below the eye)."""
    k_count, e_count, count = centre.shape[0], eyes.shape[0], cos.shape[0] + 1
    out = np.empty((k_count, e_count * count, 3))
    for e in range(e_count):
        for k in range(k_count):
            dx, dy, dz = centre[k, 0] - eyes[e, 0], centre[k, 1] - eyes[e, 1], centre[k, 2] - eyes[e, 2]
            size = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
            dx, dy, dz = dx / size, dy / size, dz / size
            sx, sy, sz = _cross(dx, dy, dz, up[0], up[1], up[2])
            if math.sqrt(sx * sx + sy * sy + sz * sz) < 1e-6:
                sx, sy, sz = _cross(dx, dy, dz, forward[0], forward[1], forward[2])
            size = math.sqrt(sx * sx + sy * sy + sz * sz)
            sx, sy, sz = sx / size, sy / size, sz / size
            ux, uy, uz = _cross(sx, sy, sz, dx, dy, dz)
            r = spread * radius[k]
            row = e * count
            out[k, row, 0], out[k, row, 1], out[k, row, 2] = centre[k, 0], centre[k, 1], centre[k, 2]
            for c in range(count - 1):
                out[k, row + 1 + c, 0] = centre[k, 0] + r * (cos[c] * sx + sin[c] * ux)
                out[k, row + 1 + c, 1] = centre[k, 1] + r * (cos[c] * sy + sin[c] * uy)
                out[k, row + 1 + c, 2] = centre[k, 2] + r * (cos[c] * sz + sin[c] * uz)
    return out
