"""The messages between a window and the child process that hosts its simulation.

Small frozen dataclasses, pickled over a multiprocessing pipe; one class per kind instead of
tuple tags, so a reader sees every field and a typo is an error, not a message nobody answers.
`ToChild` are the window's requests, `FromChild` what the child reports.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from app.kiosk.controller import FrameResult
from app.kiosk.idle import Input
from app.kiosk.operator import KeyPress
from app.runtime import Snapshot
from app.study.live import StudyStatus

# -- the window's requests -------------------------------------------------------------------------


@dataclass(frozen=True)
class Quit:
    """Stop: close the runtime (and session, counters) and exit."""


@dataclass(frozen=True)
class HandTarget:
    """Where the mouse's hand should go, in world metres (3,)."""

    target: tuple[float, ...]


@dataclass(frozen=True)
class Grab:
    """Grasp `name` (None: the nearest apple in reach) once the hand is at `target`."""

    name: str | None
    target: tuple[float, ...]


@dataclass(frozen=True)
class Release:
    """Let go of what the hand holds, with `velocity` (3,) m/s measured from the input events'
    times on the window's side (None: the child's driver measures it over its ticks)."""

    velocity: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Pause:
    """Stop (True) or restart simulated time."""

    paused: bool


@dataclass(frozen=True)
class Step:
    """One control tick while paused; answered with its `Snap`."""


@dataclass(frozen=True)
class Tune:
    """Tuning changes (already checked by the window's side), from `source`."""

    changes: Mapping[str, Any]
    source: str


@dataclass(frozen=True)
class Reset:
    """Put the scene back as it started (R; not in a study)."""


@dataclass(frozen=True)
class Mark:
    """An experimenter's marker with its note."""

    text: str


@dataclass(frozen=True)
class StopStudy:
    """The experimenter ends the session early."""


@dataclass(frozen=True)
class EndStudy:
    """End the session (incomplete) with `reason`: how the window ended."""

    reason: str


@dataclass(frozen=True)
class Key:
    """A key press for the kiosk controller."""

    press: KeyPress


@dataclass(frozen=True)
class VisitorInputs:
    """This frame's input events, for the kiosk controller's idle handling."""

    inputs: tuple[Input, ...]


@dataclass(frozen=True)
class LogLine:
    """A record of the window's kiosk log, for the child's log files (one writer)."""

    level: int
    text: str


ToChild = (Quit | HandTarget | Grab | Release | Pause | Step | Tune | Reset | Mark | StopStudy | EndStudy | Key
           | VisitorInputs | LogLine)

# -- what the child reports ------------------------------------------------------------------------


@dataclass(frozen=True)
class Failed:
    """The child could not build what it hosts; `error` says why (raised on the window's side)."""

    error: str


@dataclass(frozen=True)
class Snap:
    """The runtime's latest snapshot after `ticks` ticks since the last one."""

    snapshot: Snapshot
    ticks: int


@dataclass(frozen=True)
class InputStatus:
    """What drives the hand now."""

    status: str


@dataclass(frozen=True)
class StudyUpdate:
    """The session's status, when it is worth telling (`study.live.worth_sending`)."""

    status: StudyStatus | None


@dataclass(frozen=True)
class KioskFrame:
    """The kiosk controller's frame result, with what drives the hand and where a reset puts it."""

    result: FrameResult
    input_status: str
    using_device: bool
    initial_pointer: tuple[float, ...]


@dataclass(frozen=True)
class ReplayTicks:
    """A batch of re-simulated ticks: (tick number, packed snapshot) pairs."""

    batch: tuple[tuple[int, bytes], ...]


@dataclass(frozen=True)
class ReplayConfig:
    """The config changed at `tick` (sent as a plain dict: a Config holds read-only mappings)."""

    tick: int
    config: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ReplayDone:
    """The replay has re-simulated all of its `ticks`."""

    ticks: int


FromChild = Failed | Snap | InputStatus | StudyUpdate | KioskFrame | ReplayTicks | ReplayConfig | ReplayDone
