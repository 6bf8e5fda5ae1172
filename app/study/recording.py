"""Drivers that wrap drivers: the protocol's schedule, the record of inputs, and their replay.

`RecordingDriver` hands its inner driver a `WorldProxy` that forwards every call to the real
world and writes down the input calls (hand target and velocity, a 6-DOF device's turn of the
hand, grab, release with its throw velocity, spawn, remove, the hand put where a press picked,
the hand passing through apples or not) in order, together with the config changes the driver returns.  That record, per
control tick, is all the simulation consumed, so `ReplayDriver` can play it back into a
fresh runtime built from the same config and reproduce the run bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.runtime import Driver
from app.study.protocol import Step
from app.world.scene import World

#: The World calls that are inputs; everything else a driver reads is forwarded untouched.
INPUT_CALLS = ("pointer", "orientation", "grab", "release", "spawn", "remove", "place", "solid")
#: Input calls made every tick while the hand moves: inputs to replay, not events to list.
CONTINUOUS_CALLS = ("pointer", "orientation", "solid")


@dataclass
class TickInput:
    """What one control tick consumed: world calls in order, then the config changes."""

    t: float
    calls: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    changes: dict[str, Any] = field(default_factory=dict)

    def rows(self, tick: int) -> list[tuple[int, int, float, str, str]]:
        """(tick, seq, t, action, args JSON) rows; the changes come last as action `set`."""
        out = [(tick, i, self.t, action, json.dumps(args)) for i, (action, args) in enumerate(self.calls)]
        if self.changes:
            out.append((tick, len(out), self.t, "set", json.dumps(self.changes)))
        return out


class WorldProxy:
    """The world as a driver sees it: input calls are carried out and written down."""

    def __init__(self, world: World) -> None:
        self._world = world
        self.calls: list[tuple[str, dict[str, Any]]] = []
        self._solid: bool | None = None  # the hand's last recorded solidity

    def set_pointer_target(self, position: Sequence[float], velocity: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Move the hand's target (recorded as floats, exactly as the world keeps them)."""
        p, v = [float(x) for x in position], [float(x) for x in velocity]
        self._world.set_pointer_target(p, v)
        self.calls.append(("pointer", {"position": p, "velocity": v}))

    def set_pointer_orientation(self, orientation: Sequence[float] | None) -> None:
        """Turn the hand (a 6-DOF device) or leave it free (None); recorded as floats."""
        q = None if orientation is None else [float(x) for x in orientation]
        self._world.set_pointer_orientation(q)
        self.calls.append(("orientation", {"orientation": q}))

    def grab(self, name: str) -> None:
        """Grasp an object (recorded only when the grasp succeeded)."""
        self._world.grab(name)
        self.calls.append(("grab", {"name": name}))

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Let go of what the hand holds (with a throw velocity, if given)."""
        held = self._world.held
        v = None if velocity is None else [float(x) for x in velocity]
        self._world.release(v)
        self.calls.append(("release", {"held": held, "velocity": v}))

    def place_pointer(self, position: Sequence[float]) -> None:
        """Put the hand somewhere at rest (a press that picked an apple)."""
        p = [float(x) for x in position]
        self._world.place_pointer(p)
        self.calls.append(("place", {"position": p}))

    def set_pointer_solid(self, solid: bool) -> None:
        """Whether the hand bumps into apples (recorded when it changes)."""
        if self._solid != bool(solid):
            self.calls.append(("solid", {"solid": bool(solid)}))
            self._solid = bool(solid)
        self._world.set_pointer_solid(solid)

    def spawn(self, label: str, position: Sequence[float], velocity: Sequence[float] = (0.0, 0.0, 0.0),
              name: str | None = None) -> str:
        """Add an object; the name asked for and the one given are both recorded."""
        p, v = [float(x) for x in position], [float(x) for x in velocity]
        given = self._world.spawn(label, p, v, name)
        self.calls.append(("spawn", {"label": label, "position": p, "velocity": v, "name": name, "given": given}))
        return given

    def remove(self, name: str) -> None:
        """Take an object out of the world."""
        self._world.remove(name)
        self.calls.append(("remove", {"name": name}))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)


def apply_call(world: World, action: str, args: Mapping[str, Any]) -> None:
    """Carry out one recorded input call on a world."""
    if action == "pointer":
        world.set_pointer_target(args["position"], args["velocity"])
    elif action == "orientation":
        world.set_pointer_orientation(args["orientation"])
    elif action == "grab":
        world.grab(args["name"])
    elif action == "release":
        world.release(args.get("velocity"))
    elif action == "place":
        world.place_pointer(args["position"])
    elif action == "solid":
        world.set_pointer_solid(args["solid"])
    elif action == "spawn":
        world.spawn(args["label"], args["position"], args["velocity"], args["name"])
    elif action == "remove":
        world.remove(args["name"])
    else:
        raise ValueError(f"unknown recorded input {action!r}")


class RecordingDriver:
    """Runs an inner driver through a `WorldProxy` and keeps what it did this tick in `last`."""

    def __init__(self, inner: Driver) -> None:
        self.inner = inner
        self.last: TickInput | None = None
        self._proxy: WorldProxy | None = None

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> dict[str, Any]:
        """Call the inner driver on the proxy; record its calls and changes."""
        if self._proxy is None or self._proxy._world is not world:
            self._proxy = WorldProxy(world)
        self._proxy.calls = []
        changes = dict(self.inner.before_tick(t, self._proxy, rng))  # type: ignore[arg-type]
        self.last = TickInput(t, self._proxy.calls, changes)
        return changes


class ScheduledDriver:
    """An inner driver plus the protocol's schedule: due steps' changes, then the driver's own."""

    def __init__(self, inner: Driver, steps: Sequence[Step]) -> None:
        self.inner = inner
        self.pending = list(steps)
        self.fired: list[Step] = []

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> dict[str, Any]:
        """Fire every step due at t (kept in `fired` until the next tick) and run the driver."""
        self.fired = []
        changes: dict[str, Any] = {}
        while self.pending and self.pending[0].t <= t + 1e-9:
            step = self.pending.pop(0)
            changes.update(step.changes)
            self.fired.append(step)
        changes.update(self.inner.before_tick(t, world, rng))
        return changes


class ReplayError(Exception):
    """A recording cannot be played back (its inputs do not fit the run)."""


class ReplayDriver:
    """Plays recorded inputs back: tick k gets exactly the calls and changes tick k consumed."""

    def __init__(self, inputs: Mapping[int, TickInput]) -> None:
        self.inputs = inputs
        self.tick = 0

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> dict[str, Any]:
        """Apply this tick's recorded calls; return its recorded changes."""
        self.tick += 1
        record = self.inputs.get(self.tick)
        if record is None:
            return {}
        if abs(record.t - t) > 1e-9:
            raise ReplayError(f"tick {self.tick}: recorded at t={record.t}, replayed at t={t}")
        for action, args in record.calls:
            apply_call(world, action, args)
        return dict(record.changes)
