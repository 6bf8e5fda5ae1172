"""The hosts of the simulation: each sim offers the capabilities the window asks for by type, and
no others; the messages are frozen values; a child that cannot build its runtime says why."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import pytest

from app.config import load_config
from app.host import messages
from app.host.child import Child, StartError
from app.host.local import LocalSim, LocalStudySim, PlaybackSim
from app.host.modes import ExhibitMode
from app.host.protocol import KioskHost, Replaying, Resettable, Sim, Studied, Tunable
from app.host.serve import serve
from app.host.start import local_sim
from app.study.live import StudySpec

PROTOCOL = """
name = "host test"
duration = 1.0
profile = "default"
seed = 3
"""


def capabilities(sim: object) -> set[str]:
    """The names of the protocols `sim` satisfies."""
    return {p.__name__ for p in (Sim, Tunable, Resettable, Studied, KioskHost, Replaying) if isinstance(sim, p)}


def test_each_sim_offers_its_own_capabilities(tmp_path: Path) -> None:
    """The exhibit tunes and resets; a study tunes (as logged inputs) but never resets; a playback
    neither; none is a kiosk or a replay, and R on the exhibit puts the scene back."""
    (tmp_path / "p.toml").write_text(PROTOCOL, encoding="utf-8")
    exhibit = local_sim(load_config())
    study = local_sim(load_config(), study=StudySpec("H01", str(tmp_path / "p.toml"), str(tmp_path / "s")))
    playback = PlaybackSim(exhibit.config, None, exhibit.snapshot)
    try:
        assert isinstance(exhibit, LocalSim) and isinstance(study, LocalStudySim)
        assert capabilities(exhibit) == {"Sim", "Tunable", "Resettable"}
        assert capabilities(study) == {"Sim", "Tunable", "Studied"}
        assert capabilities(playback) == {"Sim"}
        exhibit.reconfigure({"mind.t_look": 0.09}, "test")
        assert exhibit.config.mind.t_look == 0.09
        exhibit.step()
        assert exhibit.snapshot.state.t == pytest.approx(exhibit.config.physics.control_dt)
    finally:
        playback.close()
        study.close()
        exhibit.close()
    assert study.study.status().state == "stopped"  # closing the sim ended its session


def test_messages_are_frozen_and_travel_whole() -> None:
    """Every message is a frozen dataclass that pickles to an equal value (what the pipe does)."""
    samples = [messages.HandTarget((0.4, 0.1, -0.1)), messages.Grab("redapple", (0.4, 0.0, 0.0)),
               messages.Tune({"mind.t_look": 0.1}, "overlay"), messages.EndStudy("window closed"),
               messages.Failed("SettingsError: bad"), messages.ReplayDone(5)]
    for message in samples:
        assert dataclasses.is_dataclass(message) and type(message).__dataclass_params__.frozen
        assert pickle.loads(pickle.dumps(message)) == message
    with pytest.raises(dataclasses.FrozenInstanceError):
        samples[0].target = (0.0, 0.0, 0.0)  # type: ignore[misc]


def test_a_child_that_cannot_build_says_why() -> None:
    """A physics child given a profile that does not exist answers with the error, which the
    window's side raises as a StartError naming it; the child is stopped."""
    child = Child(serve, (ExhibitMode, "no-such-profile"), "physics")
    with pytest.raises(StartError, match="no-such-profile"):
        child.first()
    assert not child.proc.is_alive() and child.conn.closed
