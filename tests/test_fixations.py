"""Fixations, not flicker, and curiosity: the focus over seconds, on scenario traces."""

from __future__ import annotations

from collections import Counter

import numpy as np
from conftest import trace_of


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
    """The hand shaken hard beside the red apple swings across the edge of the band where both
    hands reach (|y| < reach.both_hands_width): the set of reaching hands changed 39 times in
    4 s, the far paw dropped and sent out again on every swing; now at most 10."""
    trace = trace_of("shake_hard_beside_red")
    during = [line for line in trace if 1.0 <= line["t"] <= 5.0]
    hands = [set(line["reach_targets"]) for line in during]
    flips = sum(1 for a, b in zip(hands, hands[1:], strict=False) if a != b)
    assert flips <= 10, flips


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
