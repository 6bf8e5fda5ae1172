"""The Fig. 7 reactions, asserted on traces of the shipped scenarios."""

from __future__ import annotations

import numpy as np
import pytest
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


def _distance(a: list[float], b: list[float]) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def test_shaken_hand_hardly_steals_the_gaze_from_the_red_apple() -> None:
    lines = window(trace_of("still_looking_red_apple"), 3.0, 6.0)
    assert np.mean([line["focus"] == "redapple" for line in lines]) > 0.9


def test_taken_gaze_target_is_chased_with_the_eyes_and_a_hand() -> None:
    lines = window(trace_of("take_gaze_apple"), 0.6, 7.0)
    assert all(line["held"] == "redapple" for line in lines)
    on_apple = [line for line in lines if line["focus"] == "redapple"]
    assert len(on_apple) > 0.8 * len(lines)
    assert np.median([line["gaze_error_deg"] for line in on_apple]) < 5.0
    assert all("reach" in line["rules"] for line in on_apple)
    nearest = min(min(_distance(h, line["objects"]["redapple"]) for h in line["hands"].values()) for line in lines)
    assert nearest < 0.12


def test_taking_the_other_apple_does_not_change_the_gaze_target() -> None:
    lines = window(trace_of("take_other_apple"), 1.0, 6.0)
    assert np.mean([line["focus"] == "redapple" for line in lines]) > 0.85


def test_apple_thrown_down_from_out_of_sight_is_looked_at_and_reached_for() -> None:
    trace = trace_of("throw_from_above")
    spawned = [line for line in trace if "redapple" in line["objects"]]
    assert spawned and spawned[0]["t"] == pytest.approx(1.02, abs=0.03)
    unseen = [line for line in spawned[:3] if not any(i["name"] == "redapple" for i in line["items"])]
    assert unseen, "the apple starts above the field of view"
    later = window(trace, 2.0, 5.0)
    assert np.mean([line["focus"] == "redapple" and "reach" in line["rules"] for line in later]) > 0.9
    assert np.median([line["gaze_error_deg"] for line in later]) < 5.0
    start = _distance(spawned[0]["hands"]["left"], later[-1]["objects"]["redapple"])
    nearest = min(_distance(line["hands"]["left"], line["objects"]["redapple"]) for line in later)
    assert nearest < 0.12 and nearest < start - 0.1


def test_approaching_hand_is_reached_for_with_both_hands() -> None:
    lines = window(trace_of("approach_by_hand"), 3.0, 6.0)
    assert np.mean([line["focus"] == "pointer" and "reach" in line["rules"] for line in lines]) > 0.9
    for hand in ("left", "right"):
        assert min(_distance(line["hands"][hand], line["pointer"]) for line in lines) < 0.1



def test_both_paws_come_to_the_players_hand_from_either_side(tmp_path) -> None:  # noqa: ANN001
    """The visitor's hand held before it, where approach_by_hand holds it and higher up: each paw
    stays on its own side of the hand (left paw left of the right one) on every tick of the
    two-handed reach.  Both aimed at one point, they crossed over on 60 % of its ticks (17 % with
    the hand at (0.45, 0.0, -0.05)), one pushed up before its face."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    text = (SCENARIOS / "approach_by_hand.toml").read_text()
    for where in (None, "[0.45, 0.0, -0.05]", "[0.35, 0.0, -0.05]"):
        path = tmp_path / "hand_before_it.toml"
        path.write_text(text if where is None else text.replace("[0.35, 0.02, -0.15]", where))
        scenario = load_scenario(path)
        trace = tuple(trace_line(s, r.world.creature) for r, s in play(scenario, configure(scenario)))
        both = [line for line in window(trace, 3.5, 6.0) if set(line["reach_targets"]) == {"left", "right"}]
        assert len(both) > 100, (where, len(both))
        crossed = [line["t"] for line in both if line["hands"]["left"][1] < line["hands"]["right"][1]]
        assert not crossed, (where, crossed[:5])
        for hand in ("left", "right"):
            assert np.median([_distance(line["hands"][hand], line["pointer"]) for line in both]) < 0.09, (where, hand)


def test_pushing_with_an_apple_draws_the_gaze_to_the_apple() -> None:
    lines = window(trace_of("push_with_apple"), 1.0, 3.5)
    touched = [line for line in lines if line["focus"] == "greenapple" and line["focus_kind"] == "touch"]
    assert len(touched) > 0.5 * len(lines)
    assert all("look" in line["rules"] for line in touched)
    assert np.median([line["gaze_error_deg"] for line in touched]) < 5.0


def _bend(trace: tuple[dict, ...], joints: tuple[str, ...]) -> list[tuple[float, float]]:
    return [(line["t"], sum(line["bend"][j] for j in joints)) for line in trace]


def test_pushed_arm_bends_and_swings_back() -> None:
    bend = _bend(trace_of("push_arm"), ("upper_arm_left",))
    assert max(b for t, b in bend if 1.0 <= t <= 2.0) > 8.0
    assert np.mean([b for t, b in bend if t >= 4.5]) < 3.0


def test_pushed_head_bends_the_neck_and_recovers() -> None:
    bend = _bend(trace_of("push_head"), ("neck", "head"))
    before = max(b for t, b in bend if t <= 1.0)
    assert max(b for t, b in bend if 2.0 <= t <= 3.5) > before + 15.0
    assert np.mean([b for t, b in bend if t >= 5.0]) < before + 5.0


def test_apple_dropped_over_the_head_is_felt_and_followed() -> None:
    """Looking up at the hand tilts the head back, so the apple mostly lands on the creature
    in front of it (chest, lap, hands); wherever it lands the creature feels and watches it."""
    trace = trace_of("apple_on_head")
    after = window(trace, 3.0, 6.0)
    touched = [line for line in after if any(c["other"] == "greenapple" for c in line["contacts"])]
    assert touched, "the dropped apple lands on the creature"
    assert np.mean([line["focus"] == "greenapple" for line in after]) > 0.8
