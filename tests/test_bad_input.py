"""Bad input, from files and the command line: one line naming the file or option, the key and
what is allowed; exit code 2; no file created or changed (an existing trace left as it was)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from app.entry.cli import main

EXISTING_TRACE = '{"t":0.02,"old":true}\n'


def tree(root: Path) -> dict[str, str]:
    """Every path under `root` with a hash of its bytes (folders as 'dir'): what a run may not change."""
    return {str(p.relative_to(root)): ("dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*"))}


def refused(capsys: pytest.CaptureFixture[str], root: Path, *args: str) -> str:
    """Run the command line; assert exit 2, one line on stderr, no traceback, nothing under
    `root` created or changed; return that line."""
    before = tree(root)
    with pytest.raises(SystemExit) as leave:
        raise SystemExit(main(list(args)))
    err = capsys.readouterr().err
    assert leave.value.code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert tree(root) == before
    return err


SCENE = 'name = "bad"\nduration = 1.0\n'
APPLE = '[[objects]]\nlabel = "redapple"\nposition = [0.40, 0.15, -0.26]\n'

# (scenario text, words the message must hold)
SCENARIOS = [
    (SCENE + APPLE + 'name = "a"\n' + APPLE + 'name = "a"\n', ["objects[1].name", "'a'", "already taken"]),
    (SCENE + APPLE + 'name = "pointer"\n', ["objects[0].name", "reserved", "pointer, table"]),
    (SCENE + APPLE + 'name = "table"\n', ["objects[0].name", "reserved"]),
    (SCENE + APPLE + APPLE, ["objects[1].position", "inside 'redapple'"]),
    (SCENE + '[[objects]]\nlabel = "redapple"\nposition = [0.40, 0.0, -0.31]\n',
     ["objects[0].position", "inside the table"]),
    (SCENE + '[[objects]]\nlabel = "redapple"\nposition = [0.0, 0.0, 0.0]\n',
     ["objects[0].position", "inside the creature"]),
    (SCENE + '[[events]]\nt = 0.1\npointer = [1e308, 1e308, 1e308]\n', ["events[0].pointer[0]", "[-5.0, 5.0]"]),
    (SCENE + '[[events]]\nt = 0.1\nspawn = { label = "redapple", position = [0.4, 0, 0], velocity = [1e308, 0, 0] }\n',
     ["events[0].spawn.velocity[0]", "[-30.0, 30.0]"]),
    (SCENE + '[[events]]\nt = 0.1\nspawn = { label = "redapple", position = [0.45, 0, -0.3] }\n',
     ["events[0].spawn.position", "inside the table"]),
    (SCENE + '[[events]]\nt = 0.1\nspawn = { label = "redapple", position = [0.4, 0, 0], name = "table" }\n',
     ["events[0].spawn.name", "reserved"]),
    ('name = "bad"\nduration = 1e7\n', ["duration", "86400"]),
    ('name = "bad"\nduration = 0.001\n', ["duration", "shorter than one control tick"]),
    ('name = "bad"\nduration = nan\n', ["duration", "finite"]),
    (SCENE + '[[events]]\nt = 2.0\nmarker = "late"\n', ["events[0].t", "after the end"]),
    (SCENE + '[[events]]\nt = 0.5\nset = { "physics.control_steps" = 40 }\n',
     ["events[0].set.physics.control_steps", "cannot change while running"]),
    (SCENE + '[[events]]\nt = 0.5\nset = { "scene.table_top" = -0.2 }\n',
     ["events[0].set.scene.table_top", "cannot change while running"]),
    (SCENE + '[[events]]\nt = 0.5\nset = { "pointer.radius" = 0.05 }\n',
     ["events[0].set.pointer.radius", "cannot change while running"]),
    (SCENE + '[[events]]\nt = 0.5\ngrab = "banana"\n', ["t=0.5 (grab)", "no object or body part named 'banana'"]),
    (SCENE + '[[events]]\nt = 0.1\nremove = "redapple"\n[[events]]\nt = 0.5\nremove = "redapple"\n',
     ["events[1].remove", "no object named 'redapple' at t=0.5"]),
    (SCENE + '[[events]]\nt = 0.1\nshake = { amplitude = 0.1, frequency = 2, duration = 1e9 }\n',
     ["events[0].shake.duration", "86400"]),
    (SCENE + '[[events]]\nt = 0.1\nshake = { amplitude = 0.1, frequency = 2, duration = 1, axis = [0, 0, 0] }\n',
     ["events[0].shake.axis", "direction"]),
    (SCENE + '[set]\n"seed" = -1\n', ["seed", "[0, 9223372036854775807]"]),
]


@pytest.mark.parametrize(("text", "words"), SCENARIOS, ids=[f"scenario{i}" for i in range(len(SCENARIOS))])
def test_bad_scenarios_are_refused_and_leave_the_trace(tmp_path, capsys, text, words):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    trace = tmp_path / "trace.jsonl"
    trace.write_text(EXISTING_TRACE)
    err = refused(capsys, tmp_path, "scenario", str(scenario), "--trace", str(trace))
    assert "bad.toml" in err
    for word in words:
        assert word in err


def test_a_scenario_failing_mid_run_leaves_the_old_trace(tmp_path, capsys):
    """A spawn into the creature is found only when it happens (the creature moves): the run
    stops there, exit 2, and the trace that was there before is untouched, no partial one left."""
    scenario = tmp_path / "late.toml"
    scenario.write_text(SCENE + '[[events]]\nt = 0.3\nspawn = { label = "redapple", position = [0.0, 0.0, 0.0] }\n')
    trace = tmp_path / "trace.jsonl"
    trace.write_text(EXISTING_TRACE)
    err = refused(capsys, tmp_path, "scenario", str(scenario), "--trace", str(trace))
    assert "late.toml" in err and "t=0.3" in err and "inside the creature" in err


# (profile text, key, words)
PROFILES = [
    ('[[scene.objects]]\nlabel = "pointer"\nposition = [0.4, 0.0, -0.26]\n', ["scene.objects[0].label", "pointer"]),
    ('[scene]\ntable_x = [0.80, 0.10]\n', ["scene.table_x", "[low, high]"]),
    ('[scene]\ntable_top = 1e30\n', ["scene.table_top", "[-5.0, 5.0]"]),
    ('[scene]\nfloor = 0.0\n', ["scene.floor", "below the table"]),
    ('[scene]\nfloor = -0.4\n', ["scene.floor", "seat"]),
    ('[pointer]\nstart = [1e308, 0, 0]\n', ["pointer.start[0]", "[-5.0, 5.0]"]),
]


@pytest.mark.parametrize(("text", "words"), PROFILES, ids=[f"profile{i}" for i in range(len(PROFILES))])
def test_bad_profiles_are_refused(tmp_path, capsys, text, words):
    profile = tmp_path / "site.toml"
    profile.write_text(text)
    scenario = tmp_path / "ok.toml"
    scenario.write_text('name = "ok"\nduration = 0.1\n')
    trace = tmp_path / "trace.jsonl"
    err = refused(capsys, tmp_path, "scenario", str(scenario), "--trace", str(trace), "--profile", str(profile))
    assert "site.toml" in err
    for word in words:
        assert word in err


# (command line after the subcommand's own files, option named, words)
OPTIONS = [
    (["scenario", "{ok}", "--trace", "{out}", "--seed", "-5"], ["--seed", "[0, 9223372036854775807]"]),
    (["scenario", "{ok}", "--trace", "{out}", "--seed", str(2**64)], ["--seed"]),
    (["scenario", "{ok}", "--trace", "{out}", "--seed", "seven"], ["--seed", "whole number"]),
    (["kiosk", "--headless", "--scratch", "--seconds", "-5"], ["--seconds", "(0, 86400]"]),
    (["kiosk", "--headless", "--scratch", "--seconds", "nan"], ["--seconds", "finite"]),
    (["kiosk", "--headless", "--scratch", "--seed", str(2**64)], ["--seed"]),
    (["devices", "--test", "simulated", "--seconds", "-1"], ["--seconds"]),
    (["kiosk-pin", "--stdin", "--iterations", "2000000000"], ["--iterations", "10000000"]),
    (["report", "{ok}", "{out}", "--bin", "1e-9"], ["--bin", "[0.1, 86400]"]),
    (["report", "{ok}", "{out}", "--bin", "inf"], ["--bin", "finite"]),
    (["screenshot", "{out}", "--at", "-1"], ["--at"]),
    (["study", "--participant", "P01", "--protocol", "paper", "--headless", "--seed", "-5",
      "--sessions", "{dir}/sessions"], ["--seed"]),
]


@pytest.mark.parametrize(("args", "words"), OPTIONS, ids=[" ".join(a[:1] + a[-2:]) for a, _ in OPTIONS])
def test_bad_options_are_refused_in_one_line(tmp_path, capsys, args, words):
    ok = tmp_path / "ok.toml"
    ok.write_text('name = "ok"\nduration = 0.1\n')
    filled = [a.format(ok=ok, out=tmp_path / "out.png", dir=tmp_path) for a in args]
    err = refused(capsys, tmp_path, *filled)
    for word in words:
        assert word in err
    assert "usage:" not in err


@pytest.mark.parametrize("code", ["P01\n", "P01 ", "p01", "P01/..", "PATIENT01", "١٢"])
def test_participant_codes_are_matched_whole(tmp_path, capsys, code):
    err = refused(capsys, tmp_path, "study", "--participant", code, "--protocol", "paper", "--headless",
                  "--sessions", str(tmp_path / "sessions"))
    assert "--participant" in err and "participant code" in err


@pytest.mark.parametrize("pin", ["١٢٣٤", "²³⁴⁵", "12a4", "123", "1234567890123", "１２３４"])
def test_kiosk_pin_takes_ascii_digits_only(tmp_path, capsys, monkeypatch, pin):
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO(pin + "\n"))
    err = refused(capsys, tmp_path, "kiosk-pin", "--stdin")
    assert "kiosk-pin" in err and "0-9" in err


def test_kiosk_pin_without_a_terminal_says_so(tmp_path):
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "app", "kiosk-pin"], capture_output=True, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True, timeout=120,
                            cwd=Path(__file__).resolve().parents[1])
    assert result.returncode == 2, result.stderr
    assert "--stdin" in result.stderr and "Traceback" not in result.stderr


def test_a_pin_hash_that_would_freeze_the_prompt_is_refused(tmp_path, capsys):
    from app.kiosk.pin import hash_pin

    slow = hash_pin("1234", 10_000).replace("$10000$", "$99999999999$")
    site = tmp_path / "kiosk.toml"
    site.write_text(f'[operator]\npin_hash = "{slow}"\n')
    err = refused(capsys, tmp_path, "kiosk-stats", "--kiosk-config", str(site))
    assert "kiosk.toml" in err and "operator.pin_hash" in err and "10000000" in err


PROTOCOL = 'name = "p"\nprofile = "paper"\nduration = 2.0\n'
# (protocol text, words)
PROTOCOLS = [
    (PROTOCOL + '[[ramp]]\nkey = "attention.top_down.redapple"\nstart = 0.0\nstep = 0.0\nevery = 1e-6\n',
     ["ramp[0].every", "shorter than one control tick"]),
    ('name = "p"\nduration = 1e6\n', ["duration", "86400"]),
    ('name = "p"\nduration = 0.001\n', ["duration", "shorter than one control tick"]),
    (PROTOCOL + '[[schedule]]\nt = 1.0\nset = { "attention.top_down.redapple" = 0.5 }\n'
     '[[ramp]]\nkey = "attention.top_down.redapple"\nstart = 0.1\nstep = 0.1\nevery = 1.0\n',
     ["schedule", "t=1", "0.5", "give them different times"]),
    (PROTOCOL + '[[schedule]]\nt = 1.0\nset = { "physics.control_steps" = 40 }\n',
     ["schedule[0].set.physics.control_steps", "cannot change while running"]),
    (PROTOCOL + '[[ramp]]\nkey = "pointer.radius"\nstart = 0.03\nstep = 0.001\nevery = 0.5\n',
     ["ramp[0].key.pointer.radius", "cannot change while running"]),
    ('name = "p"\nprofile = "bad_profile.toml"\nduration = 1.0\n', ["scene.objects[0].label", "pointer"]),
]


@pytest.mark.parametrize(("text", "words"), PROTOCOLS, ids=[f"protocol{i}" for i in range(len(PROTOCOLS))])
def test_bad_protocols_leave_no_session(tmp_path, capsys, text, words):
    (tmp_path / "bad_profile.toml").write_text('[[scene.objects]]\nlabel = "pointer"\nposition = [0.4, 0, -0.26]\n')
    protocol = tmp_path / "proto.toml"
    protocol.write_text(text)
    err = refused(capsys, tmp_path, "study", "--participant", "P01", "--protocol", str(protocol), "--headless",
                  "--sessions", str(tmp_path / "sessions"))
    assert ".toml" in err
    for word in words:
        assert word in err


def test_a_study_input_with_an_object_inside_the_creature_leaves_no_session(tmp_path, capsys):
    visit = tmp_path / "visit.toml"
    visit.write_text(SCENE + '[[objects]]\nlabel = "redapple"\nposition = [0.0, 0.0, 0.0]\n')
    protocol = tmp_path / "proto.toml"
    protocol.write_text(PROTOCOL)
    err = refused(capsys, tmp_path, "study", "--participant", "P01", "--protocol", str(protocol), "--headless",
                  "--input", str(visit), "--sessions", str(tmp_path / "sessions"))
    assert "visit.toml" in err and "objects[0].position" in err and "inside the creature" in err


def test_export_into_a_path_under_a_file_is_refused(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    not_db = tmp_path / "s.sqlite"
    not_db.write_bytes(b"SQLite format 3\x00" + bytes(84))  # checked after the output path
    err = refused(capsys, tmp_path, "export", str(not_db), str(afile / "sub"))
    assert "afile" in err and "not a folder" in err
