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


def test_exhibit_child_publishes_every_tick_while_it_catches_up() -> None:
    """The exhibit's host process runs one control tick a round and sends that tick's snapshot at
    once, so a window's hand target is taken between ticks, even when 0.1 s are owed in one go
    (a slow round); the ticks run are the same as running the whole debt at once."""
    mode = ExhibitMode(None)
    try:
        control_dt = mode.runtime.clock.control_dt
        out = mode.run(5 * control_dt + 1e-6)
        sent = [m for m in out if isinstance(m, messages.Snap)]
        assert [m.ticks for m in sent] == [1]
        assert mode.pause() == 0.0  # more ticks are owed: the next round starts at once
        target = (0.5, 0.1, -0.1)
        assert mode.handle(messages.HandTarget(target)) == []
        assert tuple(mode.mouse.target) == pytest.approx(target)
        ticks = 1
        while mode.pause() == 0.0:
            ticks += sum(m.ticks for m in mode.run(0.0) if isinstance(m, messages.Snap))
        assert ticks == 5
        assert 0.0 < mode.pause() <= control_dt  # then it sleeps until the next tick is due
        assert mode.runtime.snapshot.state.t == pytest.approx(5 * control_dt)
    finally:
        mode.close()
