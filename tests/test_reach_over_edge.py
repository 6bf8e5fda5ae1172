"""Reaching over the table's edge without a glitch: the creature's elbows sit below the table top
and its hands above it, so a forearm swung forward passes the table's near edge; the trunk must
not twist while it does (`config/scenarios/reach_over_table_edge.toml`, with the apple moved
about the table and with the visitor's hand held low in front instead)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import SCENARIOS

from app.config import ObjectSpec
from app.headless import configure, play
from app.scenario import Event, Scenario, load_scenario

#: Degrees the trunk may turn about its long axis while a forearm passes the edge: a small
#: turn towards a reach to the side is natural, an animator rejects a visible twist.
TWIST_BOUND_DEG = 8.0
HANDS = ("left", "right")


def _twist_deg(rot: np.ndarray) -> float:
    """The chest's turn about its long (z) axis in degrees, from its rotation matrix (3, 3) in the
    creature frame (the waist is fixed): the twist of a swing-twist split."""
    w = np.sqrt(max(1.0 + float(np.trace(rot)), 1e-12)) / 2.0
    z = (rot[1, 0] - rot[0, 1]) / (4.0 * w)
    return float(np.degrees(2.0 * np.arctan2(z, w)))


def _reach(scenario: Scenario) -> dict[str, object]:
    """Play the scenario; the figures from the start until a hand first takes the apple or
    touches the visitor's hand (the reach, in which the forearm passes the edge): the trunk's
    twist per tick, and per arm its wrist's x and its forearm's force on the table per tick."""
    config = configure(scenario)
    twist: list[float] = []
    wrists: dict[str, list[float]] = {h: [] for h in HANDS}
    pressed: dict[str, list[float]] = {h: [] for h in HANDS}
    arrived = None
    for runtime, snapshot in play(scenario, config):
        state, touch = snapshot.state, snapshot.thought.touch
        creature = runtime.world.creature
        twist.append(_twist_deg(state.frame_rot[creature.part_link["chest"] + 1]))
        for h in HANDS:
            wrists[h].append(float(state.frame_pos[creature.part_link[f"hand_{h}"] + 1][0]))
            pressed[h].append(max((f for p, o, f in zip(touch.parts, touch.others, touch.force, strict=True)
                                   if o == "table" and p == f"lower_arm_{h}"), default=0.0))
        grasped = any(kind == "grasp" for kind, _, _ in state.events)
        touching = any(o == "pointer" and p.startswith("hand") for p, o in zip(touch.parts, touch.others, strict=True))
        if grasped or touching:
            arrived = state.t
            break
    return {"arrived": arrived, "twist": np.abs(twist), "edge": config.scene.table_x[0],
            "wrist": {h: np.asarray(w) for h, w in wrists.items()},
            "pressed": {h: np.asarray(f) for h, f in pressed.items()}}


def _apple_at(scenario: Scenario, x: float, y: float) -> Scenario:
    return replace(scenario, objects=(ObjectSpec("redapple", (x, y, -0.26)),))


def _hand_low_in_front(scenario: Scenario, x: float, y: float, z: float) -> Scenario:
    """No red apple; the visitor's hand held still just above the table, in front of it."""
    return replace(scenario, objects=(ObjectSpec("greenapple", (0.70, -0.40, -0.26)),),
                   events=(Event(t=0.0, pointer=(x, y, z)),))


SHIPPED = load_scenario(SCENARIOS / "reach_over_table_edge.toml")
CASES = {
    "apple ahead on the left (the scenario)": SHIPPED,
    "apple far on the right": _apple_at(SHIPPED, 0.35, -0.30),
    "apple near on the left": _apple_at(SHIPPED, 0.30, 0.25),
    "visitor's hand low in front": _hand_low_in_front(SHIPPED, 0.30, -0.10, -0.20),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_trunk_does_not_twist_while_the_forearm_passes_the_table_edge(case: str) -> None:
    run = _reach(CASES[case])
    twist, edge = run["twist"], run["edge"]
    # The reaching arms: a wrist that starts behind the table's edge and goes well over the table.
    over = [h for h in HANDS if run["wrist"][h][0] < edge and run["wrist"][h].max() > edge + 0.05]
    caught = {h: int(np.sum(run["pressed"][h] > 0.0)) for h in over}
    print(f"\n{case}: reached at {run['arrived']} s with {', '.join(over) or 'no'} arm over the edge; trunk "
          f"twist at most {twist.max():.1f} deg, {np.mean(twist > TWIST_BOUND_DEG) * 100:.0f} % of ticks over "
          f"{TWIST_BOUND_DEG:g}; its forearm on the table on {caught} ticks")
    assert run["arrived"] is not None, "it takes the apple (or touches the hand)"
    assert over, "a forearm passes over the table's edge"
    assert twist.max() <= TWIST_BOUND_DEG
    # Lifted over the edge, not caught on it: at most a brush of 0.1 s (a forearm left to the edge
    # lay on it for 0.2-1.5 s of these reaches).
    assert max(caught.values()) <= 5
