"""Feelings: a startle at something darting at the face, a fright at a hard push, and a mood
that turns and comes back, asserted on scenario traces."""

from __future__ import annotations

import numpy as np
from conftest import trace_of


def test_a_hand_darting_at_the_face_brings_a_blink_and_draws_the_head_back() -> None:
    trace = trace_of("dart_at_face")
    before = np.mean([line["head_pos"][0] for line in trace if 1.5 <= line["t"] <= 2.0])
    blinks = [line["t"] for line in trace if line["mood"]["blink"]]
    assert blinks and 2.0 <= blinks[0] <= 2.1, "a defensive blink within 0.1 s of the hand starting to dart"
    assert not any(line["mood"]["blink"] for line in trace if line["t"] < 2.0)
    assert max(line["eyelid"] for line in trace if 2.0 <= line["t"] <= 2.1) >= 0.8, "lids closed within 0.1 s"
    nearest = min(line["head_pos"][0] for line in trace if 2.0 <= line["t"] <= 3.0)
    assert nearest <= before - 0.03, "the head is drawn back at least 3 cm"
    assert any(line["mood"]["name"] == "startled" for line in trace if 2.0 <= line["t"] <= 2.5)
    assert trace[-1]["mood"]["name"] != "startled" and not trace[-1]["mood"]["blink"]


def test_a_hard_push_frightens_it_it_watches_the_pusher_and_calms_down() -> None:
    trace = trace_of("hard_push")
    # The shove is on the chest: a paw bumping the hand on its way (23 N in one run) is no push.
    hard = [line for line in trace if any(c["other"] == "pointer" and c["part"] == "chest" and c["force"] > 10.0
                                          for c in line["contacts"])]
    assert hard, "the shove lands"
    t_push = hard[0]["t"]
    assert all(line["mood"]["name"] != "scared" for line in trace if line["t"] < t_push)
    scared = [line for line in trace if line["mood"]["name"] == "scared"]
    assert scared and scared[0]["t"] - t_push <= 0.1, "the mood turns at once"
    watching = [line for line in trace if t_push + 0.2 <= line["t"] <= t_push + 3.5]
    assert np.mean([line["focus"] == "pointer" for line in watching]) > 0.9, "attention stays on the pusher"
    before = np.mean([line["head_pos"][0] for line in trace if t_push - 1.0 <= line["t"] < t_push - 0.5])
    assert min(line["head_pos"][0] for line in watching) < before - 0.03, "it pulls away"
    peak = max(line["mood"]["arousal"] for line in trace)
    end = trace[-1]["mood"]
    assert end["name"] == "calm" and end["arousal"] < 0.5 * peak, "and it calms down over several seconds"
    assert scared[-1]["t"] - t_push > 2.0
