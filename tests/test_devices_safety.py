"""Every safety rule: clamp, ramp, engage, stale, pause, disconnect, exit, exception."""

from __future__ import annotations

import numpy as np
import pytest

from app.devices.base import DeviceSpec
from app.devices.safety import SafetyFilter, SafetySettings

SPEC = DeviceSpec("test", True, False, True, max_force=3.0, max_stiffness=1000.0, max_torque=0.1)
ZERO = np.zeros(3)
SMALL = np.array([0.05, 0.0, 0.0])
BIG = np.array([0.0, 0.0, 10.0])


def engaged(settings: SafetySettings | None = None) -> SafetyFilter:
    """A filter that has engaged at t = 0.1 under a small force (no ramp unless `settings` say)."""
    safety = SafetyFilter(SPEC, settings or SafetySettings(ramp_time=0.0, engage_hold=0.1))
    for t in (0.0, 0.05, 0.1):
        safety.apply(SMALL, ZERO, t, state_age=0.0)
    assert safety.engaged
    return safety


def test_clamp_keeps_direction() -> None:
    force, torque = engaged().apply(BIG, np.array([1.0, 0, 0]), 0.2, state_age=0.0)
    assert np.linalg.norm(force) == pytest.approx(SPEC.max_force) and force[2] > 0 and force[0] == 0
    assert np.linalg.norm(torque) == pytest.approx(0.1)


def test_ramps_in_over_two_seconds() -> None:
    safety = engaged(SafetySettings(ramp_time=2.0, engage_hold=0.1))  # the ramp starts at 0.1
    force = np.array([1.0, 0.0, 0.0])
    levels = [safety.apply(force, ZERO, t, state_age=0.0)[0][0] for t in (0.1, 0.6, 1.1, 2.1, 5.0)]
    assert levels == pytest.approx([0.0, 0.25, 0.5, 1.0, 1.0])
    assert safety.reason == "ok"


def test_engages_only_after_force_stays_small() -> None:
    """At start the device is inside something (2 N): nothing until it stays under 0.2 N for 0.1 s."""
    safety = SafetyFilter(SPEC, SafetySettings(ramp_time=0.0, engage_hold=0.1, engage_below=0.2))
    for t in np.arange(0.0, 1.0, 0.01):
        assert not safety.apply(np.array([2.0, 0, 0]), ZERO, t, state_age=0.0)[0].any()
    assert safety.reason == "waiting to engage"
    assert not safety.apply(np.array([0.1, 0, 0]), ZERO, 1.0, state_age=0.0)[0].any()
    assert not safety.apply(np.array([0.3, 0, 0]), ZERO, 1.05, state_age=0.0)[0].any()  # resets the wait
    assert not safety.apply(np.array([0.1, 0, 0]), ZERO, 1.1, state_age=0.0)[0].any()
    assert not safety.apply(np.array([0.1, 0, 0]), ZERO, 1.15, state_age=0.0)[0].any()
    assert safety.apply(np.array([0.1, 0, 0]), ZERO, 1.21, state_age=0.0)[0][0] == pytest.approx(0.1)


def test_a_long_stale_spell_zeroes_and_restarts_the_ramp() -> None:
    safety = engaged(SafetySettings(ramp_time=1.0, engage_hold=0.1, stale_after=0.005, resume_within=0.25))
    force = np.array([1.0, 0.0, 0.0])
    assert safety.apply(force, ZERO, 1.2, state_age=0.001)[0][0] == pytest.approx(1.0)
    assert not safety.apply(force, ZERO, 1.3, state_age=0.006)[0].any()
    assert safety.reason == "stale" and safety.engaged
    assert not safety.apply(force, ZERO, 1.4, state_age=None)[0].any()  # no state at all
    assert not safety.apply(force, ZERO, 1.56, state_age=0.3)[0].any()
    assert safety.apply(force, ZERO, 1.6, state_age=0.001)[0][0] == 0.0   # fresh after 0.3 s: ramp from 0
    assert safety.apply(force, ZERO, 2.1, state_age=0.001)[0][0] == pytest.approx(0.5)


def test_a_short_stale_spell_ramps_back_to_where_it_was_without_a_step() -> None:
    """A hiccup of the simulation (a slow tick, a 50 ms pause) zeroes the force while it lasts,
    then the force comes back over `resume_ramp`, not over the whole `ramp_time`."""
    settings = SafetySettings(ramp_time=2.0, engage_hold=0.1, stale_after=0.005, resume_within=0.25,
                              resume_ramp=0.02)
    safety = engaged(settings)
    force = np.array([1.0, 0.0, 0.0])
    assert safety.apply(force, ZERO, 4.0, state_age=0.001)[0][0] == pytest.approx(1.0)  # fully ramped in
    for t in np.arange(4.001, 4.05, 0.001):  # 50 ms stale
        assert not safety.apply(force, ZERO, t, state_age=0.006 + (t - 4.001))[0].any()
    levels = [safety.apply(force, ZERO, 4.05 + k * 0.001, state_age=0.001)[0][0] for k in range(30)]
    assert levels[0] == 0.0 and max(np.diff(levels)) <= 0.051   # back without a step: 1/20 a ms
    assert levels[25] == pytest.approx(1.0) and safety.reason == "ok"
    # in the middle of the first ramp in (begun at 0.1), it comes back to where that ramp is by then
    safety = engaged(settings)
    assert safety.apply(force, ZERO, 1.0, state_age=0.001)[0][0] == pytest.approx(0.45)
    assert not safety.apply(force, ZERO, 1.01, state_age=0.01)[0].any()
    assert safety.apply(force, ZERO, 1.02, state_age=0.001)[0][0] == 0.0
    assert safety.apply(force, ZERO, 1.05, state_age=0.001)[0][0] == pytest.approx(0.475)
    assert safety.reason == "ramping"


@pytest.mark.parametrize("rule", ["paused", "disconnected", "exit", "fault"])
def test_zero_and_disengage(rule: str) -> None:
    """Pause, disconnect, exit and an exception: zero now, and force must engage again after."""
    safety = engaged()
    assert safety.apply(SMALL, ZERO, 0.2, state_age=0.0)[0].any()
    if rule == "paused":
        force, torque = safety.apply(SMALL, ZERO, 0.3, state_age=0.0, paused=True)
    elif rule == "disconnected":
        force, torque = safety.apply(SMALL, ZERO, 0.3, state_age=0.0, connected=False)
    elif rule == "exit":
        force, torque = safety.exit()
    else:
        force, torque = safety.fault()
    assert not force.any() and not torque.any()
    assert safety.reason == rule and not safety.engaged
    assert not safety.apply(SMALL, ZERO, 0.31, state_age=0.0)[0].any()


def test_non_finite_command_is_a_fault() -> None:
    safety = engaged()
    force, _ = safety.apply(np.array([np.nan, 0, 0]), ZERO, 0.2, state_age=0.0)
    assert not force.any() and safety.reason == "fault"


def test_device_without_force_gets_nothing() -> None:
    safety = SafetyFilter(DeviceSpec("input", True, True, False))
    assert not safety.apply(SMALL, ZERO, 0.0, state_age=0.0)[0].any() and safety.reason == "no force"
