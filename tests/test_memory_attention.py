"""Working memory, prediction and surprise, asserted on scenario traces (default profile)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS, trace_of, vcreature


def test_a_vanished_gaze_target_is_looked_for_where_expected_then_given_up() -> None:
    trace = trace_of("memory_apple_vanishes")
    after = [line for line in trace if line["t"] >= 2.0]
    gone = next(line["t"] for line in after if not any(i["name"] == "redapple" and i["kind"] != "memory"
                                                       for i in line["items"]))
    recalled = [line for line in after if line["focus"] == "redapple" and line["focus_kind"] == "memory"]
    assert recalled and recalled[0]["t"] - gone < 0.2
    assert recalled[-1]["t"] - recalled[0]["t"] >= 0.6          # it keeps looking where the apple went
    assert recalled[-1]["t"] - gone < 5.0                       # and gives up within 5 s
    assert all(line["focus"] != "redapple" for line in trace if line["t"] > recalled[-1]["t"] + 0.1)
    looking = [line for line in recalled if line["t"] <= recalled[0]["t"] + 0.6]
    assert all("look" in line["rules"] for line in looking)
    assert np.median([line["gaze_error_deg"] for line in looking]) < 10.0  # at the predicted place


def test_an_apple_struck_back_stands_out_twice_as_much_as_its_speed() -> None:
    trace = trace_of("surprise_struck_back")

    def apple(line: dict) -> dict:
        return next(i for i in line["items"] if i["name"] == "greenapple" and i["kind"] == "visual")

    struck = [apple(line) for line in trace if 2.2 < line["t"] <= 2.3 and any(
        i["name"] == "greenapple" and i["kind"] == "visual" for i in line["items"])]
    assert struck
    peak = max(struck, key=lambda i: i["a_bot"])
    assert peak["a_bot"] >= 2.0 * (peak["a_bot"] - peak["surprise"])  # vs the same speed, expected
    rolling = [apple(line) for line in trace if 1.9 <= line["t"] <= 2.18]
    assert max(i["surprise"] for i in rolling) < 0.5 * peak["surprise"]  # rolling on is expected


def test_an_impulse_naming_no_object_is_refused(tmp_path) -> None:  # noqa: ANN001
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIOS / "surprise_struck_back.toml").read_text().replace('name = "greenapple"',
                                                                                 'name = "bananaa"', 1))
    result = vcreature("scenario", str(bad), "--trace", str(tmp_path / "out.jsonl"))
    assert result.returncode == 2
    assert "events[1].impulse.name" in result.stderr and "bananaa" in result.stderr
    bad.write_text((SCENARIOS / "surprise_struck_back.toml").read_text().replace("[0.0, 0.40, 0.0]", "[0.0, 0.4]"))
    result = vcreature("scenario", str(bad), "--trace", str(tmp_path / "out.jsonl"))
    assert result.returncode == 2 and "events[1].impulse.velocity" in result.stderr


def share(trace: tuple[dict, ...], name: str, t0: float, t1: float) -> float:
    """The share of ticks in [t0, t1] whose focus is `name` with Rule 1 turning the eyes to it."""
    lines = [line for line in trace if t0 <= line["t"] <= t1]
    return float(np.mean([line["focus"] == name and "look" in line["rules"] for line in lines]))


def test_a_shake_that_goes_on_loses_the_gaze_and_a_change_wins_it_back() -> None:
    trace = trace_of("habituation_shake")  # shaken from 0.5 s, changed at 22 s
    assert share(trace, "pointer", 0.6, 4.0) >= 0.9             # at first it watches the shake
    assert share(trace, "pointer", 16.5, 22.0) <= 0.4           # after 16-22 s of it, less than half
    assert {line["focus"] for line in trace if 16.5 <= line["t"] <= 22.0} >= {"pointer", "greenapple"}
    back = next(line["t"] for line in trace if line["t"] >= 22.0 and line["focus"] == "pointer"
                and "look" in line["rules"])
    assert back - 22.0 <= 0.6                                   # the changed shake is new again
    assert share(trace, "pointer", back, 24.0) >= 0.9


@pytest.mark.parametrize("seed", [None, 3])  # its own seed, and one where the wave once lost
def test_a_wave_steals_the_gaze_once_it_has_stared_at_the_red_apple_for_20_s(seed: int | None) -> None:
    trace = trace_of("wave_after_staring", seed)  # the same wave at 3 s and at 20 s
    assert share(trace, "redapple", 3.0, 6.0) > 0.9             # section 5.4: early, the apple keeps it
    assert share(trace, "redapple", 0.0, 20.0) > 0.5            # it has mostly looked at the apple
    assert share(trace, "pointer", 20.0, 23.0) > 0.55           # and now the wave takes most of the gaze
    on_hand = [line for line in trace if 20.0 <= line["t"] <= 23.0 and line["focus"] == "pointer"]
    assert np.median([line["gaze_error_deg"] for line in on_hand]) < 10.0
