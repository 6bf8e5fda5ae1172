"""A study session attached to a live runtime: the windowed `vcreature study`.

`LiveStudy` lives where the runtime runs (the physics process, or the window's process): it
starts the `StudySession`, wraps the input driver (schedule, experimenter's tuning, record),
logs every tick through `Runtime.on_tick`, and ends the session when the protocol's duration
is reached, when the experimenter stops it, or when the window closes.  The window's side
sees it only through `StudyStatus` values and three requests: mark, stop, and tuning changes,
which go in as inputs of the next tick so that replay reproduces them.  `StudySpec` is what
it is started from: small and picklable, so a physics process can be handed one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.runtime import Driver, Runtime, Snapshot
from app.study.protocol import Protocol, Step, load_protocol
from app.study.session import (
    END_COMPLETED,
    END_STOPPED,
    END_WINDOW_CLOSED,
    Setup,
    StudySession,
    build_runtime,
    setup_for,
)
from app.world.scene import World

RUNNING, PAUSED, COMPLETE, STOPPED = "running", "paused", "complete", "stopped"


@dataclass(frozen=True)
class StudySpec:
    """What a windowed session is started from (the CLI has checked every field)."""

    participant: str
    protocol: str
    sessions: str
    device: str = "mouse"
    seed: int | None = None
    device_info: Mapping[str, Any] = field(default_factory=dict)   # the device's spec and HID profile
    lsl: bool = False                                               # markers and focus on LSL streams


@dataclass(frozen=True)
class StudyStatus:
    """What the experimenter panel shows."""

    participant: str
    protocol: str
    path: str
    duration: float
    elapsed: float
    steps: tuple[Step, ...]
    fired: int                 # schedule steps applied so far
    state: str                 # RUNNING, PAUSED, COMPLETE or STOPPED
    markers: int = 0
    ticks: int = 0

    @property
    def finished(self) -> bool:
        """The session is closed: nothing more is logged."""
        return self.state in (COMPLETE, STOPPED)

    @property
    def step_label(self) -> str:
        """The schedule step in effect ('start' before the first one fires)."""
        return self.steps[self.fired - 1].label if self.fired else "start"

    @property
    def next_step_in(self) -> float | None:
        """Seconds until the next schedule step, or None after the last."""
        return self.steps[self.fired].t - self.elapsed if self.fired < len(self.steps) else None


@dataclass
class PendingChanges:
    """A driver layer: tuning changes asked for between ticks, handed in at the next tick."""

    inner: Driver
    queued: dict[str, Any] = field(default_factory=dict)

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """The inner driver's changes, then the queued ones (the experimenter's last word wins)."""
        changes = dict(self.inner.before_tick(t, world, rng))
        changes.update(self.queued)
        self.queued = {}
        return changes


class LiveStudy:
    """One participant's session around a runtime that something else advances."""

    def __init__(self, spec: StudySpec) -> None:
        self.spec = spec
        self.protocol: Protocol = load_protocol(Path(spec.protocol))
        setup = setup_for(self.protocol, None, spec.seed)
        # The hand's start is part of the setup, so a replay puts it where the session did.
        self.setup = Setup(setup.config, None, tuple(float(v) for v in setup.config.pointer.start))
        self.session = StudySession.start(Path(spec.sessions), spec.participant, self.protocol, self.setup,
                                          spec.device, {"kind": "live", "device": spec.device,
                                                                         **spec.device_info}, spec.lsl)
        self.pending: PendingChanges | None = None
        self.state = RUNNING
        self.markers = 0
        self._creature: Any = None
        self._runtime: Runtime | None = None
        self._t = 0.0

    @property
    def config(self) -> Any:
        """The config the session's runtime starts with."""
        return self.setup.config

    def build_runtime(self, driver: Driver) -> Runtime:
        """The session's runtime with `driver` as the participant's input, every tick logged."""
        self.pending = PendingChanges(driver)
        try:
            runtime = build_runtime(self.setup, self.session.wrap(self.pending))
        except BaseException as error:
            self.close(f"stopped by an error ({error})")
            raise
        self._creature = runtime.world.creature
        self._runtime = runtime
        runtime.on_tick.append(self._log)
        return runtime

    def _log(self, snapshot: Snapshot) -> None:
        if self.finished:
            return
        self.session.log(snapshot, self._creature)
        self._t = snapshot.state.t
        if self._t >= self.protocol.duration - 1e-9:
            self.session.close(END_COMPLETED)
            self.state = COMPLETE
            self._halt("protocol complete")

    def _halt(self, reason: str) -> None:
        """Nothing moves once the session is closed: the runtime stops before its next step."""
        if self._runtime is not None:
            self._runtime.halt(reason)

    @property
    def finished(self) -> bool:
        """Closed: the runtime must not advance any more."""
        return self.state in (COMPLETE, STOPPED)

    def reconfigure(self, runtime: Runtime, changes: Mapping[str, Any], source: str) -> None:
        """Tuning from the overlay: checked now (a SettingsError is raised here), applied and
        recorded as an input of the next tick, so a replay makes the same change at the same time."""
        runtime.config.with_overrides(changes, source)
        if self.pending is not None and not self.finished:
            self.pending.queued.update(changes)

    def mark(self, text: str) -> None:
        """An experimenter's marker, written at once (also while paused)."""
        if not self.finished:
            self.markers += 1
            self.session.note("marker", text.strip() or f"marker {self.markers}", {})

    def set_paused(self, paused: bool) -> None:
        """Pause or resume; both are events with their wall-clock times."""
        if self.finished or paused == (self.state == PAUSED):
            return
        self.state = PAUSED if paused else RUNNING
        self.session.note("pause" if paused else "resume", None, {})

    def stop(self) -> None:
        """The experimenter ends the session early."""
        self.close(END_STOPPED)

    def close(self, reason: str = END_WINDOW_CLOSED) -> None:
        """End the session if it is still open (an early end is marked incomplete)."""
        if not self.finished:
            self.state = STOPPED
            self.session.close(reason, complete=False)
            self._halt(reason)

    def status(self) -> StudyStatus:
        """The panel's view of the session now."""
        scheduled = self.session.scheduled
        fired = len(self.session.steps) - len(scheduled.pending) if scheduled is not None else 0
        return StudyStatus(self.spec.participant, self.protocol.name, str(self.session.path), self.protocol.duration,
                           self._t, self.session.steps, fired, self.state, self.markers, self.session.tick)


#: Simulated seconds between status updates the physics process sends while nothing else changes.
STATUS_EVERY_S = 0.2


def worth_sending(old: StudyStatus | None, new: StudyStatus | None) -> bool:
    """Whether the panel should hear of `new`: a change of state, step or markers, or time moved on."""
    if old is None or new is None:
        return old is not new
    return (old.state, old.fired, old.markers) != (new.state, new.fired, new.markers) \
        or new.elapsed - old.elapsed >= STATUS_EVERY_S


class NoStudy:
    """The null study of a window that runs none: tuning applies at once, other requests do nothing."""

    finished = False

    def reconfigure(self, runtime: Runtime, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys live."""
        runtime.reconfigure(changes, source)

    def status(self) -> StudyStatus | None:
        """None: there is no session."""
        return None

    def set_paused(self, paused: bool) -> None:
        """Nothing to log."""

    def close(self, reason: str = "") -> None:
        """Nothing to close."""

    def mark(self, text: str) -> None:
        """Nothing to mark."""

    def stop(self) -> None:
        """Nothing to stop."""
