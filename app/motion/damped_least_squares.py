"""The IK's damped least-squares step, compiled (numba): joint velocities for the task rows.

qdot = J^T (J J^T + lambda^2 I)^-1 e + (I - J^T (J J^T + lambda^2 I)^-1 J) r, the task velocities
e (M,) met as far as the damping lets them and the rest pull r (D,) in what the tasks leave
free; written as r + J^T y with (J J^T + lambda^2 I) y = e - J r, solved by Cholesky (the matrix
is symmetric positive definite for any lambda > 0).  Plain loops in a fixed order rather than
BLAS and LAPACK, whose kernels are chosen per CPU and round differently (`app.rotations.dot`):
so the same step on every machine, and a few microseconds instead of numpy's dozen calls.
"""

from __future__ import annotations

import math

import numpy as np

from app.compiled import compiled


@compiled
def dls_velocities(jac: np.ndarray, err: np.ndarray, rest: np.ndarray, damping2: float) -> np.ndarray:
    """Joint velocities (D,) for task rows jac (M, D) asking err (M,), the null space pulled by
    rest (D,), with the damping's square `damping2`."""
    m, d = jac.shape
    a = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(d):
                s += jac[i, k] * jac[j, k]
            a[i, j] = s + damping2 if i == j else s
    b = np.empty(m)
    for i in range(m):
        s = 0.0
        for k in range(d):
            s += jac[i, k] * rest[k]
        b[i] = err[i] - s
    # Cholesky a = l l^T (lower triangle, in place), then l l^T y = b.
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        a[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / a[j, j]
    y = np.empty(m)
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * y[k]
        y[i] = s / a[i, i]
    for i in range(m - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, m):
            s -= a[k, i] * y[k]
        y[i] = s / a[i, i]
    out = rest.copy()
    for k in range(d):
        s = 0.0
        for i in range(m):
            s += jac[i, k] * y[i]
        out[k] += s
    return out
