"""Scenario files: scripted input for headless runs, tests and demos.

A scenario names a duration, optional profile, seed, `[set]` overrides and `[[objects]]`,
and a list of `[[events]]` sorted by time, each with one action (pointer keyframe, shake,
grab, release, spawn, remove, set, marker).  `load_scenario` validates everything and
raises `SettingsError` naming the file and the key; `ScenarioDriver` plays it into the world.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from app.bounds import MAX_DURATION, MAX_SEED, WORLD_RADIUS
from app.config import ObjectSpec
from app.rotations import norm
from app.settings import SettingsError, build, flatten_dotted, read_toml, rule
from app.world.scene import GrabError, SpawnError, World

ACTIONS = ("pointer", "shake", "grab", "release", "spawn", "remove", "set", "marker", "impulse")


@dataclass(frozen=True)
class Shake:
    """A sinusoid of the hand's target around its current keyframe position."""

    amplitude: float = field(metadata=rule(0.0, 1.0))
    frequency: float = field(metadata=rule(0.0, 50.0))
    duration: float = field(metadata=rule(0.0, MAX_DURATION))
    axis: tuple[float, ...] = field(default=(0.0, 1.0, 0.0), metadata=rule(-1.0, 1.0, length=3))


@dataclass(frozen=True)
class Impulse:
    """An object struck: its velocity (m/s) and spin (rad/s) set at once."""

    name: str
    velocity: tuple[float, ...] = field(metadata=rule(-50.0, 50.0, length=3))
    angular: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(-200.0, 200.0, length=3))


@dataclass(frozen=True)
class Event:
    """One timed action; exactly one of the action fields is set."""

    t: float = field(metadata=rule(0.0, MAX_DURATION))
    pointer: tuple[float, ...] | None = field(default=None, metadata=rule(-WORLD_RADIUS, WORLD_RADIUS, length=3))
    shake: Shake | None = None
    grab: str | None = None
    release: bool | None = None
    spawn: ObjectSpec | None = None
    remove: str | None = None
    set: Mapping[str, Any] | None = None
    marker: str | None = None
    impulse: Impulse | None = None

    @property
    def action(self) -> str:
        """The name of the action this event carries."""
        return next(a for a in ACTIONS if getattr(self, a) is not None)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file."""

    name: str
    duration: float = field(metadata=rule(0.0, MAX_DURATION, low_open=True))
    profile: str | None = None
    seed: int | None = field(default=None, metadata=rule(0, MAX_SEED))
    set: Mapping[str, Any] = field(default_factory=dict)
    objects: tuple[ObjectSpec, ...] | None = None
    events: tuple[Event, ...] = ()
    source: str = ""


def load_scenario(path: Path) -> Scenario:
    """Read and validate a scenario file."""
    source = str(path)
    data = read_toml(path)
    events = data.get("events", [])
    if not isinstance(events, list):
        raise SettingsError(source, "events", "expected an array of tables [[events]]")
    built = []
    for i, raw in enumerate(events):
        key = f"events[{i}]"
        if not isinstance(raw, Mapping):
            raise SettingsError(source, key, "expected a table")
        actions = [a for a in ACTIONS if a in raw]
        if len(actions) != 1:
            raise SettingsError(source, key, f"needs exactly one action of {', '.join(ACTIONS)}; "
                                f"got {', '.join(actions) or 'none'}")
        raw = dict(raw)
        if "set" in raw and not isinstance(raw["set"], Mapping):
            raise SettingsError(source, f"{key}.set", "expected a table of dotted keys")
        if "set" in raw:
            raw["set"] = flatten_dotted(raw["set"])
        if raw.get("release") is False:
            raise SettingsError(source, f"{key}.release", "expected true")
        event = build(Event, raw, source, key)
        if event.shake is not None and not any(event.shake.axis):
            raise SettingsError(source, f"{key}.shake.axis", "expected a direction, not [0, 0, 0]")
        if built and event.t < built[-1].t:
            raise SettingsError(source, f"{key}.t", f"events must be sorted by t; {event.t} < {built[-1].t}")
        built.append(event)
    objects = data.get("objects")
    if objects is not None and not isinstance(objects, list):
        raise SettingsError(source, "objects", "expected an array of tables [[objects]]")
    overrides = data.get("set", {})
    if not isinstance(overrides, Mapping):
        raise SettingsError(source, "set", "expected a table of dotted keys")
    rest = {k: v for k, v in data.items() if k not in ("events", "objects", "set")}
    scenario = build(Scenario, {**rest, "source": source}, source)
    built_objects = None
    if objects is not None:
        built_objects = tuple(build(ObjectSpec, o, source, f"objects[{i}]") for i, o in enumerate(objects))
    for i, event in enumerate(built):
        if event.t > scenario.duration:
            raise SettingsError(source, f"events[{i}].t", f"{event.t} is after the end (duration "
                                f"{scenario.duration}); events must lie within the run")
    return replace(scenario, events=tuple(built), objects=built_objects, set=flatten_dotted(overrides))


class ScenarioError(Exception):
    """A scenario event could not be carried out (names the event)."""


class ScenarioDriver:
    """Plays a scenario's events into the world, one control tick at a time."""

    def __init__(self, scenario: Scenario, start: tuple[float, ...]) -> None:
        self.scenario = scenario
        self.pending = list(scenario.events)
        first = next((e for e in self.pending if e.pointer is not None), None)
        here = np.asarray(first.pointer if first is not None and first.t == 0.0 else start, dtype=float)
        self.keys: list[tuple[float, np.ndarray]] = [(0.0, here)]
        self.keys += [(e.t, np.asarray(e.pointer, dtype=float)) for e in scenario.events
                      if e.pointer is not None and e.t > 0.0]
        self.shakes = [(e.t, e.shake) for e in scenario.events if e.shake is not None]
        self.markers: list[tuple[float, str]] = []
        self.markers_now: tuple[str, ...] = ()  # the markers of the latest tick

    def base(self, t: float) -> np.ndarray:
        """The keyframed target at t (linear between keyframes, held after the last)."""
        keys = self.keys
        for (t0, p0), (t1, p1) in zip(keys, keys[1:], strict=False):
            if t0 <= t < t1:
                return p0 + (p1 - p0) * (t - t0) / (t1 - t0)
        last = [p for tk, p in keys if tk <= t]
        return last[-1] if last else keys[0][1]

    def target(self, t: float) -> np.ndarray:
        """The hand's target at t: keyframes plus any active shakes."""
        p = self.base(t).copy()
        for t0, shake in self.shakes:
            if t0 <= t < t0 + shake.duration:
                axis = np.asarray(shake.axis, dtype=float)
                axis /= max(float(norm(axis)), 1e-9)
                p += axis * shake.amplitude * math.sin(2 * math.pi * shake.frequency * (t - t0))
        return p

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> dict[str, Any]:
        """Apply due events, set the hand's target (and its velocity) for the coming tick, and
        return the config keys that events set now."""
        changes: dict[str, Any] = {}
        fired = len(self.markers)
        while self.pending and self.pending[0].t <= t + 1e-9:
            event = self.pending.pop(0)
            if event.set is not None:
                changes.update(event.set)
            self._apply(event, world)
        self.markers_now = tuple(text for _, text in self.markers[fired:])
        dt = world.config.physics.control_dt
        now, ahead = self.target(t), self.target(t + dt)
        world.set_pointer_target(ahead, (ahead - now) / dt)
        return changes

    def _apply(self, event: Event, world: World) -> None:
        where = f"{self.scenario.source}: event at t={event.t} ({event.action})"
        try:
            if event.grab is not None:
                world.grab(event.grab)
            elif event.release:
                world.release()
            elif event.spawn is not None:
                s = event.spawn
                world.spawn(s.label, s.position, s.velocity, s.name)
            elif event.remove is not None:
                world.remove(event.remove)
            elif event.marker is not None:
                self.markers.append((event.t, event.marker))
            elif event.impulse is not None:
                world.strike(event.impulse.name, event.impulse.velocity, event.impulse.angular)
        except (GrabError, SpawnError, KeyError) as error:
            raise ScenarioError(f"{where}: {error.args[0] if error.args else error}") from None
