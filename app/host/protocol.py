"""What a window may ask of the simulation it shows: the `Sim` protocol and its optional capabilities.

Every host of a runtime (this process, a physics process of its own, a kiosk controller, a
recorded session's replay) is a `Sim`: the latest snapshot, the config and creature to draw,
advancing by wall time, the visitor's hand (target, grasp, release, picking by a ray), pause
and single steps, the snapshots since the last frame, and closing.  What only some hosts can
do is a small protocol of its own, which the window asks for by type (`isinstance`, the
protocols are runtime-checkable): `Tunable` (live tuning), `Resettable` (R puts the scene
back), `Studied` (a session runs with it), `KioskHost` (a kiosk controller decides) and
`Replaying` (a play head over a recording).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from app.config import Config
    from app.devices.mouse import MouseDriver
    from app.kiosk.controller import FrameResult
    from app.kiosk.idle import Input
    from app.kiosk.operator import KeyPress
    from app.runtime import Snapshot
    from app.study.live import StudyStatus
    from app.study.player import SessionEvent
    from app.world.body import Creature
    from app.world.scene import Pick


@runtime_checkable
class Sim(Protocol):
    """The simulation a window draws and drives the hand of."""

    mouse: MouseDriver      # the visitor's hand target, moved by the window

    @property
    def snapshot(self) -> Snapshot:
        """The latest snapshot (what the window draws)."""
        ...

    @property
    def config(self) -> Config:
        """The config the runtime runs with now."""
        ...

    @property
    def creature(self) -> Creature:
        """The creature, for the renderer (its meshes and joints; posed by snapshots)."""
        ...

    @property
    def input_status(self) -> str:
        """What drives the hand (the status line's 'input:')."""
        ...

    def advance(self, dt: float) -> int:
        """Let `dt` wall seconds pass (run or collect the ticks they owe); the ticks run."""
        ...

    def step(self) -> None:
        """One control tick while paused."""
        ...

    def set_paused(self, paused: bool) -> None:
        """Stop or restart simulated time."""
        ...

    def send_pointer(self) -> None:
        """Hand the mouse's target to the runtime's hand."""
        ...

    def grab(self, name: str | None = None) -> None:
        """Grasp `name` (or the nearest apple in reach) from the hand's next tick."""
        ...

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Let go at the hand's next tick, with `velocity` (3,) m/s measured from the input's own
        times (`MouseDriver.throw_velocity_at`), or None: from the hand's last ticks."""
        ...

    def pick(self, origin: np.ndarray, direction: np.ndarray, slack: float = 0.0) -> Pick | None:
        """The apple or body part a viewer's ray meets first in the latest snapshot's world."""
        ...

    def drain(self) -> list[Snapshot]:
        """Every new snapshot since the last drain (for the overlay's history)."""
        ...

    def close(self) -> None:
        """Stop whatever runs the simulation and release it."""
        ...


@runtime_checkable
class Tunable(Protocol):
    """A sim whose tuning keys the overlay may change live."""

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys (checked at once: a SettingsError is raised here)."""
        ...


@runtime_checkable
class Resettable(Protocol):
    """A sim whose scene R may put back as it started (not a study's: a reset is no logged input)."""

    def reset(self) -> None:
        """Ask for the scene to be put back."""
        ...


class StudyControls(Protocol):
    """What the experimenter panel reads and asks of a running session."""

    def status(self) -> StudyStatus | None:
        """The session's state now (None before the first report)."""
        ...

    def mark(self, text: str) -> None:
        """Log a marker."""
        ...

    def stop(self) -> None:
        """End the session early (the experimenter's Stop)."""
        ...

    def close(self, reason: str) -> None:
        """End the session (incomplete) with `reason`, e.g. the signal that ended the window."""
        ...


@runtime_checkable
class Studied(Protocol):
    """A sim with a study session logging every tick."""

    study: StudyControls


@runtime_checkable
class KioskHost(Protocol):
    """A sim run by a kiosk controller: every key is the controller's, which decides each frame."""

    device_name: str

    @property
    def mouse_drives(self) -> bool:
        """The mouse moves the hand (no device, or it went away): the cursor is shown."""
        ...

    @property
    def initial_pointer(self) -> Sequence[float]:
        """Where a scene reset puts the hand."""
        ...

    def key(self, press: KeyPress) -> None:
        """A key press, for the controller."""
        ...

    def frame(self, inputs: list[Input]) -> list[FrameResult]:
        """Hand over this frame's input events; the controller's frame results since the last call."""
        ...


@runtime_checkable
class Replaying(Protocol):
    """A sim that plays a recorded session: a play head, a speed and the session's landmarks."""

    head: float                       # simulated seconds shown
    duration: float                   # the session's length, s
    speed: float                      # a multiple of real time
    paused: bool
    events: Sequence[SessionEvent]    # the session's landmarks to jump to

    @property
    def title(self) -> str:
        """One line naming the session (participant, protocol, device)."""
        ...

    @property
    def available_share(self) -> float:
        """Share of the session re-simulated so far (0 to 1)."""
        ...

    def seek(self, t: float) -> None:
        """Put the play head at `t`."""
        ...

    def set_speed(self, speed: float) -> None:
        """Playback speed, a multiple of real time."""
        ...

    def faster(self, steps: int) -> None:
        """The next speed up (steps > 0) or down."""
        ...


@runtime_checkable
class KioskSim(Sim, KioskHost, Protocol):
    """What the kiosk window draws from."""


@runtime_checkable
class ReplayingSim(Sim, Replaying, Protocol):
    """What the replay window draws from."""
