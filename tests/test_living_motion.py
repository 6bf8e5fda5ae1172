"""Moves like a living thing: touch felt over the whole tick, gaze without glitches, reaching
only for what it can reach.  Each figure on a scenario of its own (config/scenarios/)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from conftest import SCENARIOS, trace_of

from app.headless import configure, play
from app.rotations import quat_conjugate, quat_multiply, quat_to_rotvec
from app.scenario import load_scenario


def window(trace: tuple[dict, ...], t0: float, t1: float) -> list[dict]:
    return [line for line in trace if t0 <= line["t"] <= t1]


def test_a_hit_of_a_few_milliseconds_is_felt_though_it_is_over_by_the_tick() -> None:
    scenario = load_scenario(SCENARIOS / "fast_hit_on_head.toml")
    felt = []
    for runtime, snapshot in play(scenario, configure(scenario)):
        touch, state = snapshot.thought.touch, snapshot.state
        hits = [f for part, other, f in zip(touch.parts, touch.others, touch.force, strict=True)
                if other == "bullet" and part in ("head", "neck")]
        if hits:
            bullet = runtime.world.thing("bullet").body_id
            still = runtime.physics.getContactPoints(bodyA=runtime.world.creature.body_id, bodyB=bullet)
            felt.append((state.t, max(hits), len(still), snapshot.thought.attention.focus_key))
    assert felt, "the 27 m/s apple on the head is felt"
    t, force, touching_at_tick, focus = felt[0]
    assert 1.0 < t <= 1.04 and force > 100.0
    assert touching_at_tick == 0            # the contact was over before the tick read the world
    assert focus == ("touch", "bullet", "head")


def test_resting_contacts_with_the_table_never_take_the_focus() -> None:
    trace = trace_of("fast_hit_on_head")
    on_table = [line for line in trace if any(c["other"] == "table" for c in line["contacts"])]
    assert len(on_table) > 0.3 * len(trace)  # its arms lie on the table much of the time
    assert not [line["t"] for line in trace if line["focus"] == "table"]


def test_eyes_follow_a_slowly_drifting_hand_without_flicks() -> None:
    lines = window(trace_of("track_slow_hand"), 1.0, 7.0)
    assert {line["focus"] for line in lines} == {"pointer"}
    errors = np.array([line["gaze_error_deg"] for line in lines])
    assert np.mean(errors > 10.0) <= 0.01
    assert errors.max() <= 15.0


def test_gaze_stays_on_the_players_hand_while_its_hands_touch_it() -> None:
    trace = trace_of("approach_by_hand")
    touching = [line for line in trace
                if any(c["other"] == "pointer" and c["part"].startswith("hand") for c in line["contacts"])]
    assert len(touching) > 50
    assert max(line["gaze_error_deg"] for line in touching) <= 20.0


def test_a_hand_out_of_reach_behind_it_is_watched_not_flailed_for() -> None:
    scenario = load_scenario(SCENARIOS / "hand_behind.toml")
    palms, trunk, foci = [], [], set()
    for runtime, snapshot in play(scenario, configure(scenario)):
        if snapshot.state.t < 4.5:  # 3 s after the hand came to rest behind it
            continue
        motion, state = snapshot.thought.motion, snapshot.state
        palms.append([motion.palms["left"], motion.palms["right"]])
        chest = runtime.world.creature.part_link["chest"] + 1
        trunk.append(float(np.degrees(np.linalg.norm(quat_to_rotvec(
            _quat_of(state.frame_rot[chest]))))))
        foci.add(snapshot.thought.decision.focus)
    palms_arr = np.asarray(palms)
    assert foci == {"pointer"}                             # it keeps the hand in view
    assert palms_arr[:, :, 0].min() > -0.10                 # no hand behind its back (the back is at x -0.14)
    speed = np.linalg.norm(np.diff(palms_arr, axis=0), axis=2) / 0.02
    assert speed.mean() <= 0.15
    assert max(trunk) <= 12.0


def test_a_hand_at_the_edge_of_reach_is_not_reached_for_and_given_up_again_and_again() -> None:
    """A hand resting about arm + lean away, watched: the reach goes on or stays off, it does not
    send a paw out and call it back with every few millimetres its own lean moves the shoulder (36
    times in hand_over_apple's 26 s, 36 in alone_a_minute's 60 s; now 2 and 6)."""
    for name in ("hand_over_apple", "alone_a_minute"):
        trace = trace_of(name)
        toggles = sum(1 for a, b in zip(trace, trace[1:], strict=False)
                      if a["focus"] == b["focus"] and bool(a["reach_targets"]) != bool(b["reach_targets"]))
        assert toggles / (trace[-1]["t"] - trace[0]["t"]) <= 0.2, (name, toggles)


def _quat_of(rot: np.ndarray) -> np.ndarray:
    """Quaternion (1, 4) of a rotation matrix (3, 3) (the chest's tilt from upright)."""
    w = np.sqrt(max(1.0 + np.trace(rot), 1e-12)) / 2.0
    return np.array([[(rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w),
                      (rot[1, 0] - rot[0, 1]) / (4 * w), w]])


def test_posture_is_back_within_5_degrees_of_an_undisturbed_run_3_s_after_a_shake() -> None:
    shaken = load_scenario(SCENARIOS / "shake_then_rest.toml")
    calm = replace(shaken, events=tuple(e for e in shaken.events if e.t == 0.0))  # the hand stays away

    def poses(scenario: object) -> dict[float, tuple[np.ndarray, np.ndarray]]:
        return {round(s.state.t, 2): (s.state.ball_q.copy(), s.state.hinge_q.copy())
                for _, s in play(scenario, configure(scenario))}  # type: ignore[arg-type]

    a, b = poses(shaken), poses(calm)
    shake_end = max(e.t + e.shake.duration for e in shaken.events if e.shake is not None)
    worst_during = worst_after = 0.0
    for t in a:
        (qa, ha), (qb, hb) = a[t], b[t]
        ball = np.degrees(np.linalg.norm(quat_to_rotvec(quat_multiply(quat_conjugate(qb), qa)), axis=1))
        off = max(float(ball.max()), float(np.degrees(np.abs(ha - hb)).max()))
        if t <= shake_end:
            worst_during = max(worst_during, off)
        elif t >= shake_end + 3.0:
            worst_after = max(worst_after, off)
    assert worst_during > 15.0      # the shake did bend it
    assert worst_after <= 5.0


def test_holding_the_visitors_still_hand_its_head_watches_it_without_nodding() -> None:
    """Its paws on the visitor's hand, held still before it: the head holds still too.  With the
    neck and head damped at their twist's rate (`actuation.damp_at_largest` empty) their bends rang
    at 1.8 Hz here, nodding through 44 degrees at a median 104 deg/s."""
    scenario = load_scenario(SCENARIOS / "hold_hands_still.toml")
    config = configure(scenario)
    pitch, reach, rows = [], [], None
    for runtime, snapshot in play(scenario, config):
        state = snapshot.state
        if state.t < 4.5:  # the paws are on the hand from about 3.2 s
            continue
        if rows is None:
            balls = [j.name for j in runtime.world.creature.joints if j.kind == "ball"]
            rows = [balls.index("neck"), balls.index("head")]
        turns = quat_to_rotvec(np.asarray(state.ball_q))
        pitch.append(float(np.degrees(turns[rows, 1].sum())))
        hand = state.position("pointer")
        reach.append([float(np.linalg.norm(snapshot.thought.motion.palms[h] - hand)) for h in ("left", "right")])
    rate = np.abs(np.diff(pitch)) / config.physics.control_dt
    assert np.median(rate) < 20.0, np.median(rate)          # a nod, neck and head together
    assert np.all(np.median(reach, axis=0) < 0.10)            # with both paws on the hand all along


def test_an_apple_out_of_reach_in_front_gets_an_open_hand_held_out_and_a_lean_not_a_reach() -> None:
    scenario = load_scenario(SCENARIOS / "apple_out_of_reach.toml")
    rows = []
    for runtime, snapshot in play(scenario, configure(scenario)):
        motion, state = snapshot.thought.motion, snapshot.state
        chest = state.frame_rot[runtime.world.creature.part_link["chest"] + 1]
        rows.append((state.t, motion.palms["left"].copy(), motion.palms["right"].copy(), motion.grip,
                     float(np.degrees(np.linalg.norm(quat_to_rotvec(_quat_of(chest))))), float(chest[0, 2]),
                     snapshot.thought.decision.focus, snapshot.thought.gaze_error_deg,
                     [e[0] for e in state.events], state.obj_pos[state.names.index("redapple")].copy()))
    apple = rows[0][9]
    rest = rows[0][1]
    late = [r for r in rows if r[0] >= 3.0]
    left = np.asarray([r[1] for r in late])
    right = np.asarray([r[2] for r in late])
    out = left.mean(axis=0) - rest
    toward = (apple - rest) / np.linalg.norm(apple - rest)
    speed = max(float(np.linalg.norm(np.diff(p, axis=0), axis=1).mean()) / 0.02 for p in (left, right))
    trunk = max(r[4] for r in late)
    lean = np.degrees(np.arcsin(np.mean([r[5] for r in late])))
    print(f"\nleft palm held out {np.linalg.norm(out):.3f} m ({out @ toward / np.linalg.norm(out):.2f} of it towards "
          f"the apple), {np.linalg.norm(apple - left.mean(axis=0)):.3f} m short of it; grip {late[-1][3]}; mean palm "
          f"speed {speed:.3f} m/s; trunk {trunk:.1f} deg at most, leaning {lean:.1f} deg forwards; worst trunk "
          f"in the first 3 s {max(r[4] for r in rows if r[0] < 3.0):.1f} deg")
    assert all(r[6] == "redapple" for r in late) and np.median([r[7] for r in late]) < 5.0, "watched"
    assert not any("grasp" in r[8] for r in rows) and np.linalg.norm(late[-1][9] - apple) < 0.01, "not reached"
    assert np.linalg.norm(out) > 0.15 and out @ toward > 0.8 * np.linalg.norm(out), "a hand held out towards it"
    assert all(r[3][0] <= -0.9 and r[3][1] == 0.0 for r in late), "its fingers open, the other hand relaxed"
    assert speed <= 0.15 and trunk <= 12.0, "no flailing"
    assert lean >= 2.0, "a gentle lean towards it"
