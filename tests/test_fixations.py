"""Fixations, not flicker, and curiosity: the focus over seconds, on scenario traces."""

from __future__ import annotations

from collections import Counter

import numpy as np
from conftest import trace_of

from app.attention import Attention
from app.config import load_config
from app.senses.touch import TOUCH, TouchPercept
from app.senses.vision import VISUAL, Eyes, VisualPercept


def changes(trace: tuple[dict, ...], t0: float, t1: float) -> list[float]:
    """Times at which the attended thing (by name) changes within [t0, t1]."""
    return [b["t"] for a, b in zip(trace, trace[1:], strict=False) if t0 <= b["t"] <= t1 and a["focus"] != b["focus"]]


def test_a_hard_fast_shake_beside_the_red_apple_gives_fixations_not_flicker() -> None:
    trace = trace_of("shake_hard_beside_red")
    shifts = changes(trace, 1.0, 5.0)
    # the shake takes the eyes from the red apple (and whatever else it turns to, the eyes stay a while:
    # a paw that once struck the green apple there brought the eyes to it, and to the red apple after)
    assert shifts and shifts[0] <= 1.5
    assert np.mean([line["focus"] == "pointer" for line in trace if 1.0 <= line["t"] <= 5.0]) > 0.5
    for t in shifts:  # at most 3 focus changes in any second
        assert sum(1 for u in shifts if t <= u < t + 1.0) <= 3
    assert all(b - a >= 0.3 for a, b in zip(shifts, shifts[1:], strict=False))  # each fixation lasts



def test_a_hand_shaken_across_the_midline_band_does_not_flick_its_paws_between_one_and_two() -> None:
    """A hand shaken across the edge of the band where both hands reach (|y| <
    reach.both_hands_width): beside the red apple the set of reaching hands changed 39 times in
    4 s, the far paw dropped and sent out again on every swing, and 13 times in shake_hand's 6 s
    (5 and 13 with `both_hands_keep` alone); now at most 4 while the focus holds.  (A look at the
    red apple between looks at the hand changes the hands too, one paw for it and two for the
    hand; those changes are fixations, which the test above bounds.)"""
    for name in ("shake_hard_beside_red", "shake_hand"):
        during = [line for line in trace_of(name) if 1.0 <= line["t"]]
        flips = sum(1 for a, b in zip(during, during[1:], strict=False)
                    if a["focus"] == b["focus"] and set(a["reach_targets"]) != set(b["reach_targets"]))
        assert flips <= 4, (name, flips)


def test_alone_for_a_minute_it_looks_round() -> None:
    trace = trace_of("alone_a_minute")
    seen = Counter(line["focus"] for line in trace)
    assert len([name for name, n in seen.items() if n > 0.05 * len(trace)]) >= 2  # more than one thing
    assert max(seen.values()) <= 0.7 * len(trace)  # none holds more than 70 % of the minute
    assert np.mean(["look" in line["rules"] for line in trace]) > 0.9  # and its eyes go where it attends
    shifts = [0.0, *changes(trace, 0.0, 60.0), 60.0]
    for a, b in zip(shifts, shifts[1:], strict=False):  # a gaze shift at least every 8 s, but while it
        if b - a > 8.0:                                   # takes an apple and eats it (about 9 s with
            during = [line for line in trace if a <= line["t"] < b]  # both hands on it)
            eating = [line for line in during if line["focus"] in line["holding"].values()]
            assert b - a <= 10.0 and len(eating) > 0.7 * len(during), (a, b)


def _sight(names: tuple[str, ...]) -> VisualPercept:
    """Still things seen from eyes at the origin looking along +x: a red apple ahead, the hand
    to its left."""
    where = {"redapple": [0.40, 0.0, -0.10], "pointer": [0.45, 0.20, 0.0]}
    eyes = Eyes(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros((2, 3)), np.tile([1.0, 0.0, 0.0], (2, 1)))
    k = len(names)
    return VisualPercept(eyes, names, names, np.asarray([where[n] for n in names], dtype=float).reshape(k, 3),
                         np.tile([0.0, 0.0, 0.0, 1.0], (k, 1)), np.zeros((k, 3)), np.zeros((k, 3)),
                         np.full(k, 0.04))


NOTHING_FELT = TouchPercept((), (), (), np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)),
                            np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool))


def test_a_thing_flickering_between_seen_and_remembered_does_not_hold_the_eyes() -> None:
    """The red apple it looks at is hidden on every other tick (its own paw passing before it), so
    it is seen, then remembered, then seen.  When the hand comes to matter more, the eyes go to it
    at once: the look at the apple began long ago, and the flicker is the same look going on, not
    a new fixation restarting `memory.min_dwell` every tick (which held them on the apple)."""
    config = load_config()
    attention = Attention(config.attention, config.memory, config.scene)
    dt = config.physics.control_dt
    before, after = {"redapple": 1.0, "pointer": 0.0}, {"redapple": 0.0, "pointer": 2.0}
    foci = []
    for k in range(100):  # 2 s: the apple flickers from 0.5 s, the hand matters more from 1 s
        t = k * dt
        hidden = t >= 0.5 and k % 2 == 1
        seen = _sight(("pointer",) if hidden else ("redapple", "pointer"))
        state = attention.update(t, {VISUAL: seen, TOUCH: NOTHING_FELT}, before if t < 1.0 else after)
        foci.append((t, state.names[state.focus] if state.focus >= 0 else None))
    assert all(name == "redapple" for t, name in foci if 0.2 <= t < 1.0)
    assert all(name == "pointer" for t, name in foci if t >= 1.0 + 2 * dt), \
        [(round(t, 2), name) for t, name in foci if t >= 1.0][:10]
