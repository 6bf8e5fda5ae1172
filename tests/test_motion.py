"""Motion controllers tested alone: the Jacobian, saccades, and live tuning."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from conftest import trace_of, vcreature

from app.config import load_config
from app.motion.kinematics import dof_axes, dof_table, jacobian, joint_velocities
from app.runtime import Runtime


def test_own_jacobian_matches_pybullet_link_velocities() -> None:
    runtime = Runtime(load_config())
    rng = np.random.default_rng(3)
    creature = runtime.world.creature
    physics = runtime.physics
    for joint in creature.joints:  # give every joint a random velocity, then read the state
        if joint.kind == "ball":
            physics.resetJointStateMultiDof(creature.body_id, joint.links[0], targetValue=[0, 0, 0, 1],
                                            targetVelocity=list(rng.normal(0, 1, 3)))
        else:
            for link in joint.links:
                physics.resetJointState(creature.body_id, link, 0.0, float(rng.normal(0, 1)))
    state = runtime.world.read_state(0.0, 0)
    table = dof_table(creature)
    axes, origins = dof_axes(state, table)
    rows = np.arange(1, len(creature.link_parent) + 1)
    lin, rot = jacobian(state, table, rows, state.link_com[rows], axes, origins)
    qdot = joint_velocities(state, creature)
    assert np.allclose(lin @ qdot, state.lin_vel[rows], atol=1e-6)
    assert np.allclose(rot @ qdot, state.ang_vel[rows], atol=1e-6)
    runtime.close()


def test_saccade_waits_its_latency_then_jumps_within_the_main_sequence() -> None:
    trace = trace_of("look_at_still_apple")
    modes = [line["gaze_mode"] for line in trace]
    first_saccade = next(i for i, m in enumerate(modes) if m == "saccade")
    assert 0.18 <= trace[first_saccade]["t"] <= 0.24          # ~0.2 s latency
    landed = next(i for i in range(first_saccade, len(modes)) if modes[i] == "pursuit")
    duration = trace[landed]["t"] - trace[first_saccade]["t"]
    assert duration <= 0.12                                    # a 35 degree saccade takes ~0.1 s
    gaze = np.array([line["gaze"] for line in trace[first_saccade - 1:landed + 1]])
    step = np.degrees(np.arccos(np.clip(np.sum(gaze[1:] * gaze[:-1], axis=1), -1, 1))) / 0.02
    assert step.max() < 700.0                                  # never faster than ~700 deg/s


def test_a_set_event_retunes_interest_mid_run(tmp_path: Path) -> None:
    scenario = tmp_path / "switch.toml"
    scenario.write_text('name = "switch"\nduration = 3.0\n'
                        '[[events]]\nt = 0.0\npointer = [0.70, -0.45, -0.20]\n'
                        '[[events]]\nt = 1.0\nset = { "attention.top_down.greenapple" = 2.0 }\n'
                        '[[events]]\nt = 1.0\nmarker = "green now matters"\n')
    out = tmp_path / "trace.jsonl"
    result = vcreature("scenario", str(scenario), "--trace", str(out))
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert all(line["focus"] == "redapple" for line in lines if line["t"] < 0.99)
    assert all(line["focus"] == "greenapple" for line in lines if line["t"] > 1.01)
    assert [line["markers"] for line in lines if line["markers"]] == [["green now matters"]]


def test_two_apples_of_one_label_get_unique_names() -> None:
    runtime = Runtime(load_config())
    assert runtime.world.spawn("redapple", (0.3, 0.0, -0.26)) == "redapple-2"
    assert runtime.world.spawn("redapple", (0.5, 0.0, -0.26)) == "redapple-3"
    runtime.tick()
    assert {"redapple", "redapple-2", "redapple-3"} <= set(runtime.snapshot.state.names)
    runtime.close()
