"""The registry of senses: a sense defined here, in the test, and registered with one line reaches
attention (the creature attends to what it smells), the trace and the session log, with no other
module edited; and the paper's two senses are what the registry holds by default."""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.config import AttentionConfig, Config, ObjectSpec, load_config
from app.rounding import rounded
from app.runtime import Runtime
from app.senses.items import Episode, Sense, SensedItems
from app.senses.registry import register, senses, unregister
from app.trace import trace_line
from app.world.body import Creature
from app.world.state import WorldState

#: How far the creature smells an apple (m), and how strongly a smell under its nose pulls: more
#: than anything seen or wanted on the table, so what it smells wins its attention.
SMELL_RANGE = 1.5
SMELL_PULL = 5.0


@dataclass(frozen=True)
class SmellPercept:
    """The apples within SMELL_RANGE of the head: names, labels (K,); pos (K, 3); strength (K,)
    in (0, 1], 1 at the nose."""

    names: tuple[str, ...]
    labels: tuple[str, ...]
    pos: np.ndarray
    strength: np.ndarray

    def items(self, config: AttentionConfig) -> SensedItems:
        return SensedItems.of("smell", self.names, self.labels, SMELL_PULL * self.strength, self.pos)

    def logged(self) -> dict[str, Any]:
        return {"smells": [{"name": n, "strength": rounded(s)} for n, s in zip(self.names, self.strength, strict=True)]}


class Nose:
    """Smells every apple near the head, seen or not."""

    def __init__(self, creature: Creature) -> None:
        self.head = creature.part_link["head"] + 1

    def sense(self, state: WorldState) -> SmellPercept:
        distance = np.linalg.norm(state.obj_pos - state.link_com[self.head], axis=1)
        rows = [i for i, label in enumerate(state.labels) if label.endswith("apple") and distance[i] < SMELL_RANGE]
        return SmellPercept(tuple(state.names[i] for i in rows), tuple(state.labels[i] for i in rows),
                            state.obj_pos[rows].reshape(-1, 3), 1.0 - distance[rows] / SMELL_RANGE)

    def reconfigure(self, config: Config) -> None:
        pass


def smell_episodes(line: Mapping[str, Any]) -> dict[tuple, Episode]:
    return {(s["name"],): (s["name"], {"strength": s["strength"]}, {}) for s in line["smells"]}


SMELL = Sense("smell", lambda creature, config, sight: Nose(creature), episodes=smell_episodes)


@pytest.fixture
def smell() -> Iterator[Sense]:
    """The sense registered for one test (the one line a new sense adds to the registry)."""
    register(SMELL)
    yield SMELL
    unregister(SMELL.kind)


def test_the_registry_holds_vision_then_touch() -> None:
    assert [s.kind for s in senses()] == ["visual", "touch"]
    with pytest.raises(ValueError, match="registered already"):
        register(senses()[0])
    with pytest.raises(ValueError, match="remembered items"):
        register(Sense("memory", SMELL.sensor))


#: An apple behind the creature's head, out of view: only smell can tell it is there.
BEHIND = ObjectSpec("greenapple", (-0.35, 0.0, 0.12), name="behind")


@pytest.mark.parametrize("profile", ["paper", "default"])  # Eq. 4 alone; and with memory and habituation
def test_a_registered_sense_reaches_attention_and_the_trace(smell: Sense, profile: str) -> None:
    config = load_config(profile)
    runtime = Runtime(config, (*config.scene.objects, BEHIND))
    try:
        lines = [trace_line(runtime.tick(), runtime.world.creature) for _ in range(15)]
        thought = runtime.snapshot.thought
    finally:
        runtime.close()
    assert "smell" in thought.percepts and thought.visual.names  # it sees and smells
    last = lines[-1]
    smelled = {s["name"] for s in last["smells"]}
    assert "behind" in smelled and "behind" not in thought.visual.names  # smelled, never seen
    items = {(i["name"], i["kind"]) for i in last["items"]}
    assert ("behind", "smell") in items and ("behind", "visual") not in items
    assert "visible" not in next(i for i in last["items"] if i["kind"] == "smell")  # smell is not partial
    # a smell pulls harder than anything seen on the table: the creature attends to what it smells
    assert all(line["focus_kind"] == "smell" for line in lines[1:])
    focus = next(i for i in last["items"] if i["name"] == last["focus"] and i["kind"] == "smell")
    assert focus["a_bot"] + focus["a_top"] == pytest.approx(max(i["a_bot"] + i["a_top"] for i in last["items"]),
                                                            abs=1e-4)
    assert thought.decision.target is not None  # and it looks where it smells it
    assert np.allclose(thought.decision.target, last["objects"][last["focus"]], atol=1e-4)
    assert "look" in thought.decision.rules


def test_without_the_sense_the_apple_behind_is_nothing() -> None:
    config = load_config("default")
    runtime = Runtime(config, (*config.scene.objects, BEHIND))
    try:
        lines = [trace_line(runtime.tick(), runtime.world.creature) for _ in range(10)]
    finally:
        runtime.close()
    assert "smells" not in lines[-1]
    assert not any(i["name"] == "behind" for line in lines for i in line["items"])


PROTOCOL = """name = "smell"
description = "one second beside an apple that goes away"
profile = "paper"
duration = 1.0
seed = 3
"""
INPUT = """name = "an apple behind, then gone"
duration = 1.0
[[events]]
t = 0.0
spawn = { label = "greenapple", position = [-0.35, 0.0, 0.12], name = "behind" }
[[events]]
t = 0.5
remove = "behind"
"""


def test_a_registered_sense_reaches_the_session_log(smell: Sense, tmp_path: Path) -> None:
    from app.study.session import HOLD_TICKS, run_session

    (tmp_path / "p.toml").write_text(PROTOCOL, encoding="utf-8")
    (tmp_path / "in.toml").write_text(INPUT, encoding="utf-8")
    session = run_session("P07", tmp_path / "p.toml", tmp_path / "sessions", tmp_path / "in.toml")
    db = sqlite3.connect(session / "session.sqlite")
    try:
        events = db.execute("SELECT tick, kind, subject, detail FROM events WHERE subject = 'behind' "
                            "AND kind LIKE 'smell_%' ORDER BY id").fetchall()
        traces = [json.loads(t) for (t,) in db.execute("SELECT trace FROM ticks ORDER BY tick")]
        focus = db.execute("SELECT focus_kind FROM ticks WHERE focus = 'behind'").fetchall()
        items = db.execute("SELECT DISTINCT kind FROM tick_items WHERE name = 'behind'").fetchall()
    finally:
        db.close()
    (on_tick, on, _, detail), (off_tick, off, _, _) = events
    assert (on, off) == ("smell_on", "smell_off")
    assert json.loads(detail)["strength"] > 0.5
    gone = next(line for line in traces if not any(s["name"] == "behind" for s in line["smells"]))
    removed_tick = traces.index(gone) + 1  # ticks count from 1
    assert on_tick <= 2 and off_tick == removed_tick + HOLD_TICKS - 1
    assert items == [("smell",)]  # in the log's attention items, as smelled only
    assert {k for (k,) in focus} <= {"smell"}
