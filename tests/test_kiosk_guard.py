"""Self-repair: non-finite states, flung bodies and spinning joints are repaired, counted and logged."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.config import load_config
from app.kiosk.controller import KioskController
from app.kiosk.counters import Counters
from app.kiosk.guard import InstabilityGuard
from app.kiosk.idle import Input
from app.kiosk.kiosk_config import load_kiosk_config
from app.runtime import NoInput

KIOSK = load_kiosk_config()


@pytest.fixture
def controller(tmp_path: Path) -> Iterator[KioskController]:
    c = KioskController(load_config(), KIOSK, counters=Counters(tmp_path / "c.sqlite3"))
    yield c
    c.close()


def test_sound_state_passes(controller: KioskController) -> None:
    guard = InstabilityGuard(KIOSK.stability, controller.initial)
    for _ in range(5):
        assert guard.check(controller.runtime.tick().state) is None


@pytest.mark.parametrize("field", ["obj_pos", "link_com", "ball_w", "hinge_q", "pointer_force"])
def test_non_finite_is_found(controller: KioskController, field: str) -> None:
    state = controller.runtime.snapshot.state
    bad = np.array(getattr(state, field), dtype=float)
    bad.flat[0] = np.nan
    trouble = InstabilityGuard(KIOSK.stability, controller.initial).check(dataclasses.replace(state, **{field: bad}))
    assert trouble is not None and trouble.kind == "non-finite" and trouble.action == "rebuild"


def test_joint_speed_needs_consecutive_ticks(controller: KioskController) -> None:
    guard = InstabilityGuard(KIOSK.stability, controller.initial)
    state = controller.runtime.snapshot.state
    fast = dataclasses.replace(state, hinge_w=np.full_like(state.hinge_w, 100.0))
    assert guard.check(fast) is None and guard.check(fast) is None
    assert guard.check(state) is None  # one hard hit, then calm: not a fault
    results = [guard.check(fast) for _ in range(KIOSK.stability.speed_grace_ticks)]
    assert results[-1] is not None and results[-1].kind == "joint-speed"


def test_flung_link_is_found(controller: KioskController) -> None:
    state = controller.runtime.snapshot.state
    link_com = state.link_com.copy()
    link_com[5] += [0.0, 0.0, 3.0]
    trouble = InstabilityGuard(KIOSK.stability, controller.initial).check(dataclasses.replace(state, link_com=link_com))
    assert trouble is not None and trouble.kind == "flung" and trouble.action == "rebuild"


def test_injected_non_finite_rebuilds_runtime(controller: KioskController) -> None:
    c = controller
    old = c.runtime
    for _ in range(10):
        c.runtime.tick()
        c.frame([Input("move")], wall=c.now)
    t_before = c.now
    state = c.runtime.snapshot.state
    pos = state.obj_pos.copy()
    pos[2, 0] = np.inf
    c.runtime.snapshot = dataclasses.replace(c.runtime.snapshot, state=dataclasses.replace(state, obj_pos=pos))
    result = c.frame((), wall=c.now)
    assert result.rebuilt and result.trouble.kind == "non-finite"
    assert c.runtime is not old and c.runtime.driver is c.driver
    assert c.now >= t_before  # kiosk time runs on across the rebuild
    for _ in range(20):
        c.runtime.tick()
        assert c.frame((), wall=c.now).trouble is None
    state = c.runtime.snapshot.state
    assert np.isfinite(state.obj_pos).all() and c.initial.displacement(state) < 0.05
    assert c.counters.totals()["instability_resets"] == 1
    assert c.stats.rebuilds == 1 and len(c.stats.instability) == 1


def test_flung_apple_is_brought_back(controller: KioskController) -> None:
    c = controller
    world = c.runtime.world
    world.physics.resetBasePositionAndOrientation(world.thing("greenapple").body_id, [4.0, 2.0, -0.5], [0, 0, 0, 1])
    c.runtime.tick()
    result = c.frame((), wall=c.now)
    assert result.trouble.kind == "object-lost" and result.reset_started and not result.rebuilt
    done = None
    for _ in range(200):
        c.runtime.tick()
        result = c.frame((), wall=c.now)
        if result.reset_done:
            done = c.runtime.snapshot.state
            break
    assert done is not None and c.initial.displacement(done) < 0.01
    assert c.stats.rebuilds == 0 and c.counters.totals()["objects_lost"] == 1


def test_a_flung_joint_in_the_simulation_is_repaired(controller: KioskController) -> None:
    c = controller
    ph, world = c.runtime.physics, c.runtime.world
    hinge = next(j for j in world.creature.joints if j.kind == "hinge")
    old = c.runtime
    rebuilt = False
    for _ in range(KIOSK.stability.speed_grace_ticks + 2):
        if c.runtime is old:
            ph.resetJointState(world.creature.body_id, hinge.links[0], 0.3, 500.0)  # spin it at 500 rad/s
            c.runtime.snapshot = dataclasses.replace(
                c.runtime.snapshot, state=c.runtime.world.read_state(c.runtime.clock.t, c.runtime.clock.step))
        rebuilt |= c.frame((), wall=c.now).rebuilt
    assert rebuilt and c.runtime is not old


def test_an_exception_in_the_simulation_rebuilds(controller: KioskController) -> None:
    c = controller

    class Broken:
        def before_tick(self, t: float, world: object, rng: object) -> dict:
            raise np.linalg.LinAlgError("singular matrix")

    old = c.runtime
    c.driver.inner = Broken()
    c.tick()
    assert c.runtime is not old
    c.driver.inner = NoInput()
    result = c.frame((), wall=c.now)
    assert result.rebuilt and "LinAlgError" in c.stats.instability[-1]
    assert c.counters.totals()["instability_resets"] == 1


def test_an_exception_that_keeps_coming_ends_the_program(controller: KioskController) -> None:
    class Broken:
        def before_tick(self, t: float, world: object, rng: object) -> dict:
            raise RuntimeError("device driver bug")

    controller.driver.inner = Broken()
    with pytest.raises(RuntimeError):  # systemd's Restart=always then starts a fresh process
        for _ in range(10):
            controller.tick()
