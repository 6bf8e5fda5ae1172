"""A paw on its way to something passes over the apples in its way instead of sweeping them off
the table, and food it has begun to take before its mouth is not dropped for a flicker."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from conftest import trace_of

from app.appetite import TAKE_RULE, Appetite
from app.config import ObjectSpec, load_config
from app.mind import NOTHING
from app.motion.reach import ARC_SAMPLES
from app.runtime import Runtime
from app.senses.vision import Eyes, VisualPercept

#: The visitor's hand as a mouse's hand hovers before the press: in front of the green apple and
#: above it, out of the paw's reach, so the reach's aim is at the arm's length over the apple.
HOVER = np.array([0.55, -0.13, -0.195])


def _shifts(trace: tuple[dict, ...], name: str) -> tuple[float, float]:
    """(largest shift in any 1 s, largest shift from the start) of `name` on the table (m, in
    the table's plane), over the ticks nobody held it."""
    start = np.asarray(trace[0]["objects"][name])[:2]
    free = [None if line["held"] or any(line["holding"].values()) or name not in line["objects"]
            else np.asarray(line["objects"][name])[:2] for line in trace]
    second = 50  # ticks
    in_1s = [float(np.linalg.norm(b - a)) for a, b in zip(free, free[second:], strict=False)
             if a is not None and b is not None]
    return max(in_1s, default=0.0), max(float(np.linalg.norm(p - start)) for p in free if p is not None)


def test_a_paw_reaching_for_a_hand_held_by_an_apple_does_not_sweep_the_apple_away() -> None:
    # Before the paw passed over what lay in its way, it swept this apple 25 cm across the table
    # towards the visitor (and in 10 of 14 such hovers tried in the window, 10-35 cm in a second).
    trace = trace_of("hand_over_apple")
    reached = [line for line in trace if line["focus"] == "pointer" and "reach" in line["rules"]]
    assert len(reached) > 100, "it reaches for the hovering hand"
    in_1s, overall = _shifts(trace, "greenapple")
    assert in_1s < 0.10 and overall < 0.15, (in_1s, overall)


def _runtime_with_green_apple() -> Runtime:
    return Runtime(load_config(), (ObjectSpec("greenapple", (0.40, -0.15, -0.26)),))


def test_the_reach_path_arcs_over_an_apple_in_its_way_and_its_aim_is_lifted_above_it() -> None:
    runtime = _runtime_with_green_apple()
    try:
        for _ in range(10):
            runtime.tick()
        state = runtime.world.read_state(runtime.clock.t, runtime.clock.step)
        reach = runtime.agent.body.reach
        clear = runtime.config.reach.clear_over
        apple = np.asarray(state.obj_pos[state.names.index("greenapple")])
        top = apple[2] + state.obj_radius[state.names.index("greenapple")]
        for fresh in (True, False):  # a path planned now, and one re-planned towards the hand
            if fresh:
                reach.plans.clear()
            else:
                reach.update(state.t, state, HOVER + np.array([-0.06, 0.0, 0.06]), 0.03)  # from higher up
            out = reach.update(state.t + 0.1, state, HOVER, 0.03)
            assert set(out) == {"right"}
            plan = reach.plans["right"]
            assert plan.aim[2] >= top + clear - 1e-9, "the aim over the apple is lifted clear of it"
            over = [plan.start + plan.delta * f + np.array([0.0, 0.0, plan.arc * 4 * f * (1 - f)])
                    for f in ARC_SAMPLES]
            above = [p for p in over if np.linalg.norm(p[:2] - apple[:2]) < 0.04 + runtime.config.reach.pass_width]
            assert above and all(p[2] >= top + clear - 1e-9 for p in above), ("the path passes clear over it", fresh)
        # The apple it reaches for is no obstacle: its aim stays at the apple.
        reach.plans.clear()
        out = reach.update(state.t, state, apple, 0.04)
        assert reach.plans["right"].arc == 0.0
        assert out["right"][2][2] < top
    finally:
        runtime.close()


def test_the_paper_profile_reaches_straight_through() -> None:
    config = load_config("paper")
    assert config.reach.clear_over == 0.0
    runtime = Runtime(config, (ObjectSpec("greenapple", (0.40, -0.15, -0.26)),))
    try:
        runtime.tick()
        state = runtime.world.read_state(runtime.clock.t, runtime.clock.step)
        reach = runtime.agent.body.reach
        reach.update(state.t, state, HOVER, 0.03)
        plan = next(iter(reach.plans.values()))
        assert plan.arc == 0.0 and np.isclose(plan.aim[2], reach._aim(
            state.frame_pos[reach.shoulder_rows["right"]], HOVER, 0.03)[2])
    finally:
        runtime.close()


def _seen(distance: float) -> VisualPercept:
    """A percept of one red apple `distance` m (surface) in front of a mouth at the origin."""
    eyes = Eyes(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0], (2, 1)))
    return VisualPercept(eyes, ("redapple",), ("redapple",), np.array([[distance + 0.04, 0.0, 0.0]]),
                         np.array([[0.0, 0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros((1, 3)), np.array([0.04]))


def test_food_it_began_to_take_is_taken_on_until_well_past_the_offer_distance() -> None:
    config = load_config()
    hc = config.hands
    appetite = Appetite(config)
    mouth = np.zeros(3)
    taken = [TAKE_RULE in appetite.offered(NOTHING, _seen(d), mouth, 1.0).rules
             for d in (hc.offer_distance + 0.03, hc.offer_distance - 0.02,   # not yet, then offered
                       hc.offer_distance + 0.03, hc.offer_distance + hc.offer_hold - 0.01,  # kept
                       hc.offer_distance + hc.offer_hold + 0.01,              # let go
                       hc.offer_distance + 0.03)]                             # and not taken again
    assert taken == [False, True, True, True, False, False]
    without = Appetite(replace(config, hands=replace(hc, offer_hold=0.0)))
    assert [TAKE_RULE in without.offered(NOTHING, _seen(d), mouth, 1.0).rules
            for d in (hc.offer_distance - 0.02, hc.offer_distance + 0.03)] == [True, False]
