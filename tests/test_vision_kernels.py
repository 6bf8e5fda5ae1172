"""The compiled vision arithmetic gives the bits of the array arithmetic it replaced."""

import numpy as np
import pytest

from app.rotations import cross, norm
from app.senses.vision import _FORWARD, _UP, POINT_SPREAD, _rim
from app.senses.vision_kernels import aim_points, flow


def _flow_numpy(pos, vel, angvel, eyes, k_t, k_s, k_r):
    d = pos - eyes
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    along = np.sum(d * vel, axis=1)
    across = np.linalg.norm(vel - d * along[:, None], axis=1)
    spin = np.abs(np.sum(d * angvel, axis=1))
    return k_t * across + k_s * np.abs(along) + k_r * spin


def _points_numpy(centre, radius, eyes, count):
    k, e = len(centre), len(eyes)
    d = centre[None, :, :] - eyes[:, None, :]
    d /= np.maximum(norm(d, keepdims=True), 1e-9)
    side = cross(d, _UP)
    small = norm(side) < 1e-6
    if small.any():
        side[small] = cross(d[small], _FORWARD)
    side /= norm(side, keepdims=True)
    up = cross(side, d)
    r = (POINT_SPREAD * radius)[:, None, None]
    cos, sin = _rim(count)
    around = centre[:, None, :] + r * (cos[:, None] * side[..., None, :] + sin[:, None] * up[..., None, :])
    points = np.empty((e, k, count, 3))
    points[:, :, 0] = centre
    points[:, :, 1:] = around
    return points.transpose(1, 0, 2, 3).reshape(k, e * count, 3)


@pytest.mark.parametrize("seed", range(5))
def test_optical_flow_is_the_array_arithmetic_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    pos, vel, angvel = rng.normal(size=(7, 3)), rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    eyes = rng.normal(size=3)
    pos[0] = eyes  # a body at the eyes: the direction's floor
    got = flow(pos, vel, angvel, eyes, 1.0, 0.5, 0.1)
    assert np.array_equal(got, _flow_numpy(pos, vel, angvel, eyes, 1.0, 0.5, 0.1))


@pytest.mark.parametrize("seed", range(5))
def test_aim_points_are_the_array_arithmetic_bit_for_bit(seed):
    rng = np.random.default_rng(50 + seed)
    eyes = rng.normal(scale=0.05, size=(2, 3))
    centre = rng.normal(size=(6, 3))
    centre[0] = eyes[0] + [0.0, 0.0, 0.4]  # straight above the left eye: the side turns across forward
    radius = rng.uniform(0.02, 0.2, 6)
    for count in (3, 5):
        cos, sin = _rim(count)
        got = aim_points(centre, radius, eyes, cos, sin, POINT_SPREAD, _UP, _FORWARD)
        assert np.array_equal(got, _points_numpy(centre, radius, eyes, count))
