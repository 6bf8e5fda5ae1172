"""Sims whose runtime runs in a child process of its own (`vcreature run`, `study`, `kiosk`, `replay --window`).

pybullet holds Python's GIL while it steps, and at real time the creature's physics takes
about half of one core; in the window's process that half is taken from drawing every
frame.  A `RemoteHost` starts a child (`child.Child`) running `serve.serve` with a mode
(`modes`), which advances the runtime by wall time (`Runtime.advance`, which owns catch-up)
and sends each new snapshot (about 9 kB) back; the window draws the latest one.  Input goes
the other way as `messages`: the hand's target, grasp and release (applied by the child's
MouseDriver at its next tick), tuning changes, pause and single steps.  This side keeps a
never-stepped copy of the world, posed like the latest snapshot, for the renderer and for
picking by a ray.

With a device (a `DeviceLoop` started by the window's process), the child paces the runtime
step by step against the wall clock and publishes the hand's state after every step (see
`modes.ExhibitMode`); it asks for real-time scheduling then (PHYSICS_REALTIME_PRIORITY) so
nothing preempts it mid-tick.

`RemoteSim` is the exhibit (tunable, R resets it), `RemoteStudySim` the exhibit with a study
session in the child (`StudyLink` is this side of it), `RemoteKiosk` the kiosk controller
(`remote_kiosk`), `ReplaySim` a recorded session's re-simulation with a play head.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.config import Config
from app.devices.loop import DeviceLoop
from app.devices.mouse import MouseDriver
from app.host.child import Child, StartError
from app.host.messages import (
    EndStudy,
    FromChild,
    Grab,
    HandTarget,
    InputStatus,
    Mark,
    Pause,
    Release,
    Reset,
    Snap,
    Step,
    StopStudy,
    StudyUpdate,
    ToChild,
    Tune,
)
from app.host.modes import ExhibitMode
from app.host.serve import serve
from app.runtime import Snapshot
from app.study.live import StudySpec, StudyStatus
from app.study.session import END_SIGINT, END_SIGTERM
from app.world.body import Creature
from app.world.scene import Pick

#: With a device, the physics process asks for SCHED_FIFO at this priority (below the device
#: loop's, LoopSettings.realtime_priority), granted to root or with an rtprio limit: then no
#: window thread or other job preempts it mid-tick, and the loop's state stays fresh (measured
#: on a loaded 2-core machine: state age p99 4.4 ms without, 1.6 ms with).  It paces itself by
#: the wall clock and sleeps between chunks; the kernel's real-time throttling bounds it anyway.
PHYSICS_REALTIME_PRIORITY = 5
#: How much nicer than the physics process the window's threads are: when the CPU is short,
#: frames are dropped before simulated time is.
WINDOW_NICENESS = 4
#: The same with a device: a window thread that preempts the physics while the creature thinks
#: leaves the device loop's coupling state stale (measured: 4 gives a state age p99 of ~3.3 ms
#: with the window drawing, 12 gives ~2.3 ms, at the same frame rate).
DEVICE_WINDOW_NICENESS = 12


def favour_physics(niceness: int = WINDOW_NICENESS) -> None:
    """Lower this thread's scheduling priority (and that of the threads it starts afterwards, such
    as a software rasteriser's) below the physics process's; call once the process has started."""
    try:
        os.nice(niceness)
    except (OSError, AttributeError):  # not allowed, or not a POSIX system: keep the priority
        pass


class RemoteHost:
    """This side of a runtime in a child process: its latest snapshot, a mirror of its world, the
    hand's requests.  `mode` and `args` say what the child runs (`modes`); `config` is the one it
    starts with, for this side's mirror."""

    def __init__(self, mode: Any, args: tuple[Any, ...], config: Config, mouse: MouseDriver,
                 device: DeviceLoop | None = None, daemon: bool = True) -> None:
        from app.physics import Physics
        from app.world.body import load_body_spec
        from app.world.scene import World

        self.mouse = mouse
        self.device = device
        self.input_status = mouse.device
        self.config = config
        self.paused = False
        self._sent: tuple[float, ...] | None = None
        self._pending: list[Snapshot] = []
        self._posed: Any = None  # the state the mirror was last posed like
        self.child = Child(serve, (mode, *args), "physics", daemon=daemon)
        try:
            # This side's never-stepped copy of the world, built while the child starts.
            self._physics = Physics(config.physics.dt, config.physics.solver_iterations)
            self._world = World(self._physics, config, load_body_spec())
            first = self.child.first()
        except BaseException as error:
            self.interrupted(error)
            if hasattr(self, "_physics"):
                self._physics.close()  # the device loop is the caller's to stop (`start.start_sim`)
            raise
        if not isinstance(first, Snap):
            self.child.stop()
            self._physics.close()
            raise StartError(f"the physics process began with {type(first).__name__}, not a snapshot")
        self.snapshot = first.snapshot
        self._pending.append(first.snapshot)

    def interrupted(self, error: BaseException) -> None:
        """Start-up was cut short by `error` (a signal, a failure): what the child must hear first."""

    @property
    def proc(self) -> Any:
        """The child process."""
        return self.child.proc

    @property
    def creature(self) -> Creature:
        """The creature (for the renderer)."""
        return self._world.creature

    def advance(self, dt: float) -> int:
        """Take what the child sent since the last call; returns the ticks its snapshots ran."""
        ticks = 0
        for message in self.child.received():
            if isinstance(message, Snap):
                self.snapshot = message.snapshot
                self._pending.append(message.snapshot)
                ticks += message.ticks
            elif isinstance(message, InputStatus):
                self.input_status = message.status
            else:
                self.take(message)
        return ticks

    def take(self, message: FromChild) -> None:
        """A report beyond snapshots and input status (a session's, a kiosk's)."""

    def step(self) -> None:
        """Ask for one control tick (while paused); it arrives with the next advance."""
        self.send(Step())

    def set_paused(self, paused: bool) -> None:
        """Stop or restart time in the child."""
        self.paused = paused
        self.send(Pause(paused))

    def send_pointer(self) -> None:
        """Send the mouse's hand target when it changed."""
        target = tuple(float(v) for v in self.mouse.target)
        if target != self._sent:
            self.send(HandTarget(target))
            self._sent = target

    def grab(self, name: str | None = None) -> None:
        """Ask the child's mouse driver to grasp `name` or the nearest apple in reach (after the
        hand's latest target)."""
        self.send_pointer()
        self.send(Grab(name, tuple(float(v) for v in self.mouse.target)))

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Ask the child's mouse driver to let go (after the hand's latest target), with `velocity`
        (3,) m/s from timed input, or None: measured over the child's ticks."""
        self.send_pointer()
        self.send(Release(None if velocity is None else tuple(float(v) for v in velocity)))

    def pick(self, origin: np.ndarray, direction: np.ndarray, slack: float = 0.0) -> Pick | None:
        """The apple or body part a viewer's ray meets first in the latest snapshot (this side's
        world mirror, posed like it; at most once per snapshot)."""
        state = self.snapshot.state
        if self._posed is not state:
            self._world.pose_like(state)
            self._posed = state
        return self._world.pick(origin, direction, slack)

    def drain(self) -> list[Snapshot]:
        """Every snapshot received since the last drain."""
        out, self._pending = self._pending, []
        return out

    def send(self, message: ToChild) -> None:
        """One request to the child (`child.ChildGone` if it is gone)."""
        self.child.send(message)

    def close(self) -> None:
        """Stop the child and release this side's world; then the device loop, whose state goes
        stale, so it exits at zero force."""
        self.child.stop()
        self._physics.close()
        if self.device is not None:
            self.device.stop()


def exhibit_args(profile: str | None, device: DeviceLoop | None, study: StudySpec | None) -> tuple[Any, ...]:
    """`ExhibitMode`'s arguments: the profile, the device loop's link and spec, and real-time
    priority only where the device loop asks for it too (0: neither does)."""
    link, spec = (device.link, device.choice.spec) if device is not None else (None, None)
    priority = PHYSICS_REALTIME_PRIORITY if device is not None and device.settings.realtime_priority else 0
    return profile, link, spec, priority, study


class RemoteSim(RemoteHost):
    """The exhibit's runtime in a physics process: tunable live, and R puts its scene back."""

    def __init__(self, profile: str | None, config: Config, mouse: MouseDriver,
                 device: DeviceLoop | None = None) -> None:
        super().__init__(ExhibitMode, exhibit_args(profile, device, None), config, mouse, device)

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Validate the changes here (a SettingsError is raised here), then apply them there."""
        self.config = self.config.with_overrides(changes, source)
        self.send(Tune(dict(changes), source))

    def reset(self) -> None:
        """Ask the child to put the scene back as it started."""
        self.send(Reset())


class StudyLink:
    """The window's side of a session in the physics process: its latest status, and requests."""

    def __init__(self, sim: RemoteHost) -> None:
        self.sim = sim
        self.latest: StudyStatus | None = None

    def status(self) -> StudyStatus | None:
        """The status the physics process last sent."""
        return self.latest

    def mark(self, text: str) -> None:
        """Ask for a marker (written there at once)."""
        self.sim.send(Mark(str(text)))

    def stop(self) -> None:
        """Ask to end the session early."""
        self.sim.send(StopStudy())

    def close(self, reason: str) -> None:
        """Ask to end the session (incomplete) with `reason`, e.g. the signal that ended the window."""
        self.sim.send(EndStudy(str(reason)))


class RemoteStudySim(RemoteHost):
    """A study session's runtime in a physics process (the session logs every tick there)."""

    def __init__(self, study: StudySpec, config: Config, mouse: MouseDriver, device: DeviceLoop | None = None) -> None:
        self.study = StudyLink(self)
        super().__init__(ExhibitMode, exhibit_args(None, device, study), config, mouse, device)

    def interrupted(self, error: BaseException) -> None:
        """A signal while the child starts: its session ends with that signal's reason, not as a
        closed window (the child hears it before it sees this process go)."""
        reason = END_SIGTERM if isinstance(error, SystemExit) else END_SIGINT if isinstance(error, KeyboardInterrupt) \
            else None
        if reason is not None:
            try:
                self.child.send(EndStudy(reason))
            except Exception:  # the child is gone already: nothing to tell
                pass

    def take(self, message: FromChild) -> None:
        """The session's status."""
        if isinstance(message, StudyUpdate):
            self.study.latest = message.status

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Validate the changes here (a SettingsError is raised here), then log and apply them there."""
        self.config = self.config.with_overrides(changes, source)
        self.send(Tune(dict(changes), source))
