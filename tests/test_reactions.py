"""The Fig. 7 reactions, asserted on traces of the shipped scenarios."""

from __future__ import annotations

import numpy as np
from conftest import SCENARIOS, trace_of, vcreature


def window(trace: tuple[dict, ...], t0: float, t1: float) -> list[dict]:
    return [line for line in trace if t0 <= line["t"] <= t1]


def test_eyes_settle_on_a_still_apple() -> None:
    lines = window(trace_of("look_at_still_apple"), 0.6, 2.0)
    assert all(line["focus"] == "redapple" for line in lines)
    errors = [line["gaze_error_deg"] for line in lines]
    assert np.median(errors) < 3.0


def test_shaken_hand_steals_the_gaze_from_the_green_apple() -> None:
    lines = window(trace_of("shake_hand"), 3.0, 5.8)
    on_hand = [line for line in lines if line["focus"] == "pointer" and "look" in line["rules"]]
    assert len(on_hand) > 0.8 * len(lines)
    assert np.median([line["gaze_error_deg"] for line in on_hand]) < 10.0


def test_push_on_the_chest_is_felt_and_bends_the_upper_body() -> None:
    trace = trace_of("push_chest")
    touched = [line for line in window(trace, 2.2, 3.6) if line["focus_kind"] == "touch"]
    assert touched and touched[0]["focus"] == "pointer"
    assert any(line["focus_part"] == "chest" for line in touched)
    trunk = [(line["t"], line["bend"]["abdomen"] + line["bend"]["chest"]) for line in trace]
    peak = max(b for t, b in trunk if 2.2 <= t <= 3.6)
    before = np.mean([b for t, b in trunk if t <= 1.0])
    after = np.mean([b for t, b in trunk if 6.0 <= t])
    assert peak > before + 10.0          # the upper body bends under the push
    assert after < before + 0.3 * (peak - before)  # and recovers once the hand withdraws


def test_red_apple_is_reached_for_with_the_near_hand() -> None:
    trace = trace_of("look_at_still_apple")
    apple = np.array(trace[0]["objects"]["redapple"])
    start = np.linalg.norm(np.array(trace[0]["hands"]["left"]) - apple)
    later = min(np.linalg.norm(np.array(line["hands"]["left"]) - apple) for line in window(trace, 1.0, 3.0))
    assert "reach" in trace[30]["rules"]
    assert later < start - 0.15


def test_same_scenario_twice_gives_identical_traces(tmp_path) -> None:  # noqa: ANN001
    first, second = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    for out in (first, second):
        result = vcreature("scenario", str(SCENARIOS / "shake_hand.toml"), "--trace", str(out))
        assert result.returncode == 0, result.stderr
    assert first.read_bytes() == second.read_bytes()
    line = first.read_text().splitlines()[10]
    for key in ("t", "focus", "focus_kind", "focus_part", "a_bot", "a_top", "rules", "gaze", "gaze_error_deg",
                "hands", "pointer", "objects", "items", "contacts", "bend"):
        assert f'"{key}"' in line
