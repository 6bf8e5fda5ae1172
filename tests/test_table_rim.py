"""The table's low rim: apples rolling to the edge stay in play (default profile); the paper's
table has none."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import load_config
from app.physics import Physics
from app.world.body import load_body_spec
from app.world.scene import World


def roll(profile: str | None, start: tuple[float, float, float], velocity: tuple[float, float, float],
         seconds: float = 0.6) -> np.ndarray:
    """Where an apple rolled from `start` at `velocity` is after `seconds` (the creature limp)."""
    config = load_config(profile)
    with Physics(config.physics.dt, config.physics.solver_iterations) as physics:
        world = World(physics, config, load_body_spec(), objects=())
        name = world.spawn("redapple", start, velocity)
        for _ in range(int(seconds / config.physics.dt)):
            physics.step()
        return np.asarray(physics.getBasePositionAndOrientation(world.thing(name).body_id)[0])


@pytest.mark.parametrize("velocity", [(1.2, 0.0, 0.0), (0.0, 1.5, 0.0), (0.3, -1.5, 0.0)])
def test_a_rolling_apple_stays_on_the_table(velocity: tuple[float, float, float]) -> None:
    """Rolled at a table's edge (the player's, either end) at a brisk 1.2-1.5 m/s, it stops at the rim."""
    config = load_config()
    scene = config.scene
    position = roll(None, (0.6, 0.1 * np.sign(velocity[1]), scene.table_top + 0.04), velocity)
    assert scene.table_x[0] < position[0] < scene.table_x[1]
    assert scene.table_y[0] < position[1] < scene.table_y[1]
    assert position[2] == pytest.approx(scene.table_top + 0.04, abs=0.005)


def test_the_papers_table_has_no_rim() -> None:
    """With the paper's profile the same apple rolls off the player's edge."""
    config = load_config("paper")
    assert config.scene.rim_height == 0.0
    assert roll("paper", (0.6, 0.0, config.scene.table_top + 0.04), (1.2, 0.0, 0.0))[2] < config.scene.table_top
