"""Property-based: no generated scenario or protocol file, however wrong, ends in a traceback or
a hang.  Each is loaded, checked and (when accepted) played for a few ticks; the only ways out
are a clean run or the one-line errors (SettingsError, ScenarioError) the CLI turns into exit 2."""

from __future__ import annotations

import math
import tempfile
import time
from itertools import islice
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.headless import configure, play
from app.scenario import ScenarioError, load_scenario
from app.settings import SettingsError
from app.study.protocol import load_protocol

#: Any one file must load and check within this (a hang would be minutes).
WITHIN_S = 20.0


def toml_value(value: Any) -> str:
    """A Python value as a TOML value (inline tables and arrays; nan and inf as TOML spells them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{ " + ", ".join(f'"{k}" = {toml_value(v)}' for k, v in value.items()) + " }"


def toml_file(top: dict[str, Any], arrays: dict[str, list[dict[str, Any]]]) -> str:
    lines = [f'"{k}" = {toml_value(v)}' for k, v in top.items()]
    for name, tables in arrays.items():
        for table in tables:
            lines.append(f"[[{name}]]")
            lines += [f'"{k}" = {toml_value(v)}' for k, v in table.items()]
    return "\n".join(lines) + "\n"


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1.0, 1.0),
    st.sampled_from([0.0, 1e-9, 1e-6, 0.001, 0.02, 0.5, 3.0, 86400.0, 1e7, 1e308, -1e308, -0.3]),
    st.integers(-(2**65), 2**65),
)
small_numbers = st.one_of(st.floats(-1.0, 1.0), st.sampled_from([0.0, 0.4, -0.26, 0.15, 1e308, float("nan")]))
anything = st.one_of(numbers, st.text(max_size=5), st.booleans(), st.lists(small_numbers, max_size=4))
vector = st.one_of(st.lists(small_numbers, min_size=3, max_size=3), st.lists(numbers, max_size=4), anything)
labels = st.sampled_from(["redapple", "greenapple", "pointer", "table", "banana"])
names = st.one_of(st.none(), st.sampled_from(["a", "b", "pointer", "table", "redapple", "", "redapple-2"]))
keys = st.sampled_from(["attention.k_T", "attention.top_down.redapple", "mind.t_look", "vision.fov_deg",
                        "physics.control_steps", "pointer.radius", "scene.table_top", "seed", "bogus.key",
                        "actuation.max_torque", "gaze"])
set_tables = st.dictionaries(keys, anything, max_size=3)


@st.composite
def objects(draw: st.DrawFn) -> dict[str, Any]:
    obj: dict[str, Any] = {"label": draw(labels), "position": draw(vector)}
    name = draw(names)
    if name is not None:
        obj["name"] = name
    if draw(st.booleans()):
        obj["velocity"] = draw(vector)
    return obj


@st.composite
def events(draw: st.DrawFn) -> dict[str, Any]:
    event: dict[str, Any] = {"t": draw(st.floats(0.0, 0.02) if draw(st.integers(0, 3)) else numbers)}
    action = draw(st.sampled_from(["pointer", "spawn", "grab", "remove", "release", "marker", "set", "shake",
                                   "two", "none"]))
    if action == "pointer":
        event["pointer"] = draw(vector)
    elif action == "spawn":
        event["spawn"] = draw(objects())
    elif action in ("grab", "remove"):
        event[action] = draw(st.one_of(labels, names.filter(lambda n: n is not None)))
    elif action == "release":
        event["release"] = draw(st.one_of(st.just(True), anything))
    elif action == "marker":
        event["marker"] = draw(st.one_of(st.text(max_size=8), anything))
    elif action == "set":
        event["set"] = draw(set_tables)
    elif action == "shake":
        event["shake"] = {"amplitude": draw(numbers), "frequency": draw(numbers), "duration": draw(numbers),
                          "axis": draw(vector)}
    elif action == "two":
        event["marker"], event["release"] = "x", True
    return event


@st.composite
def scenario_files(draw: st.DrawFn) -> str:
    mostly_valid = draw(st.integers(0, 3)) > 0  # most files get a plausible head, so the rest is reached
    top: dict[str, Any] = {"name": "gen" if mostly_valid else draw(anything),
                           "duration": draw(st.sampled_from([0.02, 0.06, 0.1]) if mostly_valid else numbers)}
    if draw(st.booleans()):
        top["seed"] = draw(st.one_of(st.integers(-(2**64), 2**65), anything))
    if draw(st.booleans()):
        top["set"] = draw(set_tables)
    arrays = {"events": sorted(draw(st.lists(events(), max_size=5)),
                               key=lambda e: e["t"] if isinstance(e["t"], (int, float)) and e["t"] == e["t"] else 0)}
    if draw(st.booleans()):
        arrays["objects"] = draw(st.lists(objects(), max_size=4))
    return toml_file(top, arrays)


@st.composite
def ramps(draw: st.DrawFn) -> dict[str, Any]:
    ramp = {"key": draw(keys), "start": draw(numbers), "step": draw(numbers), "every": draw(numbers)}
    for optional in ("begin", "count"):
        if draw(st.booleans()):
            ramp[optional] = draw(numbers)
    return ramp


@st.composite
def protocol_files(draw: st.DrawFn) -> str:
    plausible = st.sampled_from([1.0, 60.0, 600.0])
    top: dict[str, Any] = {"name": "gen", "duration": draw(plausible if draw(st.integers(0, 3)) else numbers)}
    profile = draw(st.sampled_from([None, "paper", "default", "nonexistent", "../x.toml"]))
    if profile is not None:
        top["profile"] = profile
    if draw(st.booleans()):
        top["counterbalance"] = draw(st.sampled_from(["none", "between", "within", "sideways"]))
        top["block"] = draw(numbers)
    if draw(st.booleans()):
        top["ramp"] = draw(st.lists(ramps(), max_size=2))
    schedule = draw(st.lists(st.fixed_dictionaries({"t": numbers, "set": set_tables}), max_size=3))
    conditions = draw(st.lists(st.fixed_dictionaries({"name": st.sampled_from(["A", "B", "C"]), "set": set_tables}),
                               max_size=3))
    return toml_file(top, {"schedule": schedule, "conditions": conditions})


def bounded(run: Any) -> None:
    """Run; only the one-line errors may come out, and within WITHIN_S."""
    start = time.monotonic()
    try:
        run()
    except (SettingsError, ScenarioError):
        pass
    assert time.monotonic() - start < WITHIN_S


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_files())
def test_generated_scenarios_never_crash_or_hang(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "gen.toml"
        path.write_text(text, encoding="utf-8")

        def run() -> None:
            scenario = load_scenario(path)
            config = configure(scenario)
            for _runtime, snapshot in islice(play(scenario, config), 3):
                assert all(math.isfinite(v) for v in snapshot.state.obj_pos.ravel())
        bounded(run)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(protocol_files())
def test_generated_protocols_never_crash_or_hang(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "gen.toml"
        path.write_text(text, encoding="utf-8")

        def run() -> None:
            protocol = load_protocol(path)
            for code in ("P1", "P2", "P3"):
                protocol.steps_for(code)
        bounded(run)
