"""Headless re-simulation of a recorded session from its manifest and its logged inputs.

The runtime is rebuilt from the manifest's resolved config, objects and hand start, and a
`ReplayDriver` feeds it each tick's recorded inputs.  The simulation is deterministic, so
every tick's trace line and raw-state digest must equal the logged ones; `check` reports
the first tick where they do not.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.arithmetic import ENV, numpy_kernels
from app.config import ObjectSpec, config_from_dict
from app.runtime import Runtime, Snapshot
from app.settings import build
from app.study.recording import ReplayDriver, TickInput
from app.study.session import LINE_ENCODER, Setup, build_runtime, config_hash, state_digest
from app.study.store import SessionError, database_path, open_session, read_manifest
from app.trace import trace_line


def load_setup(manifest: dict[str, Any], source: str) -> Setup:
    """The runtime's setup from a manifest; SessionError if the config no longer validates."""
    from app.settings import SettingsError

    if config_hash(manifest["config"]) != manifest.get("config_sha256"):
        raise SessionError(f"{source}: the manifest's config does not match its sha256")
    try:
        config = config_from_dict(manifest["config"], f"{source} manifest")
        objects = manifest.get("objects")
        built = None if objects is None else tuple(build(ObjectSpec, o, source, f"objects[{i}]")
                                                   for i, o in enumerate(objects))
        start = manifest.get("start_pointer")
        start_pointer = None if start is None else tuple(float(v) for v in start)
    except SettingsError as error:
        raise SessionError(f"{source}: the recorded config is not valid in this version ({error})") from None
    except (TypeError, ValueError, AttributeError) as error:
        raise SessionError(f"{source}: table manifest: objects or start_pointer is damaged ({error})") from None
    return Setup(config, built, start_pointer)


def load_inputs(conn: sqlite3.Connection, source: str = "session") -> dict[int, TickInput]:
    """Every tick's recorded inputs, by tick; a damaged row is a SessionError naming it (a replay
    without one of its inputs would not be the session)."""
    inputs: dict[int, TickInput] = {}
    for tick, seq, t, action, args in conn.execute("SELECT tick, seq, t, action, args FROM inputs "
                                                   "ORDER BY tick, seq"):
        try:
            value = json.loads(args)
        except (TypeError, ValueError):
            raise SessionError(f"{source}: table inputs, row tick {tick}, seq {seq}: args is not valid JSON; the "
                               "session cannot be replayed (export still gives every intact row)") from None
        record = inputs.setdefault(tick, TickInput(t))
        if action == "set":
            record.changes.update(value)
        else:
            record.calls.append((action, value))
    return inputs


@dataclass
class Replay:
    """A session opened for re-simulation."""

    path: Path
    manifest: dict[str, Any]
    setup: Setup
    inputs: dict[int, TickInput]
    ticks: int

    @classmethod
    def open(cls, session: str | Path) -> Replay:
        """Read a session's manifest and inputs (SessionError for a path that is not a session)."""
        conn = open_session(session)
        source = str(database_path(session))
        try:
            manifest = read_manifest(conn, source)
            if "config" not in manifest:
                raise SessionError(f"{source}: table manifest has no key 'config'; the session cannot be replayed")
            inputs = load_inputs(conn, source)
            ticks = conn.execute("SELECT COALESCE(MAX(tick), 0) FROM ticks").fetchone()[0]
        finally:
            conn.close()
        return cls(Path(session), manifest, load_setup(manifest, str(session)), inputs, int(ticks))

    def run(self, upto: int | None = None, start: bool = False) -> Iterator[tuple[int, Runtime, Snapshot]]:
        """Yield (tick, runtime, snapshot) after each re-simulated tick, to `upto` (default: all
        logged); with `start`, first (0, runtime, the snapshot before the first tick)."""
        runtime = build_runtime(self.setup, ReplayDriver(self.inputs))
        try:
            if start:
                yield 0, runtime, runtime.snapshot
            for k in range(1, (self.ticks if upto is None else upto) + 1):
                yield k, runtime, runtime.tick()
        finally:
            runtime.close()


@dataclass(frozen=True)
class Mismatch:
    """The first tick whose re-simulation differs from the log."""

    tick: int
    what: str
    logged: Any
    replayed: Any


def check(session: str | Path, progress: Callable[[int, int], None] | None = None) -> tuple[int, Mismatch | None]:
    """Re-simulate and compare every tick's trace line and digest with the log; (ticks, first mismatch)."""
    replay = Replay.open(session)
    conn = open_session(session)
    try:
        logged = conn.execute("SELECT tick, trace, digest FROM ticks ORDER BY tick")
        n = 0
        for (k, runtime, snapshot), row in zip(replay.run(), logged, strict=False):
            n = k
            if row[0] != k:
                return n, Mismatch(k, "tick number", row[0], k)
            line = LINE_ENCODER.encode(trace_line(snapshot, runtime.world.creature))
            if line != row[1]:
                try:
                    logged_line = json.loads(row[1])
                except (TypeError, ValueError):
                    return n, Mismatch(k, "the logged trace is not valid JSON (a damaged row)", row[1], line)
                return n, Mismatch(k, first_difference(logged_line, json.loads(line)), row[1], line)
            digest = state_digest(snapshot)
            if digest != row[2]:
                return n, Mismatch(k, "raw state digest", row[2], digest)
            if progress is not None:
                progress(k, replay.ticks)
        return n, None
    finally:
        conn.close()


def other_arithmetic(manifest: dict[str, Any]) -> str | None:
    """Why a replay may part from its log on this machine: the session was recorded where numpy
    computed with other kernels (app/arithmetic.py), or None when they are the same or unknown."""
    recorded = manifest.get("numpy_kernels")
    here = numpy_kernels()
    if not isinstance(recorded, dict) or recorded == here:
        return None
    return (f"the session was recorded where numpy computed with {_kernels(recorded)}, and here it computes "
            f"with {_kernels(here)}: their last bits differ, so the runs part (replay it where numpy "
            f"computes as it did there; {ENV} picks numpy's kernels)")


def _kernels(entry: dict[str, Any]) -> str:
    """numpy's kernels as a manifest entry names them, in words."""
    dispatched = entry.get("dispatched") or []
    return (f"{entry.get('machine', '?')} baseline {'+'.join(entry.get('baseline') or []) or '?'}"
            + (f" and {' '.join(dispatched)}" if dispatched else " only"))


def first_difference(a: Any, b: Any, where: str = "") -> str:
    """The dotted path of the first place two JSON values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            if a.get(key) != b.get(key):
                return first_difference(a.get(key), b.get(key), f"{where}.{key}" if where else key)
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x != y:
                return first_difference(x, y, f"{where}[{i}]")
    return where or "value"
