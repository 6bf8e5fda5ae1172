"""Memory's forward model: where the creature expects each remembered thing to be, one call
for rows of every mode at once (each row must get its own mode's motion, not a neighbour's)."""

from __future__ import annotations

import numpy as np

from app.config import load_config
from app.memory import CARRIED, FLIGHT, HAND, STILL, TABLE, WorkingMemory


def memory_with(rows: list[tuple[int, list[float], list[float]]], hand_vel: list[float]) -> WorkingMemory:
    """A default-profile memory holding (mode, position, velocity) rows of 4 cm apples."""
    config = load_config()
    memory = WorkingMemory(config.memory, config.scene)
    memory.mode = np.array([m for m, _, _ in rows])
    memory.pos = np.array([p for _, p, _ in rows], dtype=float)
    memory.vel = np.array([v for _, _, v in rows], dtype=float)
    memory.radius = np.full(len(rows), 0.04)
    memory._hand_vel = np.array(hand_vel, dtype=float)
    return memory


def test_each_remembered_thing_moves_as_its_own_mode_expects() -> None:
    top = load_config().scene.table_top
    on_table = top + 0.04
    memory = memory_with([
        (TABLE, [0.4, 0.0, on_table], [0.4, 0.0, 0.0]),     # rolling along x at 0.4 m/s
        (FLIGHT, [0.4, 0.2, on_table + 0.3], [0.0, 0.0, 0.0]),  # dropped from 30 cm over the table
        (HAND, [0.6, -0.3, 0.0], [0.0, 0.5, 0.0]),          # the player's hand moving sideways
        (CARRIED, [0.6, -0.25, 0.0], [0.0, 0.0, 0.0]),      # an apple by that hand
        (STILL, [0.3, -0.2, on_table], [0.0, 0.0, 0.0]),
        (FLIGHT, [0.0, 0.0, -0.5], [0.0, 0.0, 0.0]),        # falling off the table's edge: to the floor
    ], hand_vel=[0.0, 0.5, 0.0])
    pos, vel = memory.predict(np.arange(6), np.full(6, 2.0))
    decel = memory.config.table_deceleration
    # the rolling apple has stopped after v^2 / 2a along its way, still on the table
    assert np.allclose(pos[0], [0.4 + 0.4 ** 2 / (2 * decel), 0.0, on_table]) and np.allclose(vel[0], 0.0)
    # the dropped one has landed on the table top and stays there
    assert np.allclose(pos[1], [0.4, 0.2, on_table]) and np.allclose(vel[1], 0.0)
    # the hand coasts for hand_coast, then stops; what it carries goes with it
    coast = memory.config.hand_coast
    assert np.allclose(pos[2], [0.6, -0.3 + 0.5 * coast, 0.0]) and np.allclose(vel[2], 0.0)
    assert np.allclose(pos[3], [0.6, -0.25 + 0.5 * coast, 0.0]) and np.allclose(vel[3], 0.0)
    assert np.allclose(pos[4], [0.3, -0.2, on_table]) and np.allclose(vel[4], 0.0)
    # beside the table it falls to the floor
    assert np.allclose(pos[5], [0.0, 0.0, memory.scene.floor + 0.04])
    # shortly after, the rolling apple is still rolling, slower, and the falling one falls
    pos, vel = memory.predict(np.array([0, 1, 2]), np.array([0.1, 0.1, 0.1]))
    assert np.allclose(vel[0], [0.4 - decel * 0.1, 0.0, 0.0])
    assert vel[1][2] < -0.9 and pos[1][2] < on_table + 0.3
    assert np.allclose(vel[2], [0.0, 0.5, 0.0])  # the hand still coasts on
