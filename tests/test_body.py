"""The body as the paper describes it, built in a real pybullet simulation."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import load_config
from app.physics import Physics
from app.runtime import Clock, Runtime
from app.settings import SettingsError
from app.world.body import build_creature, load_body_spec


def test_seventeen_bodies_sixteen_joints_and_two_eyes_make_44_dof() -> None:
    spec = load_body_spec()
    with Physics(0.001, 10) as physics:
        creature = build_creature(physics, spec)
        joints = [j for j in creature.joints if j.kind != "eye"]
        eyes = [j for j in creature.joints if j.kind == "eye"]
        assert len([p for p in spec.parts if not p.name.startswith("eye")]) == 17
        assert len(joints) == 16
        assert sum(j.kind == "ball" for j in joints) == 12 and sum(j.kind == "hinge" for j in joints) == 4
        assert sum(j.dof.stop - j.dof.start for j in joints) == 40
        assert len(eyes) == 2 and creature.ndof == 44
        total = sum(p.mass for p in spec.parts) * spec.total_mass
        assert total == pytest.approx(spec.total_mass, rel=0.02)


def test_waist_stays_fixed_while_the_body_moves() -> None:
    runtime = Runtime(load_config())
    start = runtime.snapshot.state.frame_pos[0].copy()
    for _ in range(50):
        runtime.tick()
    assert np.allclose(runtime.snapshot.state.frame_pos[0], start)
    runtime.close()


def test_body_file_errors_name_the_key(tmp_path) -> None:  # noqa: ANN001
    bad = tmp_path / "body.toml"
    bad.write_text('total_mass = 10.0\nedge_radius = 0.004\nskin_modulus = 2e5\n'
                   '[[parts]]\nname = "waist"\nshape = "cube"\nmass = 0.2\ncolor = [1, 1, 1]\n')
    with pytest.raises(SettingsError) as error:
        load_body_spec(bad)
    assert "parts[0].shape" in str(error.value) and "'sphere'" in str(error.value)


def test_clock_counts_whole_physics_steps() -> None:
    clock = Clock(0.00025, 80)
    clock.step = 80 * 50
    assert clock.t == pytest.approx(1.0) and clock.control_dt == pytest.approx(0.02)
    with pytest.raises(ValueError):
        Clock(0.00025, 0)


def test_same_inputs_give_the_same_run_bit_for_bit() -> None:
    from pathlib import Path

    from app.headless import configure, play
    from app.scenario import load_scenario

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "config" / "scenarios" / "take_gaze_apple.toml")
    runs = []
    for _ in range(2):
        states = [s.state for _, s in play(scenario, configure(scenario))][:100]
        runs.append(np.concatenate([np.concatenate([s.link_com.ravel(), s.obj_pos.ravel(), s.ball_q.ravel()])
                                    for s in states]))
    assert np.array_equal(runs[0], runs[1])
