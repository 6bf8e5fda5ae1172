"""A study session: a participant code, a manifest, and every tick written to the session database.

`StudySession.start` checks the code, builds the manifest (protocol, the full resolved
config and its sha256, app version, seed, device, profile, wall and monotonic start times)
and opens the writer thread.  `wrap(driver)` puts the protocol's schedule and the input
record around any driver; `log(snapshot, creature)` is called after every control tick
with the runtime's snapshot and writes the attention state, the inputs that tick consumed
and the events they make (focus changes, rule onsets, grabs, schedule steps, markers, and
the onsets and ends each registered sense counts: touches).  `run_session` drives a whole
session from a scenario file's inputs (through `app.headless.run_headless`).
"""

from __future__ import annotations

import hashlib
import json
import platform
import shutil
import signal
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import app
from app.arithmetic import numpy_kernels
from app.config import Config, ObjectSpec
from app.headless import for_ticks, resolve_config, run_headless
from app.runtime import Driver, NoInput, Runtime, Snapshot
from app.scenario import Scenario, ScenarioDriver, load_scenario
from app.senses.items import Sense
from app.senses.registry import senses
from app.settings import SettingsError, to_plain
from app.study.protocol import Protocol, Step, check_code, load_protocol
from app.study.recording import CONTINUOUS_CALLS, RecordingDriver, ScheduledDriver, TickInput
from app.study.store import (
    DB_NAME,
    INSERT_EVENT,
    INSERT_INPUT,
    INSERT_MANIFEST,
    INSERT_TICK,
    SCHEMA_VERSION,
    SessionError,
    Writer,
    create_database,
    find_sessions,
    wall_now,
)
from app.study.streams import LslStreams, NoStreams, check_lsl
from app.trace import trace_line
from app.world.body import Creature
from app.world.scene import SpawnError

#: Rows go to the writer thread in batches: every FLUSH_TICKS ticks or FLUSH_EVERY seconds, whichever
#: comes first, so a crash loses at most ~0.5 s (a batch not yet handed over, one not yet committed).
#: Each batch wakes the writer, which must take the GIL and so stops the simulation's thread for a
#: moment whatever the batch's size: fewer, larger batches disturb a session's ticks less.
FLUSH_TICKS = 25
FLUSH_EVERY = 0.25
#: Ticks a sensed thing (a touch) must be gone before it counts as ended (contacts flicker for a tick or two).
HOLD_TICKS = 5


#: The tick rows' JSON, compact, made once (`json.dumps` makes a new encoder per call when given
#: separators); a number that is not finite is written as JSON's NaN rather than lose the row.
LINE_ENCODER = json.JSONEncoder(separators=(",", ":"))

#: How a session ended, as its end row and `vcreature sessions` say; all but completion are incomplete.
END_COMPLETED = "completed"
END_WINDOW_CLOSED = "window closed"
END_SIGTERM = "terminated (SIGTERM)"
END_SIGINT = "interrupted (SIGINT)"
END_STOPPED = "stopped by the experimenter"


def config_hash(config: Mapping[str, Any]) -> str:
    """sha256 of the config as canonical JSON (sorted keys): equal hashes, equal configs."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def file_hash(path: Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def state_digest(snapshot: Snapshot) -> str:
    """A 64-bit digest of the raw (unrounded) state and attention: equal digests, bit-identical ticks."""
    s, att = snapshot.state, snapshot.thought.attention
    h = hashlib.blake2b(digest_size=8)
    for array in (s.obj_pos, s.obj_vel, s.link_com, s.ball_q, s.hinge_q, s.eye_q, att.a_bot, att.a_top):
        h.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Setup:
    """Everything a session's runtime is built from; the manifest holds it so replay can rebuild it."""

    config: Config
    objects: tuple[ObjectSpec, ...] | None
    start_pointer: tuple[float, ...] | None


def build_runtime(setup: Setup, driver: Driver) -> Runtime:
    """A runtime as a session starts it: the config, the objects, and the hand put at its start."""
    runtime = Runtime(setup.config, setup.objects, driver)
    if setup.start_pointer is not None:
        runtime.world.place_pointer(setup.start_pointer)
    return runtime


class SessionLogger:
    """Turns each tick's snapshot and inputs into rows for the writer, and derives the events."""

    def __init__(self, writer: Writer, streams: NoStreams | LslStreams | None = None) -> None:
        self.writer = writer
        self.streams = streams or NoStreams()
        self.focus: str | None = None
        self.rules: tuple[str, ...] = ()
        self.gaze_mode = "rest"
        #: the senses that log episodes, and what each has ongoing: key -> (last tick sensed, subject, end detail)
        self.episodic = tuple(sense for sense in senses() if sense.episodes is not None)
        self.ongoing: dict[str, dict[tuple, tuple[int, str, Mapping[str, Any]]]] = {s.kind: {} for s in self.episodic}
        self.ticks = 0
        self.last_t = 0.0
        self._ticks: list[tuple] = []
        self._inputs: list[tuple] = []
        self._events: list[tuple] = []
        self._flushed = time.monotonic()

    def event(self, tick: int, t: float, kind: str, subject: str | None, detail: Mapping[str, Any]) -> tuple:
        """One events row (also sent on the session's LSL streams, when it has them)."""
        self.streams.push(kind, subject)
        return (tick, t, time.monotonic(), kind, subject, json.dumps(detail))

    def log(self, tick: int, snapshot: Snapshot, creature: Creature, inputs: TickInput | None,
            fired: list[Step], markers: list[str]) -> None:
        """Queue the tick's state, its inputs and the events they make."""
        line = trace_line(snapshot, creature)
        mono = time.monotonic()
        t = line["t"]
        gaze, pointer = line["gaze"], line["pointer"]
        tick_row = (tick, snapshot.state.t, snapshot.state.step, mono, line["focus"], line["focus_kind"],
                    line["focus_part"], line["a_bot"], line["a_top"], json.dumps(line["rules"]), line["gaze_mode"],
                    line["gaze_error_deg"], gaze[0], gaze[1], gaze[2], pointer[0], pointer[1], pointer[2],
                    line["held"], state_digest(snapshot), LINE_ENCODER.encode(line))
        events = []
        t_in = inputs.t if inputs is not None else t
        for step in fired:
            events.append(self.event(tick, step.t, "schedule", step.label, {"set": dict(step.changes)}))
        if inputs is not None:
            for action, args in inputs.calls:
                if action not in CONTINUOUS_CALLS:
                    subject = args.get("given") or args.get("name") or args.get("held")
                    events.append(self.event(tick, t_in, action, subject, args))
            if inputs.changes:
                events.append(self.event(tick, t_in, "set", None, inputs.changes))
        for text in markers:
            events.append(self.event(tick, t_in, "marker", text, {}))
        for happened in line.get("events", ()):
            detail = {k: v for k, v in happened.items() if k not in ("kind", "subject")}
            events.append(self.event(tick, t, happened["kind"], happened["subject"], detail))
        if line["focus"] != self.focus:
            events.append(self.event(tick, t, "focus", line["focus"], {
                "from": self.focus, "kind": line["focus_kind"], "part": line["focus_part"]}))
            self.focus = line["focus"]
        rules = tuple(line["rules"])
        for name in rules:
            if name not in self.rules:
                events.append(self.event(tick, t, "rule_on", name, {"focus": line["focus"]}))
        for name in self.rules:
            if name not in rules:
                events.append(self.event(tick, t, "rule_off", name, {"focus": line["focus"]}))
        self.rules = rules
        if line["gaze_mode"] == "saccade" and self.gaze_mode != "saccade":
            events.append(self.event(tick, t, "saccade", line["focus"], {}))
        self.gaze_mode = line["gaze_mode"]
        for sense in self.episodic:
            events += self.episode_events(tick, t, sense, line)
        self._ticks.append(tick_row)
        if inputs is not None:
            self._inputs += inputs.rows(tick)
        self._events += events
        self.ticks, self.last_t = tick, snapshot.state.t
        if len(self._ticks) >= FLUSH_TICKS or mono - self._flushed >= FLUSH_EVERY:
            self.flush()

    def episode_events(self, tick: int, t: float, sense: Sense, line: Mapping[str, Any]) -> list[tuple]:
        """A sense's `<kind>_on` rows for what it senses anew in the trace line, and `<kind>_off`
        rows for what it has not sensed for HOLD_TICKS ticks."""
        assert sense.episodes is not None
        kind, ongoing, now = sense.kind, self.ongoing[sense.kind], sense.episodes(line)
        events = []
        for key, (subject, begun, ended) in now.items():
            if key not in ongoing:
                events.append(self.event(tick, t, f"{kind}_on", subject, begun))
            ongoing[key] = (tick, subject, ended)
        for key, (last, subject, ended) in list(ongoing.items()):
            if key not in now and tick - last >= HOLD_TICKS:
                events.append(self.event(tick, t, f"{kind}_off", subject, ended))
                del ongoing[key]
        return events

    def flush(self) -> None:
        """Hand the rows gathered so far to the writer as one batch (committed together)."""
        if self._ticks or self._inputs or self._events:
            self.writer.put([(INSERT_TICK, self._ticks), (INSERT_INPUT, self._inputs), (INSERT_EVENT, self._events)])
        self._ticks, self._inputs, self._events = [], [], []
        self._flushed = time.monotonic()


def default_sessions_dir() -> Path:
    """Where sessions go: $VCREATURE_SESSIONS, else out/sessions under the working folder."""
    import os

    return Path(os.environ.get("VCREATURE_SESSIONS") or Path.cwd() / "out" / "sessions")


def new_session_dir(root: Path, code: str) -> Path:
    """A fresh folder CODE_YYYYmmdd-HHMMSS (a suffix if two start in one second).

    Made with a `mkdir` that fails if the folder exists, so two sessions started at the same
    moment (in two processes) can never share one: the second takes the next suffix."""
    if root.exists() and not root.is_dir():
        raise SessionError(f"{root}: is not a folder; --sessions needs a folder for the session databases")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SessionError(f"{root}: the sessions folder cannot be made ({error.strerror})") from None
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    for n in range(1, 10_000):
        path = root / (f"{code}_{stamp}" if n == 1 else f"{code}_{stamp}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        except OSError as error:
            raise SessionError(f"{root}: a session folder cannot be made here ({error.strerror}); "
                               "--sessions needs a folder you may write") from None
        return path
    raise SessionError(f"{root}: 10000 sessions of {code} in one second; wait a second")


def manifest_path(path: Path) -> str:
    """How a manifest names a file: relative to the config root when it lies inside it
    (`studies/paper.toml`), else by its name only, so no user's folders are recorded (the
    file's text and sha256 are in the manifest too)."""
    from app.config import CONFIG_DIR

    resolved = path.resolve()
    try:
        return resolved.relative_to(CONFIG_DIR).as_posix()
    except ValueError:
        return resolved.name


class StudySession:
    """One participant's session: the manifest, the schedule around the driver, the tick log."""

    def __init__(self, path: Path, manifest: dict[str, Any], steps: tuple[Step, ...], lsl: bool = False) -> None:
        self.path = path
        self.manifest = manifest
        self.steps = steps
        self.writer = Writer(path / DB_NAME)
        self.streams: NoStreams | LslStreams = LslStreams(path.name) if lsl else NoStreams()
        self.logger = SessionLogger(self.writer, self.streams)
        self.scheduled: ScheduledDriver | None = None
        self.recording: RecordingDriver | None = None
        self._markers: list[str] = []
        self._seen_markers = 0
        self.tick = 0
        self.closed = False
        self.writer.put([(INSERT_EVENT, [self.logger.event(0, 0.0, "start", manifest["participant"], {
            "protocol": manifest["protocol"]["name"], "conditions": manifest["protocol"]["conditions"]})])])

    @classmethod
    def start(cls, root: Path, code: str, protocol: Protocol, setup: Setup, device: str,
              input_info: Mapping[str, Any] | None = None, lsl: bool = False) -> StudySession:
        """Create the session folder and database, with the manifest committed before the first
        tick; with `lsl`, markers and the focus go out on LSL streams too."""
        check_code(code)
        if lsl:
            check_lsl()
        steps = protocol.steps_for(code)
        config = setup.config.to_dict()
        protocol_path = Path(protocol.source)
        manifest: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "participant": code,
            "protocol": {
                "name": protocol.name, "file": manifest_path(protocol_path),
                "sha256": file_hash(protocol_path), "text": protocol_path.read_text(encoding="utf-8"),
                "description": protocol.description, "duration": protocol.duration,
                "counterbalance": protocol.counterbalance,
                "conditions": list(protocol.condition_order(code)),
                "steps": [{"t": s.t, "set": dict(s.changes), "label": s.label} for s in steps],
            },
            "profile": protocol.profile or "default",
            "device": device,
            "seed": setup.config.seed,
            "config": config,
            "config_sha256": config_hash(config),
            "objects": None if setup.objects is None else [to_plain(o) for o in setup.objects],
            "start_pointer": None if setup.start_pointer is None else list(setup.start_pointer),
            "control_dt": setup.config.physics.control_dt,
            "input": dict(input_info or {}),
            "lsl": {"streams": ["vcreature-markers", "vcreature-focus"]} if lsl else None,
            "app_version": app.__version__,
            "python": sys.version.split()[0],
            "pybullet": _version("pybullet"),
            "numpy": np.__version__,
            "numpy_kernels": numpy_kernels(),
            "numba": _version("numba"),  # it compiles part of the tick (app/compiled.py): a replay needs the same
            "platform": platform.platform(),
            "start_wall": wall_now(),
            "start_mono": time.monotonic(),
            "clocks": "start_mono and every mono column: time.monotonic() in seconds (CLOCK_MONOTONIC on Linux)",
        }
        path = new_session_dir(root, code)
        manifest["session_id"] = path.name
        try:
            create_database(path / DB_NAME, manifest)
        except BaseException:
            shutil.rmtree(path, ignore_errors=True)  # a session that never started leaves nothing
            raise
        return cls(path, manifest, steps, lsl)

    def wrap(self, driver: Driver) -> Driver:
        """The driver a session's runtime gets: the schedule around `driver`, the record around both."""
        self.scheduled = ScheduledDriver(driver, self.steps)
        self.recording = RecordingDriver(self.scheduled)
        return self.recording

    def mark(self, text: str) -> None:
        """An experimenter's marker, logged with the next tick."""
        self._markers.append(str(text))

    def note(self, kind: str, subject: str | None, detail: Mapping[str, Any]) -> None:
        """An event written now, at the last tick (a marker or a pause while no tick runs)."""
        if not self.closed:
            self.logger._events.append(self.logger.event(self.tick, self.logger.last_t, kind, subject, detail))
            self.logger.flush()

    def log(self, snapshot: Snapshot, creature: Creature) -> None:
        """After each control tick: write its state, inputs and events."""
        self.tick += 1
        inner = self.scheduled.inner if self.scheduled is not None else None
        scripted = getattr(inner, "markers", None)
        markers = list(self._markers)
        self._markers.clear()
        if isinstance(scripted, list) and len(scripted) > self._seen_markers:
            markers += [str(m[1]) for m in scripted[self._seen_markers:]]
            self._seen_markers = len(scripted)
        inputs = self.recording.last if self.recording is not None else None
        fired = self.scheduled.fired if self.scheduled is not None else []
        self.logger.log(self.tick, snapshot, creature, inputs, fired, markers)

    def close(self, reason: str = END_COMPLETED, complete: bool = True) -> None:
        """Write the end row, flush and stop the writer."""
        if self.closed:
            return
        self.closed = True
        if self.writer.error is None:
            self.logger.flush()
        end = self.logger.event(self.tick, self.logger.last_t, "end", reason,
                                {"reason": reason, "ticks": self.tick, "complete": complete})
        if self.writer.error is None:  # a writer that failed keeps what it has; its error is raised below
            self.writer.queue.put([(INSERT_EVENT, [end]), (INSERT_MANIFEST, [
                ("end_wall", json.dumps(wall_now())), ("end_reason", json.dumps(reason))])])
        self.writer.close()
        self.streams.close()


def _version(module: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(module)
    except metadata.PackageNotFoundError:
        return "unknown"


def setup_for(protocol: Protocol, scenario: Scenario | None, seed: int | None = None) -> Setup:
    """The config and objects a session runs with: the protocol's profile, a scenario's `[set]` and
    objects, then the seed (--seed over the protocol's); the hand starts where the scenario puts it."""
    config = resolve_config(protocol.profile, scenario, seed if seed is not None else protocol.seed)
    objects = None
    start = None
    if scenario is not None:
        objects = scenario.objects
        start = tuple(float(v) for v in ScenarioDriver(scenario, config.pointer.start).target(0.0))
    return Setup(config, objects, start)


def unfinished(root: Path) -> list[Path]:
    """Session folders under `root` without an end row."""
    return [s.path for s in find_sessions(root) if not s.finished and not (s.end_reason or "").startswith("unreadable")]


def run_session(code: str, protocol_path: Path, root: Path, input_path: Path | None = None,
                 seed: int | None = None, realtime: bool = False,
                 on_tick: Callable[[Runtime, Snapshot], None] | None = None, lsl: bool = False) -> Path:
    """A whole session without a window, its inputs from a scenario file (or nobody at the exhibit).

    `realtime` paces the ticks to the wall clock (as a participant would); otherwise it runs
    as fast as the machine allows.  Returns the session folder."""
    check_code(code)
    protocol = load_protocol(protocol_path)
    scenario = load_scenario(input_path) if input_path is not None else None
    setup = setup_for(protocol, scenario, seed)
    input_info: dict[str, Any] = {"kind": "none"}
    if scenario is not None and input_path is not None:
        input_info = {"kind": "scenario", "file": manifest_path(input_path), "sha256": file_hash(input_path),
                      "name": scenario.name}
    inner: Driver = ScenarioDriver(scenario, setup.config.pointer.start) if scenario is not None else NoInput()
    try:  # the world is built before the session exists, so a world that cannot be built leaves nothing
        runtime = build_runtime(setup, NoInput())
    except SpawnError as error:
        if scenario is not None and scenario.objects is not None:
            raise SettingsError(scenario.source, f"objects[{error.index}].position", str(error)) from None
        key = "scene.floor" if error.index is None else f"scene.objects[{error.index}]"
        raise SettingsError(setup.config.source, key, str(error)) from None
    try:
        session = StudySession.start(root, code, protocol, setup, "scenario" if scenario else "none", input_info,
                                     lsl)
    except BaseException:
        runtime.close()
        raise
    runtime.driver = session.wrap(inner)
    ticks = round(protocol.duration / setup.config.physics.control_dt)
    dt = setup.config.physics.control_dt

    def tick() -> None:
        snapshot = runtime.tick()
        session.log(snapshot, runtime.world.creature)
        if on_tick is not None:
            on_tick(runtime, snapshot)

    previous = terminate_on_sigterm()
    try:
        run_headless(tick, for_ticks(runtime, ticks), dt if realtime else None)
    except KeyboardInterrupt:
        session.close(END_SIGINT, complete=False)
        raise
    except SystemExit:
        session.close(END_SIGTERM, complete=False)
        raise
    except BaseException as error:
        session.close(f"stopped by an error ({error})", complete=False)
        raise
    finally:
        runtime.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    session.close()
    return session.path


def terminate_on_sigterm() -> Any:
    """SIGTERM ends a session cleanly (its end row written); returns the handler it replaced."""
    def stop(signum: int, frame: Any) -> None:
        raise SystemExit(128 + signum)
    try:
        return signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread
        return None


def check_protocol_file(path: Path) -> Protocol:
    """Load a protocol for the CLI (a SettingsError names the file and the key)."""
    if path.is_dir():
        raise SettingsError(str(path), "", "is a directory; --protocol needs a protocol TOML file")
    return load_protocol(path)
