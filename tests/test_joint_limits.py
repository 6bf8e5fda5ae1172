"""Joints that hold: every ball joint's swing and twist and every hinge stay within their limits
(assets/creature.toml) to 5 degrees, checked at every physics step of a hard shake and an apple rain."""

from __future__ import annotations

import numpy as np
from conftest import SCENARIOS

from app.headless import configure
from app.rotations import clamp_swing_twist, quat_conjugate, quat_multiply, quat_to_rotvec
from app.runtime import Runtime
from app.scenario import ScenarioDriver, load_scenario


def test_no_joint_passes_its_limit_under_a_full_force_shake_and_fifty_apples_on_the_head() -> None:
    scenario = load_scenario(SCENARIOS / "shake_through_body.toml")
    config = configure(scenario)
    runtime = Runtime(config, scenario.objects, ScenarioDriver(scenario, config.pointer.start))
    body, creature, physics = runtime.agent.body, runtime.world.creature, runtime.physics
    on_table = sum(label.endswith("apple") for label in runtime.snapshot.state.labels)
    balls = [j.links[0] for j in body.ball]
    hinges = [j.links[0] for j in body.hinge]
    past = np.zeros(len(balls) + len(hinges))       # worst overrun of each joint's limit, degrees
    reach = np.zeros(len(balls))                     # the largest rotation seen, degrees
    pressing = 0                                     # steps with the hand at its full force
    for _ in range(round(scenario.duration / config.physics.dt)):
        runtime.step()
        q = np.asarray([s[0] for s in physics.getJointStatesMultiDof(creature.body_id, balls)])
        inside = clamp_swing_twist(q, body.twist_axes, body.ball_swing, body.ball_twist)
        over = np.linalg.norm(quat_to_rotvec(quat_multiply(quat_conjugate(inside), q)), axis=1)
        h = np.asarray([s[0] for s in physics.getJointStates(creature.body_id, hinges)])
        h_over = np.maximum(body.hinge_range[:, 0] - h, 0.0) + np.maximum(h - body.hinge_range[:, 1], 0.0)
        past = np.maximum(past, np.degrees(np.concatenate([over, h_over])))
        reach = np.maximum(reach, np.degrees(np.linalg.norm(quat_to_rotvec(q), axis=1)))
        pressing += np.linalg.norm(runtime.world._force) > 0.99 * config.pointer.max_force
    state = runtime.snapshot.state
    apples = sum(label.endswith("apple") for label in state.labels) - on_table
    runtime.close()
    names = [j.name for j in body.ball] + [j.name for j in body.hinge]
    assert apples == 50
    assert pressing > 0.6 * round(scenario.duration / config.physics.dt)   # a shake at full force
    neck = names.index("neck")
    # The shake does drive the neck to its 30 degree swing limit (without limits it went 8 degrees past).
    assert reach[neck] > np.degrees(body.ball_swing[neck]) - 6.0
    worst = {n: round(float(p), 2) for n, p in zip(names, past, strict=True) if p > 5.0}
    assert not worst, f"joints past their limits by more than 5 degrees: {worst}"
