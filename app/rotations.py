"""Quaternions and rotation vectors, vectorised over leading axes.

Quaternions are (x, y, z, w) like pybullet's.  Arrays carry their shapes in the names'
docstrings: `q` is (..., 4), `v` is (..., 3), a rotation matrix is (..., 3, 3).
"""

from __future__ import annotations

import numpy as np

#: `quat_to_matrix`'s entries m_rc, row by row, each 2 (a + sign b) of two products of the
#: quaternion's components (x, y, z, w = 0..3), as flat indices i * 4 + j into their 4x4 outer
#: product; the diagonal's entries are then 1 - that.
_MATRIX_FIRST = np.array([5, 1, 2, 1, 0, 6, 2, 6, 0])     # yy xy xz xy xx yz xz yz xx
_MATRIX_SECOND = np.array([10, 11, 7, 11, 10, 3, 7, 3, 5])  # zz zw yw zw zz xw yw xw yy
_MATRIX_SIGN = np.array([1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
_MATRIX_DIAGONAL = np.array([0, 4, 8])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4):
    m00 = 1 - 2 (yy + zz), m01 = 2 (xy - zw), m02 = 2 (xz + yw),
    m10 = 2 (xy + zw), m11 = 1 - 2 (xx + zz), m12 = 2 (yz - xw),
    m20 = 2 (xz - yw), m21 = 2 (yz + xw), m22 = 1 - 2 (xx + yy),
    all nine from one outer product (a dozen numpy calls, not forty)."""
    q = np.asarray(q, dtype=float)
    products = (q[..., :, None] * q[..., None, :]).reshape(q.shape[:-1] + (16,))
    m = 2.0 * (products[..., _MATRIX_FIRST] + products[..., _MATRIX_SECOND] * _MATRIX_SIGN)
    m[..., _MATRIX_DIAGONAL] = 1.0 - m[..., _MATRIX_DIAGONAL]
    return m.reshape(q.shape[:-1] + (3, 3))


def norm(v: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean lengths of vectors (..., n) of floats over the last axis: np.linalg.norm's own
    arithmetic over an axis (the same bits) without its argument checks, which cost more than the
    sum.  Of a single vector np.linalg.norm takes BLAS's dot instead, which this avoids (`dot`)."""
    v = np.asarray(v, dtype=float)
    return np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=keepdims))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products over the last axis of vectors (..., n), broadcast (a matrix (r, n) with a
    vector (n,) is the matrix times the vector).  numpy's elementwise arithmetic, not BLAS's:
    OpenBLAS picks its kernels by the CPU (and OPENBLAS_CORETYPE), and they round small products
    differently, so a run that used `@` would part on another machine."""
    return np.add.reduce(np.asarray(a, dtype=float) * np.asarray(b, dtype=float), axis=-1)


def transposed_times(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m.T @ v for a matrix (r, c) and a vector (r,): (c,), the sum over rows of v_i m_i (as
    `dot`, without BLAS).  With a rotation matrix: a world vector in that frame."""
    return np.add.reduce(np.asarray(m, dtype=float) * np.asarray(v, dtype=float)[:, None], axis=0)


def matrix_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b of matrices (r, k) and (k, c): (r, c) (as `dot`, without BLAS)."""
    return np.add.reduce(np.asarray(a, dtype=float)[:, :, None] * np.asarray(b, dtype=float)[None, :, :], axis=1)


#: Component orders for `cross`: (a x b)_i = a[_NEXT]_i b[_LAST]_i - a[_LAST]_i b[_NEXT]_i.
_NEXT, _LAST = np.array([1, 2, 0]), np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of vectors (..., 3), broadcast; much cheaper than np.cross on small arrays
    (four gathers, two products and a difference: the same arithmetic per component)."""
    return a[..., _NEXT] * b[..., _LAST] - a[..., _LAST] * b[..., _NEXT]


#: `quat_multiply`'s terms: for each output component (x, y, z, w), the four products a_i b_j
#: it sums, as flat indices i * 4 + j into the 4x4 outer product, in the order they are added.
_HAMILTON_TERMS = np.array([[3 * 4 + 0, 0 * 4 + 3, 1 * 4 + 2, 2 * 4 + 1],
                            [3 * 4 + 1, 0 * 4 + 2, 1 * 4 + 3, 2 * 4 + 0],
                            [3 * 4 + 2, 0 * 4 + 1, 1 * 4 + 0, 2 * 4 + 3],
                            [3 * 4 + 3, 0 * 4 + 0, 1 * 4 + 1, 2 * 4 + 2]])
#: Each term's sign (adding a negated product is exactly subtracting it).
_HAMILTON_SIGNS = np.array([[1.0, 1.0, 1.0, -1.0],
                            [1.0, -1.0, 1.0, 1.0],
                            [1.0, 1.0, -1.0, 1.0],
                            [1.0, -1.0, -1.0, -1.0]])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a*b of quaternions (..., 4), broadcast:
    x = aw bx + ax bw + ay bz - az by, y = aw by - ax bz + ay bw + az bx,
    z = aw bz + ax by - ay bx + az bw, w = aw bw - ax bx - ay by - az bz, added left to right.
    All sixteen products are taken in one outer product (a few numpy calls, not thirty)."""
    products = np.asarray(a)[..., :, None] * np.asarray(b)[..., None, :]
    terms = products.reshape(products.shape[:-2] + (16,))[..., _HAMILTON_TERMS] * _HAMILTON_SIGNS
    return terms[..., 0] + terms[..., 1] + terms[..., 2] + terms[..., 3]


#: `quat_conjugate`'s factors: the vector part negated.
_CONJUGATE = np.array([-1.0, -1.0, -1.0, 1.0])


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (..., 4)."""
    return q * _CONJUGATE


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) (axis times angle, angle in [0, pi]) of quaternions (..., 4)."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    v = q[..., :3]
    s = norm(v)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return v * scale[..., None]


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3)."""
    angle = norm(v)
    half = angle / 2.0
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-12), 0.5)
    out = np.empty(angle.shape + (4,))
    out[..., :3] = v * scale[..., None]
    out[..., 3] = np.cos(half)
    return out


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in radians between vectors (..., 3), robust near 0 and pi."""
    return np.arctan2(norm(cross(a, b)), np.sum(a * b, axis=-1))


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) scaled to length 1 (zero vectors stay zero)."""
    n = norm(v, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def clamp_swing_twist(q: np.ndarray, axis: np.ndarray, swing: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Limit quaternions (B, 4) to a swing cone and a twist range about unit axes (B, 3).

    q = swing * twist, with twist the rotation about `axis`; each part's angle is clamped
    (swing (B,) and twist (B,) in radians), which is how ball joints' limits are stated."""
    q = np.where(q[:, 3:4] < 0.0, -q, q)
    along = np.sum(q[:, :3] * axis, axis=1)
    tw = np.concatenate([axis * along[:, None], q[:, 3:4]], axis=1)
    tw /= np.maximum(norm(tw, keepdims=True), 1e-12)
    sw = quat_multiply(q, quat_conjugate(tw))
    # Both parts (twist rows first) through each step at once: the same arithmetic per row.
    n = len(q)
    vec = quat_to_rotvec(np.concatenate([tw, sw]))
    size = norm(vec)
    vec *= (np.minimum(size, np.concatenate([twist, swing])) / np.maximum(size, 1e-12))[:, None]
    parts = rotvec_to_quat(vec)
    return quat_multiply(parts[n:], parts[:n])
