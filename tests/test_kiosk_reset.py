"""Idle handling: after the idle time the scene glides back to exactly its start-up state."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import pytest

from app.config import load_config
from app.kiosk.controller import KioskController
from app.kiosk.idle import Input
from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
from app.kiosk.reset import InitialScene, joint_deviation_deg

KIOSK = with_kiosk_overrides(load_kiosk_config(), idle={"behaviour_after": 0.5, "reset_after": 1.5,
                                                        "settle": 0.5, "session_gap": 5.0})


@pytest.fixture
def controller() -> Iterator[KioskController]:
    c = KioskController(load_config(), KIOSK)
    yield c
    c.close()


def run(c: KioskController, seconds: float, inputs: Sequence[Input] = ()) -> list:
    results = []
    end = c.now + seconds
    while c.now < end - 1e-9:
        c.runtime.tick()
        results.append(c.frame(inputs, wall=c.now))
    return results


def mess_up(c: KioskController) -> None:
    """What visitors leave behind: an apple in the hand, one knocked off the table, one extra."""
    world, ph = c.runtime.world, c.runtime.physics
    red = world.thing("redapple").body_id
    hand = ph.getBasePositionAndOrientation(red)[0]
    ph.resetBasePositionAndOrientation(world.pointer.body_id, [hand[0] + 0.075, hand[1], hand[2]], [0, 0, 0, 1])
    world.grab("redapple")
    world.set_pointer_target([0.6, 0.3, 0.1])
    ph.resetBaseVelocity(world.thing("greenapple").body_id, [1.5, -1.5, 0.5], [0, 0, 0])
    world.spawn("greenapple", [0.6, 0.0, -0.2])


def test_idle_reset_restores_start_up_scene(controller: KioskController) -> None:
    c = controller
    initial = c.initial
    before = {k: getattr(c.runtime.config.mind, k) for k in ("t_look", "t_touch")}
    mess_up(c)
    results = run(c, 0.4, [Input("move")])
    assert c.mode == "active" and c.runtime.snapshot.state.held == "redapple"
    assert initial.displacement(c.runtime.snapshot.state) > 0.1
    results = run(c, 1.0)
    assert c.mode == "idle"
    assert c.runtime.config.attention.k_T == pytest.approx(2 * load_config().attention.k_T)  # watches what moves
    results = run(c, 3.5)
    done = [r for r in results if r.reset_done]
    assert len(done) == 1 and not any(r.rebuilt for r in results)
    assert c.stats.failed_restores == [] and c.stats.idle_resets == 1
    moved, bent = c.stats.restores[-1]
    assert moved < 0.01 and bent < KIOSK.idle.joint_tolerance_deg
    state = c.runtime.snapshot.state
    assert state.held is None and "greenapple-2" not in state.names
    assert {k: getattr(c.runtime.config.mind, k) for k in ("t_look", "t_touch")} == before
    assert c.runtime.config.attention.k_T == pytest.approx(2 * load_config().attention.k_T)  # still idle


def test_reset_is_smooth(controller: KioskController) -> None:
    c = controller
    world = c.runtime.world
    world.physics.resetBasePositionAndOrientation(world.thing("greenapple").body_id, [0.7, -0.4, -0.26], [0, 0, 0, 1])
    run(c, 0.1, [Input("move")])
    path = []
    while c.stats.idle_resets == 0 or c.mode == "reset":
        c.runtime.tick()
        c.frame((), wall=c.now)
        path.append(c.runtime.snapshot.state.position("greenapple").copy())
        assert c.now < 10
    steps = np.linalg.norm(np.diff(np.asarray(path), axis=0), axis=1)
    assert steps.max() < 0.02  # <= 1 m/s: a glide over 1.5 s, not a jump
    assert np.linalg.norm(path[-1] - c.initial.positions["greenapple"]) < 0.01


def test_interaction_leaves_idle_and_postpones_reset(controller: KioskController) -> None:
    c = controller
    run(c, 1.0)
    assert c.mode == "idle"
    run(c, 0.1, [Input("move")])
    assert c.mode == "active"
    for _ in range(3):  # someone keeps playing: no reset however long
        run(c, 0.6, [Input("move")])
    assert c.stats.idle_resets == 0


def test_initial_scene_capture() -> None:
    c = KioskController(load_config(), KIOSK)
    try:
        initial = InitialScene.capture(c.runtime.snapshot.state)
        assert set(initial.positions) == {"redapple", "greenapple"}
        assert initial.displacement(c.runtime.snapshot.state) < 1e-3
        assert joint_deviation_deg(c.runtime.snapshot.state) < 1.0
    finally:
        c.close()
