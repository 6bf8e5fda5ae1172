"""The working memory's forward model, compiled (numba): where a remembered object is now.

`WorkingMemory.predict` asks it every tick, for every object seen (to measure surprise) and
every object remembered out of sight (to place it).  Each row follows its mode's formula:

- HAND (the visitor's hand) coasts on at its last velocity for `hand_coast` s, then stops;
- CARRIED (near that hand) moves with the hand's last velocity the same way;
- TABLE rolls or slides straight on, decelerating at `table_deceleration`, and stops;
- FLIGHT falls under gravity and lands on the table (if it was above it) or the floor;
- STILL stays.

Row by row this is the arithmetic the numpy version did over all rows with `np.where` (the
same operations in the same order, no fast-math), so runs are what they were, bit for bit;
`tests/test_forward_model.py` checks each mode's path.
"""

from __future__ import annotations

import math

import numpy as np

from app.compiled import compiled
from app.physics import GRAVITY

#: Modes of the forward model.
STILL, TABLE, FLIGHT, CARRIED, HAND = 0, 1, 2, 3, 4
_G = np.array([0.0, 0.0, GRAVITY])
_HALF_G = 0.5 * _G  # (0.5 g) t t, as the formula reads


@compiled
def predict_rows(p: np.ndarray, v: np.ndarray, mode: np.ndarray, radius: np.ndarray, tau: np.ndarray,
                 hand_vel: np.ndarray, hand_coast: float, deceleration: float, table: np.ndarray,
                 floor: float, on_table_gap: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions (R, 3), velocities (R, 3)) of R objects `tau` (R,) s after each was last
    sensed at p, v (R, 3) in `mode` (R,) with `radius` (R,); `table` is (x0, x1, y0, y1, top)."""
    n = p.shape[0]
    pos, vel = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        t = tau[i]
        coast = min(t, hand_coast)
        coasting = 1.0 if t < hand_coast else 0.0
        m = mode[i]
        for k in range(3):
            if m == HAND:
                pos[i, k], vel[i, k] = p[i, k] + v[i, k] * coast, v[i, k] * coasting
            elif m == CARRIED:
                pos[i, k], vel[i, k] = p[i, k] + hand_vel[k] * coast, hand_vel[k] * coasting
            else:
                pos[i, k], vel[i, k] = p[i, k], 0.0
        if m == TABLE:
            speed = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            run = min(t, speed / deceleration) if deceleration > 0 else t
            for k in range(2):
                direction = v[i, k] / max(speed, 1e-9)
                pos[i, k] = p[i, k] + direction * (speed * run - 0.5 * deceleration * run * run)
                vel[i, k] = direction * max(speed - deceleration * t, 0.0)
        elif m == FLIGHT:
            fx = p[i, 0] + v[i, 0] * t + _HALF_G[0] * t * t
            fy = p[i, 1] + v[i, 1] * t + _HALF_G[1] * t * t
            fz = p[i, 2] + v[i, 2] * t + _HALF_G[2] * t * t
            over = (table[0] <= fx and fx <= table[1] and table[2] <= fy and fy <= table[3]
                    and p[i, 2] - radius[i] >= table[4] - on_table_gap)
            ground = (table[4] if over else floor) + radius[i]
            landed = fz < ground
            pos[i, 0], pos[i, 1], pos[i, 2] = fx, fy, ground if landed else fz
            for k in range(3):
                vel[i, k] = 0.0 if landed else v[i, k] + _G[k] * t
    return pos, vel
