"""Config and scenario files: Table 1 verbatim, and clear errors with exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import vcreature

from app.config import load_config
from app.settings import SettingsError


def test_paper_profile_holds_table_1() -> None:
    paper = load_config("paper")
    assert (paper.attention.k_T, paper.attention.k_S, paper.attention.k_R) == (0.03, 0.03, 0.03)
    assert paper.attention.k_P == pytest.approx(2.0e-5)
    table_1 = {"pointer": 0.5, "redapple": 1.0, "greenapple": 0.0}
    assert {k: paper.attention.top_down[k] for k in table_1} == table_1
    assert (paper.mind.t_look, paper.mind.t_touch) == (0.05, 0.2)


def test_control_period_is_a_whole_number_of_physics_steps() -> None:
    """2 kHz physics, 50 Hz control (40 steps a tick), in both shipped configs."""
    for config in (load_config(), load_config("paper")):
        assert config.physics.dt == pytest.approx(0.0005)
        assert config.physics.control_steps == 40 and config.physics.control_dt == pytest.approx(0.02)


@pytest.mark.parametrize(("override", "words"), [
    ({"attention.k_T": "fast"}, ["attention.k_T", "number"]),
    ({"vision.fov_deg": -10.0}, ["vision.fov_deg", "(0.0, 360.0]"]),
    ({"attention.bogus": 1.0}, ["attention.bogus", "unknown key"]),
])
def test_bad_values_name_the_key_and_what_is_allowed(override: dict, words: list[str]) -> None:
    with pytest.raises(SettingsError) as error:
        load_config().with_overrides(override, "my.toml")
    for word in ["my.toml", *words]:
        assert word in str(error.value)


def test_bad_profile_file_exits_2_with_one_message(tmp_path: Path) -> None:
    profile = tmp_path / "bad.toml"
    profile.write_text("[mind]\nt_look = 'high'\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text('name = "x"\nduration = 0.1\n')
    result = vcreature("scenario", str(scenario), "--trace", str(tmp_path / "t.jsonl"), "--profile", str(profile))
    assert result.returncode == 2
    assert "bad.toml" in result.stderr and "mind.t_look" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(("text", "words"), [
    ('name = "x"\nduration = 1.0\n[[events]]\nt = 0.5\ngrab = "redapple"\nrelease = true\n',
     ["events[0]", "exactly one"]),
    ('name = "x"\nduration = 1.0\n[[events]]\nt = 0.5\npointer = [1, 2]\n', ["events[0].pointer", "3"]),
    ('name = "x"\nduration = "long"\n', ["duration"]),
    ('name = "x"\nduration = 1.0\n[[events]]\nt = 0.5\nmarker = "a"\n[[events]]\nt = 0.1\nmarker = "b"\n',
     ["events[1].t", "sorted"]),
    ('name = "x"\nduration = 1.0\n[[events]]\nt = 0.2\ngrab = "redapple"\n', ["grab", "redapple", "m from the hand"]),
    ("this is not toml", ["not valid TOML"]),
    ('name = "x"\nduration = 1.0\n[[objects]]\nlabel = "banana"\nposition = [0.4, 0, -0.26]\n',
     ["objects[0].label", "banana", "redapple"]),
    ('name = "x"\nduration = 1.0\n[set]\n"mind.t_lok" = 0.1\n', ["mind.t_lok", "unknown key"]),
    ('name = "x"\nduration = 1.0\n[[events]]\nt = 0.5\nset = { "vision.fov_deg" = 500.0 }\n',
     ["events[0].set", "vision.fov_deg", "360"]),
])
def test_bad_scenarios_exit_2_naming_the_problem(tmp_path: Path, text: str, words: list[str]) -> None:
    scenario = tmp_path / "bad_scenario.toml"
    scenario.write_text(text)
    trace = tmp_path / "t.jsonl"
    result = vcreature("scenario", str(scenario), "--trace", str(trace))
    assert result.returncode == 2, result.stderr
    assert "bad_scenario.toml" in result.stderr
    for word in words:
        assert word in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_scenario_file_exits_2(tmp_path: Path) -> None:
    result = vcreature("scenario", str(tmp_path / "nope.toml"), "--trace", str(tmp_path / "t.jsonl"))
    assert result.returncode == 2 and "no such file" in result.stderr
