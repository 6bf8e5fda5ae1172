"""Protocol files: the paper's schedule, counterbalancing, participant codes, and clear errors."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from app.settings import SettingsError
from app.study.protocol import check_code, latin_row, load_protocol, resolve_protocol
from app.study.session import run_session

ROOT = Path(__file__).resolve().parents[1]


def study(*args: str) -> subprocess.CompletedProcess:
    """The study commands on the real command line."""
    return subprocess.run([sys.executable, "-m", "app.study", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)


def test_paper_protocol_raises_both_apples_every_minute():
    protocol = load_protocol(resolve_protocol("paper"))
    assert protocol.duration == 600.0 and protocol.profile == "paper"
    steps = protocol.steps_for("P01")
    assert [s.t for s in steps] == [60.0 * k for k in range(10)]
    for k, step in enumerate(steps):
        assert step.changes == {"attention.top_down.redapple": pytest.approx(0.1 * (k + 1)),
                                "attention.top_down.greenapple": pytest.approx(0.1 * (k + 1))}
    rises = [b.changes["attention.top_down.redapple"] - a.changes["attention.top_down.redapple"]
             for a, b in zip(steps, steps[1:], strict=False)]
    assert rises == pytest.approx([0.1] * 9)


def test_counterbalanced_orders_follow_the_participant_number():
    protocol = load_protocol(resolve_protocol("counterbalanced"))
    assert protocol.condition_order("P01") == ("red-preferred", "green-preferred")
    assert protocol.condition_order("P02") == ("green-preferred", "red-preferred")
    assert protocol.condition_order("P03") == protocol.condition_order("P01")
    steps = protocol.steps_for("P02")
    assert steps[0].t == 0.0 and steps[0].changes["attention.top_down.greenapple"] == pytest.approx(0.2)
    second = next(s for s in steps if s.t == 300.0)
    assert second.changes["attention.top_down.redapple"] == pytest.approx(0.2)
    assert second.changes["attention.top_down.greenapple"] == pytest.approx(0.1)


def test_balanced_latin_square_rows():
    rows = [latin_row(4, r) for r in range(4)]
    assert all(sorted(r) == [0, 1, 2, 3] for r in rows)
    follows = {(r[i], r[i + 1]) for r in rows for i in range(3)}
    assert len(follows) == 12  # every ordered pair of conditions follows once


@pytest.mark.parametrize("code", ["P01", "AB1234", "S7"])
def test_participant_codes_accepted(code):
    assert check_code(code) == code


@pytest.mark.parametrize("code", ["Anna", "P 01", "p01", "P01 ", "../P01", "P-01", "", "Anna Smith", "P12345"])
def test_participant_names_and_odd_codes_refused(code):
    with pytest.raises(SettingsError, match="not a participant code"):
        check_code(code)


def test_schedule_applies_changes_at_the_right_ticks(tmp_path):
    protocol = tmp_path / "steps.toml"
    protocol.write_text("""name = "steps"
profile = "paper"
duration = 1.5
seed = 3
[[schedule]]
t = 0.5
label = "half a second"
set = { "attention.top_down.redapple" = 0.3 }
[[ramp]]
key = "attention.top_down.greenapple"
start = 0.25
step = 0.25
every = 0.4
""", encoding="utf-8")
    session = run_session("P05", protocol, tmp_path / "sessions")
    conn = sqlite3.connect(session / "session.sqlite")
    steps = conn.execute("SELECT tick, t, subject, detail FROM events WHERE kind = 'schedule' ORDER BY id").fetchall()
    # control ticks are 20 ms; tick k consumes its inputs at t = (k - 1) * 0.02
    assert [(tick, round(t, 6)) for tick, t, _, _ in steps] == [(1, 0.0), (21, 0.4), (26, 0.5), (41, 0.8), (61, 1.2)]
    assert json.loads(steps[2][3]) == {"set": {"attention.top_down.redapple": 0.3}}
    a_top = {(tick, name): top for tick, name, top in conn.execute(
        "SELECT tick, name, a_top FROM tick_items WHERE kind = 'visual'")}
    assert a_top[(25, "redapple")] == 1.0 and a_top[(26, "redapple")] == 0.3
    assert a_top[(20, "greenapple")] == 0.25 and a_top[(21, "greenapple")] == 0.5
    assert a_top[(60, "greenapple")] == 0.75 and a_top[(61, "greenapple")] == 1.0
    m = dict(conn.execute("SELECT key, value FROM manifest"))
    assert json.loads(m["seed"]) == 3 and json.loads(m["participant"]) == "P05"
    conn.close()


BAD = [
    ("duration = -1.0\n", "duration"),
    ('duration = 3.0\ncolour = "red"\n', "colour"),
    ('duration = 3.0\n[[schedule]]\nt = 1.0\nset = { "attention.k_Q" = 1.0 }\n', "schedule[0].set.attention.k_Q"),
    ('duration = 3.0\n[[schedule]]\nt = 1.0\nset = { "mind.t_look" = "high" }\n', "schedule[0].set.mind.t_look"),
    ('duration = 3.0\n[[schedule]]\nt = 5.0\nset = {}\n', "schedule[0].t"),
    ('duration = 3.0\n[[schedule]]\nset = {}\n', "schedule[0].t"),
    ('duration = 3.0\n[[ramp]]\nkey = "attention.k_T"\nstart = -1.0\nstep = 1.0\nevery = 1.0\n', "ramp[0].key"),
    ('duration = 3.0\n[[ramp]]\nkey = "attention.k_T"\nstart = 1.0\nstep = 1.0\nevery = 0.0\n', "ramp[0].every"),
    ('duration = 3.0\nprofile = "nonesuch"\n', "profile"),
    ('duration = 3.0\ncounterbalance = "sometimes"\n', "counterbalance"),
    ('duration = 3.0\ncounterbalance = "within"\n[[conditions]]\nname = "a"\n[[conditions]]\nname = "b"\n', "block"),
    ('duration = 3.0\ncounterbalance = "between"\n[[conditions]]\nname = "a"\nset = { "vision.fov_deg" = 0.0 }\n'
     '[[conditions]]\nname = "b"\n', "conditions[0].set.vision.fov_deg"),
]


@pytest.mark.parametrize(("body", "key"), BAD)
def test_bad_protocol_names_file_and_key(tmp_path, body, key):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n' + body, encoding="utf-8")
    with pytest.raises(SettingsError) as error:
        load_protocol(path)
    assert error.value.source == str(path) and error.value.key == key


def test_bad_protocol_and_code_exit_2_on_the_command_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\nduration = 3.0\n[[schedule]]\nt = 1.0\nset = { "attention.k_Q" = 1.0 }\n')
    result = study("study", "--participant", "P01", "--protocol", str(path), "--headless",
                   "--sessions", str(tmp_path / "s"))
    assert result.returncode == 2, result.stderr
    assert str(path) in result.stderr and "schedule[0].set.attention.k_Q" in result.stderr
    assert len([line for line in result.stderr.splitlines() if line.startswith("vcreature")]) == 1
    assert not (tmp_path / "s").exists() or not any((tmp_path / "s").iterdir())
    result = study("study", "--participant", "Anna Smith", "--protocol", "paper", "--headless",
                   "--sessions", str(tmp_path / "s"))
    assert result.returncode == 2 and "--participant" in result.stderr and "not a participant code" in result.stderr
    result = study("study", "--participant", "P01", "--protocol", str(tmp_path / "missing.toml"), "--headless")
    assert result.returncode == 2 and "missing.toml: no such file" in result.stderr
    path.write_text("name = [unclosed\n")
    result = study("study", "--participant", "P01", "--protocol", str(path), "--headless")
    assert result.returncode == 2 and "is not valid TOML" in result.stderr
