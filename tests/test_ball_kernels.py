"""The compiled ball-joint arithmetic gives the bits of `app.rotations`' array functions."""

import numpy as np
import pytest

from app.motion.ball_kernels import advance_reference, reference_error, rotvecs
from app.rotations import clamp_swing_twist, norm, quat_conjugate, quat_multiply, quat_to_rotvec, rotvec_to_quat


def _unit(rng, shape):
    v = rng.normal(size=shape)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _advance_numpy(ref, step, measured, axes, swing, twist, max_lead):
    """The controller's reference step as the array functions do it."""
    q = quat_multiply(ref, rotvec_to_quat(step))
    vec = quat_to_rotvec(clamp_swing_twist(q, axes, swing, twist))
    lead = quat_to_rotvec(quat_multiply(quat_conjugate(measured), rotvec_to_quat(vec)))
    size = norm(lead)
    lead *= (np.minimum(size, max_lead) / np.maximum(size, 1e-12))[:, None]
    return quat_multiply(measured, rotvec_to_quat(lead))


@pytest.mark.parametrize("seed", range(6))
def test_the_reference_step_is_the_array_functions_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    b = 12
    ref, measured = _unit(rng, (b, 4)), _unit(rng, (b, 4))
    step = rng.normal(scale=0.05, size=(b, 3))
    step[0] = 0.0                                  # no step: the zero rotation's own branch
    axes = _unit(rng, (b, 3))
    swing, twist = rng.uniform(0.1, 2.0, b), rng.uniform(0.1, 2.0, b)
    max_lead = float(np.radians(25.0))
    got = advance_reference(ref, step, measured, axes, swing, twist, max_lead)
    assert np.array_equal(got, _advance_numpy(ref, step, measured, axes, swing, twist, max_lead))


@pytest.mark.parametrize("seed", range(6))
def test_the_spring_error_is_the_array_functions_bit_for_bit(seed):
    rng = np.random.default_rng(100 + seed)
    b = 12
    ref, measured = _unit(rng, (b, 4)), _unit(rng, (b, 4))
    lean = rng.normal(scale=0.2, size=(b, 3))
    want = quat_to_rotvec(quat_multiply(quat_conjugate(measured), quat_multiply(ref, rotvec_to_quat(lean))))
    assert np.array_equal(reference_error(measured, ref, lean, True), want)
    assert np.array_equal(reference_error(measured, ref, lean, False),
                          quat_to_rotvec(quat_multiply(quat_conjugate(measured), ref)))
    assert np.array_equal(rotvecs(ref), quat_to_rotvec(ref))


def test_a_reference_past_its_limits_is_brought_back_within_them():
    """A reference pushed 90 degrees about a joint's twist axis comes back to its 30 degree twist limit."""
    axes = np.array([[0.0, 0.0, 1.0]])
    ref = np.array([[0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]])
    out = advance_reference(ref, np.zeros((1, 3)), ref.copy(), axes, np.array([0.5]), np.array([np.radians(30.0)]),
                            float(np.radians(180.0)))
    assert np.degrees(np.linalg.norm(quat_to_rotvec(out))) == pytest.approx(30.0)


def test_the_kernels_still_run_where_no_cache_can_be_written(tmp_path):
    """With nowhere to keep compiled code (numba finds no cache folder it may write: a read-only
    install and home, imitated by offering it no usable cache locator), the kernels compile in
    the process and the creature runs: a scenario gives the same trace as with the cache."""
    import os
    import subprocess
    import sys

    from conftest import ROOT, SCENARIOS

    traces = []
    for name, extra in (("nowhere", {"NUMBA_CACHE_LOCATOR_CLASSES": "IPythonCacheLocator"}), ("cached", {})):
        out = tmp_path / f"{name}.jsonl"
        run = [sys.executable, "-m", "app", "scenario", str(SCENARIOS / "push_head.toml"), "--trace", str(out)]
        result = subprocess.run(run, capture_output=True, text=True, cwd=ROOT, env={**os.environ, **extra},
                                timeout=300)
        assert result.returncode == 0, result.stderr
        traces.append(out.read_text(encoding="utf-8").splitlines())
    assert len(traces[0]) > 10
    assert traces[0] == traces[1]
