"""Idle monitor counts, and the kiosk driver's config changes are undone when no longer wanted."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest

from app.config import load_config
from app.kiosk.controller import KioskDriver
from app.kiosk.idle import IdleBehaviour, IdleMonitor, Input
from app.kiosk.kiosk_config import load_kiosk_config
from app.kiosk.reset import RESET_OVERRIDES, InitialScene, SceneReset
from app.runtime import Runtime
from app.settings import get_dotted
from app.world.state import ContactReading, WorldState

IDLE = load_kiosk_config().idle


@pytest.fixture(scope="module")
def state() -> Iterator[WorldState]:
    runtime = Runtime(load_config())
    yield runtime.snapshot.state
    runtime.close()


def touch() -> ContactReading:
    z = np.zeros(3)
    return ContactReading("chest", 1, "pointer", "pointer", z, z, 2.0, z)


def test_counts_touches_grabs_throws_and_sessions(state: WorldState) -> None:
    m = IdleMonitor(IDLE, 0.0)
    moved = dataclasses.replace(state, pointer_target=state.pointer_target + [0.05, 0, 0])
    assert m.observe(0.0, state, [Input("move")], True).new_session
    a = m.observe(0.02, dataclasses.replace(moved, contacts=(touch(),)), [], True)
    assert a.touches == 1 and a.interacted
    assert m.observe(0.04, dataclasses.replace(moved, contacts=(touch(),)), [], True).touches == 0  # same touch
    held = dataclasses.replace(moved, held="redapple")
    assert m.observe(0.06, held, [], True).grabs == 1
    assert m.observe(0.08, held, [], True).grabs == 0
    vel = state.obj_vel.copy()
    vel[state.index("redapple")] = [2.0, 0.0, 0.0]
    assert m.observe(0.10, moved, [], True).throws == 0  # released now; speed is read next time
    assert m.observe(0.12, dataclasses.replace(moved, obj_vel=vel), [], True).throws == 1
    assert not m.observe(10.0, moved, [], True).interacted  # a still hand is nobody
    assert m.idle_for(10.0) == pytest.approx(10.0 - 0.06, abs=0.1)
    assert not m.observe(20.0, moved, [Input("move")], True).new_session  # 10 s pause < session_gap
    assert m.observe(20.0 + IDLE.session_gap, moved, [Input("button")], True).new_session


def test_lying_hand_touched_by_the_creature_is_not_a_visitor(state: WorldState) -> None:
    m = IdleMonitor(IDLE, 0.0)
    for i in range(100):
        a = m.observe(5.0 + i * 0.02, dataclasses.replace(state, contacts=(touch(),)), [], True)
        assert not a.interacted and a.touches == 0
    assert m.idle_for(7.0) == 7.0


def test_kiosk_motion_is_not_interaction(state: WorldState) -> None:
    m = IdleMonitor(IDLE, 0.0)
    m.observe(0.0, state, [], False)
    moved = dataclasses.replace(state, pointer_target=state.pointer_target + [0.3, 0, 0], held="redapple")
    assert not m.observe(0.02, moved, [], False).interacted


def test_driver_restores_config_it_changed() -> None:
    config = load_config()
    runtime = Runtime(config)
    try:
        driver = KioskDriver()
        runtime.driver = driver
        driver.idle = IdleBehaviour(IDLE, config.pointer.start)
        runtime.tick()
        assert runtime.config.attention.k_T == pytest.approx(config.attention.k_T * IDLE.attention_gain)
        driver.idle = None
        driver.reset = SceneReset(InitialScene.capture(runtime.snapshot.state), 0.2, 0.0)
        runtime.tick()
        assert runtime.config.attention.k_T == config.attention.k_T
        for key, value in RESET_OVERRIDES.items():
            assert get_dotted(runtime.config, key) == value
        driver.reset = None
        runtime.tick()
        for key in RESET_OVERRIDES:
            assert get_dotted(runtime.config, key) == get_dotted(config, key)
    finally:
        runtime.close()
