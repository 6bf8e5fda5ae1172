"""Senses, attention and rules, each tested alone on a real simulated world."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.attention import attend
from app.config import load_config
from app.mind import Mind
from app.runtime import Runtime
from app.senses.touch import feel, hertz_area
from app.senses.vision import see


@pytest.fixture(scope="module")
def runtime() -> Runtime:
    rt = Runtime(load_config())
    yield rt
    rt.close()


def test_vision_sees_the_table_apples_but_nothing_behind(runtime: Runtime) -> None:
    world = runtime.world
    world.spawn("greenapple", (-0.6, 0.0, 0.1), name="behind")
    state = world.read_state(0.0, 0)
    percept = see(state, world.creature, runtime.config.vision)
    assert {"redapple", "greenapple"} <= set(percept.names)
    assert "behind" not in percept.names
    narrow = see(state, world.creature, runtime.config.vision.__class__(fov_deg=5.0, max_range=3.0))
    assert "redapple" not in narrow.names  # 37 degrees off the straight-ahead gaze
    world.remove("behind")


def test_moving_object_draws_bottom_up_attention(runtime: Runtime) -> None:
    world = runtime.world
    state = world.read_state(0.0, 0)
    percept = see(state, world.creature, runtime.config.vision)
    still = attend({"visual": percept, "touch": _no_touch(runtime)}, runtime.config.attention, {}, None)
    assert np.allclose(still.a_bot, 0.0, atol=1e-3)
    i = percept.names.index("greenapple")
    moving_vel = percept.vel.copy()
    moving_vel[i] = [0.0, 0.5, 0.0]  # sideways across the view: translational flow
    moving = attend({"visual": replace(percept, vel=moving_vel), "touch": _no_touch(runtime)},
                    runtime.config.attention, {}, None)
    assert moving.names[moving.focus] == "greenapple"
    assert moving.a_bot[moving.focus] > runtime.config.mind.t_look


def test_rules_reach_for_red_but_only_look_at_green() -> None:
    config = load_config("paper")
    mind = Mind(config.mind, config.attention)
    from app.attention import AttentionState

    def state(label: str, a_bot: float) -> AttentionState:
        return AttentionState((label,), ("visual",), ("",), (label,), np.array([a_bot]),
                              np.array([config.attention.top_down[label]]), np.zeros((1, 3)), np.zeros(1), 0)

    assert mind.decide(state("redapple", 0.0)).rules == ("look", "reach")
    assert mind.decide(state("pointer", 0.0)).rules == ("look", "reach")
    assert mind.decide(state("greenapple", 0.1)).rules == ("look",)
    assert mind.decide(state("greenapple", 0.0)).rules == ()


def test_sharp_edge_presses_harder_than_a_broad_push() -> None:
    force, skin, other = 5.0, 2e5, 1e6
    edge = force / hertz_area(force, 0.004, np.inf, skin, other)
    broad = force / hertz_area(force, np.inf, np.inf, skin, other)
    assert edge > 3 * broad


def _no_touch(runtime: Runtime):  # noqa: ANN202
    from app.senses.touch import feel

    state = replace(runtime.world.read_state(0.0, 0), contacts=())
    return feel(state, runtime.world.creature, runtime.config.touch)


def test_a_real_push_on_the_chest_is_felt_with_its_force_and_pressure() -> None:
    config = load_config().with_overrides({"mind.t_look": 1e5, "mind.t_touch": 1e5}, "test")
    rt = Runtime(config)
    rt.physics.resetBasePositionAndOrientation(rt.world.pointer.body_id, [0.2, 0.0, -0.2], [0, 0, 0, 1])
    rt.world.set_pointer_target((-0.05, 0.0, -0.20))
    felt = []
    for _ in range(15):
        touch = rt.tick().thought.touch
        felt += [(f, p) for part, o, f, p in zip(touch.parts, touch.others, touch.force, touch.pressure, strict=True)
                 if part == "chest" and o == "pointer"]
    rt.close()
    assert felt, "the chest feels the hand"
    force, pressure = felt[-1]
    assert force == pytest.approx(config.pointer.max_force, rel=0.1)   # the capped coupling force
    assert 1e4 < pressure < 1e5                                          # a firm poke, Pa


def test_the_same_force_on_an_edge_presses_harder_than_on_a_face(runtime: Runtime) -> None:
    from app.world.state import ContactReading

    state = runtime.world.read_state(0.0, 0)
    creature = runtime.world.creature
    row = creature.part_link["chest"] + 1
    centre, half = state.link_com[row], np.asarray(creature.shapes["chest"].half_extents)
    pointer = state.position("pointer")

    def pressure_at(local_point: np.ndarray) -> float:
        point = centre + state.frame_rot[row] @ local_point
        contact = ContactReading("chest", creature.part_link["chest"], "pointer", "pointer", point,
                                 np.array([-1.0, 0.0, 0.0]), 5.0, point + np.array([0.0, 0.0, 0.0]))
        touch = feel(replace(state, contacts=(contact,)), creature, runtime.config.touch)
        assert touch.force[0] == pytest.approx(5.0) and np.allclose(touch.other_pos[0], pointer)
        return float(touch.pressure[0])

    face = pressure_at(np.array([half[0], 0.0, 0.0]))
    edge = pressure_at(np.array([half[0], half[1], 0.0]))
    assert edge > 3.0 * face
