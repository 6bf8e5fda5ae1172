"""Hands: grasping what it reaches for, eating, being fed, and being taken by the hand."""

from __future__ import annotations

import numpy as np
from conftest import SCENARIOS, trace_of


def _events(trace: tuple[dict, ...], kind: str) -> list[tuple[float, dict]]:
    return [(line["t"], e) for line in trace for e in line["events"] if e["kind"] == kind]


def test_alone_with_the_red_apple_it_takes_it_looks_at_it_and_eats_it() -> None:
    trace = trace_of("eat_red_apple")
    held = [line for line in trace if "redapple" in line["holding"].values()]
    assert held and held[0]["t"] <= 10.0, "it holds the apple within 10 s"
    grasps = _events(trace, "grasp")
    assert grasps and grasps[0][1]["subject"] == "redapple"
    hand = grasps[0][1]["hand"]
    closing = [line["grip"][0 if hand == "left" else 1] for line in held[:20]]
    assert closing[0] < 0.5 and closing[-1] == 1.0, "the fingers close over a few ticks"
    # Lifted before the eyes and looked at: within 8 cm of the look point, the gaze on it.
    before_eyes = [line for line in held if np.linalg.norm(np.subtract(line["objects"]["redapple"],
                                                                       [0.20, 0.0, -0.07])) < 0.08]
    assert len(before_eyes) > 10
    assert np.median([line["gaze_error_deg"] for line in before_eyes]) < 10.0
    bites = _events(trace, "bite")
    eaten = _events(trace, "eat")
    assert len(bites) >= 2 and len(eaten) == 1 and eaten[0][1]["subject"] == "redapple"
    assert 3.0 <= eaten[0][0] - bites[0][0] <= 6.0, "a few bites over 3-6 s"
    radii = [e["radius"] for _, e in bites if e["subject"] == "redapple"]
    assert radii == sorted(radii, reverse=True) and radii[-1] < 0.04, "the apple shrinks"
    after = [line for line in trace if line["t"] > eaten[0][0]]
    assert all("redapple" not in line["objects"] for line in after), "then it is gone"
    assert all(line["holding"] == {"left": None, "right": None} for line in after)


def _pushed_before_grasp(trace: tuple[dict, ...], name: str) -> tuple[float | None, float]:
    """(when the creature first closed a hand on `name`, how far (m, on the table) it had moved by then)."""
    start = np.array(trace[0]["objects"][name][:2])
    for line in trace:
        if any(e["kind"] == "grasp" and e["subject"] == name for e in line["events"]):
            return line["t"], float(np.linalg.norm(np.array(line["objects"][name][:2]) - start))
    return None, float(np.linalg.norm(np.array(trace[-1]["objects"][name][:2]) - start))


def test_a_paw_that_touches_the_apple_it_reaches_for_takes_it_instead_of_pushing_it_away(tmp_path) -> None:  # noqa: ANN001
    """An apple before its middle, and one a little nearer and to its left: the paw's fingers
    touch it first; it closes on it within 3.5 s, the apple moved at most 3 cm (it used to push
    them 40 and 25 cm across the table in 5 s, and never took them), and draws it against its palm."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    text = (SCENARIOS / "take_apple_before_it.toml").read_text()
    other = tmp_path / "nearer_left.toml"
    other.write_text(text.replace("[0.50, -0.05, -0.26]", "[0.45, 0.05, -0.26]"))
    for path in (SCENARIOS / "take_apple_before_it.toml", other):
        scenario = load_scenario(path)
        trace = tuple(trace_line(s, r.world.creature) for r, s in play(scenario, configure(scenario)))
        grasped_at, moved = _pushed_before_grasp(trace, "redapple")
        assert grasped_at is not None and grasped_at <= 3.5, (path.name, grasped_at, moved)
        assert moved <= 0.03, (path.name, moved)
        # Held against the palm, not in the air beside the fist where the fingers touched it.
        later = next(line for line in trace if line["t"] >= grasped_at + 0.5)
        hand = next(h for h, held in later["holding"].items() if held == "redapple")
        gap = np.linalg.norm(np.subtract(later["hands"][hand], later["objects"]["redapple"])) - 0.04
        assert gap < 0.02, (path.name, gap)



def test_an_apple_lying_before_its_chest_is_taken_by_one_paw_at_once(tmp_path) -> None:  # noqa: ANN001
    """Apples on the table 33-55 cm before it, on its midline or near it: one paw closes on each
    within 2 s, the apple moved at most 2 cm, and the other paw joins once it is lifted.  Two paws
    closing on one there met over it with both forearms on the table's edge: it was taken after
    3-6 s, pushed 13 cm, or never taken (55 cm out)."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    text = (SCENARIOS / "take_apple_before_it.toml").read_text().replace("duration = 6.0", "duration = 4.0")
    for where in ("[0.33, 0.04, -0.26]", "[0.38, -0.02, -0.26]", "[0.46, 0.0, -0.26]", "[0.55, -0.01, -0.26]"):
        path = tmp_path / "before_its_chest.toml"
        path.write_text(text.replace("[0.50, -0.05, -0.26]", where))
        scenario = load_scenario(path)
        trace = tuple(trace_line(s, r.world.creature) for r, s in play(scenario, configure(scenario)))
        grasped_at, moved = _pushed_before_grasp(trace, "redapple")
        assert grasped_at is not None and grasped_at <= 2.0, (where, grasped_at, moved)
        assert moved <= 0.02, (where, moved)
        first = next(line for line in trace if "redapple" in line["holding"].values())
        assert sum(held == "redapple" for held in first["holding"].values()) == 1, (where, "one paw takes it")
        assert trace[-1]["holding"] == {"left": "redapple", "right": "redapple"}, (where, "and the other joins")


def test_after_eating_it_is_sated() -> None:
    trace = trace_of("eat_red_apple")
    later = [line for line in trace if line["t"] >= 10.2]
    interest = [i["a_top"] for line in later for i in line["items"] if i["name"] == "second"]
    assert interest and interest[0] < 0.25, "the interest in red apples has dropped (from 1.0)"
    assert interest[-1] > interest[0], "and is coming back"
    assert all(line["focus"] != "second" or "reach" not in line["rules"] for line in later)


#: The mouth at rest in the creature frame (the head's front, below the eyes).
MOUTH = np.array([0.02, 0.0, -0.05])


def test_an_apple_held_before_its_face_is_taken_from_the_hand_and_eaten() -> None:
    trace = trace_of("feed_apple")
    offered = [line for line in trace if line["held"] == "greenapple"
               and np.linalg.norm(np.subtract(line["objects"]["greenapple"], MOUTH)) - 0.04 < 0.25]
    assert offered, "the visitor holds the apple within 25 cm of the mouth"
    t_offer = offered[0]["t"]
    taken = _events(trace, "taken")
    assert taken and taken[0][1]["subject"] == "greenapple"
    t_taken = taken[0][0]
    assert t_taken - t_offer <= 3.5, "taken from the hand within 3.5 s of the offer"
    assert taken[0][1]["creature_n"] > taken[0][1]["player_n"], "the stronger grip wins"
    after = [line for line in trace if line["t"] >= t_taken + 0.05]
    assert after[0]["held"] is None and "greenapple" in after[0]["holding"].values()
    eaten = _events(trace, "eat")
    assert eaten and eaten[0][1]["subject"] == "greenapple"
    assert eaten[0][0] - t_taken <= 8.0, "and eaten within 8 s more"


def test_an_eaten_apple_and_one_off_the_table_come_back_home() -> None:
    trace = trace_of("apples_come_back")
    returns = {e["subject"]: t for t, e in _events(trace, "return")}
    assert set(returns) == {"greenapple", "redapple"}
    gone = next(line["t"] for line in trace if "greenapple" not in line["objects"])
    assert abs(returns["greenapple"] - gone - 2.0) < 0.05, "it comes back after restock.after"
    off = next(line["t"] for line in trace if line["objects"]["redapple"][2] < -0.40)  # fell off the table
    assert returns["redapple"] - off < 2.5
    homes = {"redapple": [0.40, 0.15, -0.26], "greenapple": [0.40, -0.15, -0.26]}
    end = trace[-1]["objects"]
    for name, home in homes.items():
        assert np.linalg.norm(np.subtract(end[name], home)) < 0.05, f"{name} rolled back near home"


ARM = ("hand_left", "lower_arm_left", "upper_arm_left")


def test_a_hand_taken_by_the_visitor_follows_is_felt_and_looked_at_then_recovers() -> None:
    trace = trace_of("take_by_the_hand")
    led = [line for line in trace if line["held"] == "hand_left"]
    assert led and led[0]["t"] <= 0.55 and led[-1]["t"] >= 5.9
    distance = [np.linalg.norm(np.subtract(line["hands"]["left"], line["pointer"])) for line in led]
    assert max(distance) < 0.08, "the dragged hand stays within 8 cm of the player's hand"
    start = np.array(trace[0]["hands"]["left"])
    assert max(np.linalg.norm(np.subtract(line["hands"]["left"], start)) for line in led) > 0.1, "it is led"
    felt = [line for line in led if line["focus_kind"] == "touch" and line["focus_part"] in ARM]
    assert len(felt) >= 0.5 * len(led), "the focus is the touch on that arm at least half the time"
    assert np.median([line["gaze_error_deg"] for line in felt]) < 10.0, "and it looks at it"
    late = [line for line in trace if line["t"] >= 8.0]
    assert all(line["bend"]["upper_arm_left"] < 3.0 for line in late), "let go, the arm recovers"
    assert all(np.linalg.norm(np.subtract(line["hands"]["left"], start)) < 0.05 for line in late)


def test_grabbing_a_body_part_out_of_reach_stops_with_exit_2(tmp_path) -> None:  # noqa: ANN001
    from conftest import vcreature

    scenario = tmp_path / "far.toml"
    scenario.write_text('name = "far"\nduration = 1.0\n[[events]]\nt = 0.0\npointer = [0.6, -0.3, -0.2]\n'
                        '[[events]]\nt = 0.1\ngrab = "head"\n')
    result = vcreature("scenario", str(scenario), "--trace", str(tmp_path / "t.jsonl"))
    assert result.returncode == 2
    assert "'head'" in result.stderr and "a grasp needs" in result.stderr



def test_an_apple_held_out_still_a_little_aside_is_taken_where_its_fingers_touch_it(tmp_path) -> None:  # noqa: ANN001
    """The visitor holds the apple still 25 cm before it and to its left, lower than its face (the
    hand sent there at 2.3 s): the paw's fingers touch it first (its palm 6 cm off, never within
    arrive_gap), and it closes on it within 1.5 s of the offer, its chest bent less than 25
    degrees, and eats it.  It used to press on it for 10 s, its chest bending back to 52 degrees,
    before taking it."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    path = tmp_path / "held_out_aside.toml"
    path.write_text((SCENARIOS / "feed_apple.toml").read_text().replace("[0.19, 0.0, 0.0]", "[0.25, 0.10, -0.05]"))
    scenario = load_scenario(path)
    trace = tuple(trace_line(s, r.world.creature) for r, s in play(scenario, configure(scenario)))
    offered = 2.3
    grasps = _events(trace, "grasp")
    assert grasps and grasps[0][1]["subject"] == "greenapple"
    assert grasps[0][0] - offered <= 1.5, grasps[0][0]
    before = [line for line in trace if offered <= line["t"] <= grasps[0][0] + 0.5]
    assert max(line["bend"]["chest"] for line in before) < 25.0
    assert _events(trace, "eat"), "and eats it"


def test_a_visitor_who_pulls_the_offered_apple_back_hard_keeps_it() -> None:
    trace = trace_of("pull_apple_back")
    grasps = _events(trace, "grasp")
    assert grasps and grasps[0][1]["subject"] == "greenapple", "the creature's hand closes on the offer"
    let_go = _events(trace, "let_go")
    assert let_go and let_go[0][1]["why"] == "pulled away"
    assert not _events(trace, "taken")
    after = [line for line in trace if line["t"] > let_go[0][0]]
    assert all(line["held"] == "greenapple" and "greenapple" not in line["holding"].values() for line in after)


def test_a_session_logs_grasps_and_returns_and_replays_them_identically(tmp_path) -> None:  # noqa: ANN001
    import sqlite3

    from app.study.replay import check
    from app.study.session import run_session

    (tmp_path / "p.toml").write_text('name = "hands"\ndescription = "grasp and return"\nprofile = "default"\n'
                                     'duration = 3.0\nseed = 3\n', encoding="utf-8")
    (tmp_path / "in.toml").write_text(
        'name = "in"\nduration = 3.0\n[[events]]\nt = 0.0\npointer = [0.55, -0.45, -0.20]\n'
        '[[events]]\nt = 0.1\nset = { "restock.after" = 1.0 }\n[[events]]\nt = 0.2\nremove = "greenapple"\n',
        encoding="utf-8")
    session = run_session("P02", tmp_path / "p.toml", tmp_path / "sessions", tmp_path / "in.toml")
    conn = sqlite3.connect(session / "session.sqlite")
    try:
        kinds = [k for (k,) in conn.execute("SELECT kind FROM events ORDER BY tick")]
    finally:
        conn.close()
    assert "grasp" in kinds and "return" in kinds, "the creature's grasp and the apple's return are logged"
    ticks, mismatch = check(session)
    assert ticks == 150 and mismatch is None, "and a replay re-creates them tick for tick"


def _both(trace: tuple[dict, ...], name: str) -> list[dict]:
    return [line for line in trace if line["holding"] == {"left": name, "right": name}]


def test_an_apple_is_held_in_both_hands_before_its_face_and_eaten() -> None:
    trace = trace_of("eat_red_apple")
    both = _both(trace, "redapple")
    first = next(line["t"] for line in trace if "redapple" in line["holding"].values())
    assert both and both[0]["t"] - first <= 2.5, "the free hand joins while it is lifted and looked at"
    eaten = _events(trace, "eat")[0][0]
    assert eaten - both[0]["t"] >= 3.0 and both[-1]["t"] >= eaten - 0.05, "both hold it until it is eaten"
    sides = [(line["hands"]["left"][1] - line["objects"]["redapple"][1],
              line["hands"]["right"][1] - line["objects"]["redapple"][1]) for line in both]
    assert all(left > 0.02 and right < -0.02 for left, right in sides), "one paw on each side of it"
    before_eyes = [line for line in both if np.linalg.norm(np.subtract(line["objects"]["redapple"],
                                                                       [0.20, 0.0, -0.07])) < 0.08]
    assert len(before_eyes) * 0.02 >= 0.5, "held in both hands before the eyes for at least half a second"
    after = [line for line in trace if line["t"] > eaten]
    assert all(line["holding"] == {"left": None, "right": None} for line in after)
    assert [e["hand"] for _, e in _events(trace, "let_go")] == ["left", "right"]


def test_a_thing_it_may_not_eat_is_held_in_both_hands_and_put_back_down() -> None:
    trace = trace_of("two_hands_put_down")
    both = _both(trace, "greenapple")
    assert both and both[-1]["t"] - both[0]["t"] >= 2.0, "held in both hands for a while"
    let_go = _events(trace, "let_go")
    assert sorted(e["hand"] for _, e in let_go) == ["left", "right"] and all(e["why"] == "open" for _, e in let_go)
    assert not _events(trace, "eat") and not _events(trace, "bite")
    end = trace[-1]
    assert end["holding"] == {"left": None, "right": None}
    taken = np.array([0.40, -0.10, -0.26])
    print(f"\nput down {np.linalg.norm(np.subtract(end['objects']['greenapple'], taken)):.3f} m from where it was")
    assert abs(end["objects"]["greenapple"][2] - taken[2]) < 0.005, "back on the table"
    # and left be: no paw goes to it again (one was held out to it, not taking it, from the
    # release to the end, 4 s); it rests where it was put down (let go `hands.put_down_lift`,
    # 1 cm, above the table, it drops that: only its way along the table counts).
    released = let_go[-1][0]
    after = [line for line in trace if line["t"] > released + 0.02]
    assert not any(line["reach_targets"] for line in after)
    assert np.linalg.norm(np.subtract(end["objects"]["greenapple"], after[0]["objects"]["greenapple"])[:2]) < 0.01
    assert np.linalg.norm(np.subtract(end["objects"]["greenapple"], taken)[:2]) < 0.10, "near where it was"
