"""A 1 ms physics step holds once the light links get joint armature (`physics.damping_share`):
the abdomen, 28 g between the two trunk joints, otherwise swings back further each step than it
came, and every limb shakes."""

from __future__ import annotations

import numpy as np
from conftest import SCENARIOS

from app.headless import configure, scenario_runtime
from app.scenario import load_scenario


def _fastest_joint(share: float, seconds: float = 1.5) -> float:
    """The fastest any body joint turns (rad/s) at 1 kHz with `share` while a hand shakes beside it."""
    scenario = load_scenario(SCENARIOS / "shake_hand.toml")
    config = configure(scenario).with_overrides(
        {"physics.dt": 0.001, "physics.control_steps": 20, "physics.max_catch_up_steps": 200,
         "physics.damping_share": share}, "test")
    runtime = scenario_runtime(scenario, config)
    try:
        fastest = 0.0
        for _ in range(round(seconds / config.physics.control_dt)):
            state = runtime.tick().state
            spin = np.concatenate([np.linalg.norm(state.ball_w, axis=1), np.abs(state.hinge_w)])
            fastest = max(fastest, float(spin.max()))
        return fastest
    finally:
        runtime.close()


def test_a_one_millisecond_step_holds_with_armature_and_shakes_apart_without() -> None:
    assert _fastest_joint(1.0) < 20.0   # the shake turns the head and hands at about 10 rad/s
    assert _fastest_joint(2.0) > 50.0   # no armature at 1 ms: the trunk's counter-spin runs away
