"""Where the runtime runs for a window: in this process, or in a physics process of its own.

pybullet holds Python's GIL while it steps, and at real time the creature's physics takes
about half of one core; in the window's process that half is taken from drawing every
frame.  `PhysicsProcess` runs the Runtime in a child process that advances it by wall time
(`Runtime.advance`, which owns catch-up) and sends each new snapshot (about 9 kB) back over
a pipe; the window draws the latest one.  Input goes the other way: the hand's target, grasp
and release requests (applied by the MouseDriver at its next tick), tuning changes, pause and
single steps.  `InlineSim` is the same interface over a Runtime in
this process (tests, screenshots), advanced by the window loop itself.

With a device (a `DeviceLoop` started by the window's process), the runtime's driver is a
`DeviceDriver` and the physics process paces the simulation step by step against the wall
clock (`Runtime.advance_steps`, sleeping until the next PACE_STEPS steps are due), publishing
the hand's state after every step, so the state the device loop couples to is never much more
than 0.5 ms old (plus, once per control tick, the time the creature takes to think); it asks
for real-time scheduling then (PHYSICS_REALTIME_PRIORITY) so nothing preempts it mid-tick.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.config import Config, load_config
from app.devices.base import DeviceSpec
from app.devices.driver import DeviceDriver
from app.devices.loop import DeviceLink, DeviceLoop, raise_priority
from app.devices.mouse import MouseDriver
from app.kiosk.scene_reset import ResettableDriver
from app.runtime import Runtime, Snapshot
from app.study.live import LiveStudy, NoStudy, StudySpec, StudyStatus, worth_sending
from app.world.body import Creature
from app.world.scene import Pick

#: Longest wait for the physics process's first snapshot (imports, building the world).
START_TIMEOUT_S = 60.0
#: With a device, the physics process runs the steps it owes in chunks of this many (0.5 ms at
#: 4 kHz): fresh enough for the device loop, a third of the wake-ups' cost of single steps.
PACE_STEPS = 2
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


def stop_child(conn: Any, proc: Any, timeout: float = 5.0) -> None:
    """Ask a child process to quit over its pipe, wait, terminate it if it does not, close the pipe."""
    try:
        conn.send(("quit",))
    except (BrokenPipeError, ConnectionResetError, OSError):
        pass
    proc.join(timeout=timeout)
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout=timeout)
    conn.close()


def hand_message(message: tuple[Any, ...], mouse: MouseDriver) -> bool:
    """Apply a window's hand message (pointer target, grab, release) to the mouse driver of a
    physics process; False for any other message."""
    kind = message[0]
    if kind == "pointer":
        mouse.target = np.asarray(message[1], dtype=float)
    elif kind == "grab":
        mouse.grab(*message[1:])
    elif kind == "release":
        mouse.release()
    else:
        return False
    return True


class StartError(RuntimeError):
    """The physics process could not build the runtime (or start the session); says why."""


def study_config(spec: StudySpec) -> Config:
    """The config a study's runtime runs with (its protocol's profile and seed), for this side's mirror."""
    from pathlib import Path

    from app.study.protocol import load_protocol
    from app.study.session import setup_for

    return setup_for(load_protocol(Path(spec.protocol)), None, spec.seed).config


class InlineSim:
    """The runtime in this process, advanced by the caller's loop."""

    inline = True

    def __init__(self, runtime: Runtime, mouse: MouseDriver, device: DeviceLoop | None = None,
                 study: LiveStudy | NoStudy | None = None) -> None:
        self.runtime = runtime
        self.mouse = mouse
        self.device = device
        self.study = study or NoStudy()
        outer = runtime.driver
        self.resetter = outer if isinstance(outer, ResettableDriver) else None
        inner = outer.inner if isinstance(outer, ResettableDriver) else outer
        self.driver = inner if isinstance(inner, DeviceDriver) else None
        if self.driver is not None:
            self.driver.attach(runtime.world, runtime.clock)
        self.paused = False
        self._last_t = -1.0

    @property
    def input_status(self) -> str:
        """What drives the hand (the status line's 'input:')."""
        return self.driver.status if self.driver is not None else self.mouse.device

    @property
    def snapshot(self) -> Snapshot:
        """The latest snapshot."""
        return self.runtime.snapshot

    @property
    def config(self) -> Config:
        """The config the runtime runs with now."""
        return self.runtime.config

    @property
    def creature(self) -> Creature:
        """The creature (for the renderer)."""
        return self.runtime.world.creature

    def advance(self, dt: float) -> int:
        """Run the ticks `dt` of wall time owes (none while paused or after the session ended);
        step by step with a device."""
        if self.paused or self.study.finished:
            if self.driver is not None:
                self.driver.publish_paused()
            return 0
        return self.runtime.advance_steps(dt) if self.driver is not None else self.runtime.advance(dt)

    def step(self) -> None:
        """One control tick (while paused; none once a session has ended)."""
        if not self.study.finished:
            self.runtime.tick()

    def set_paused(self, paused: bool) -> None:
        """Stop or restart time."""
        self.paused = paused
        self.study.set_paused(paused)
        if self.driver is not None:
            self.driver.set_paused(paused)

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys live (in a study, as an input of the next tick)."""
        self.study.reconfigure(self.runtime, changes, source)

    def send_pointer(self) -> None:
        """The mouse driver is the runtime's own driver: nothing to send."""

    def grab(self, name: str | None = None) -> None:
        """Ask the mouse driver to grasp `name` (or the nearest apple in reach) from its next tick."""
        self.mouse.grab(name)

    def pick(self, origin: np.ndarray, direction: np.ndarray, slack: float = 0.0) -> Pick | None:
        """The apple or body part a viewer's ray meets first in the world as it is now."""
        return self.runtime.world.pick(origin, direction, slack)

    def release(self) -> None:
        """Ask the mouse driver to let go at its next tick."""
        self.mouse.release()

    @property
    def resettable(self) -> bool:
        """Whether R may put the scene back (not in a study: a reset is no logged input)."""
        return self.resetter is not None

    def reset(self) -> None:
        """Ask for the scene to be put back as it started (R; not in a study)."""
        if self.resetter is not None:
            self.resetter.ask()

    def drain(self) -> list[Snapshot]:
        """The snapshot, once per new simulated time."""
        snap = self.runtime.snapshot
        if snap.state.t == self._last_t:
            return []
        self._last_t = snap.state.t
        return [snap]

    def close(self) -> None:
        """End the session, release the physics client and stop the device loop (zero force)."""
        self.study.close()
        self.runtime.close()
        if self.device is not None:
            self.device.stop()


def _serve(conn: Any, profile: str | None, link: DeviceLink | None = None, spec: DeviceSpec | None = None,
           priority: int = 0, study_spec: StudySpec | None = None) -> None:
    """The physics process: build the runtime, then advance it by wall time and answer messages;
    with a device link, step by step (see the module docstring) with a DeviceDriver; with a
    study, the session logs every tick here."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the window's to handle
    study: LiveStudy | NoStudy = NoStudy()
    try:
        if study_spec is not None:
            study = LiveStudy(study_spec)
        config = study.config if isinstance(study, LiveStudy) else load_config(profile)
        mouse = MouseDriver(config.pointer.start)
        driver = DeviceDriver(link, mouse, spec) if link is not None and spec is not None else None
        runtime = study.build_runtime(driver or mouse) if isinstance(study, LiveStudy) \
            else Runtime(config, None, ResettableDriver(driver or mouse, mouse))
    except Exception as error:  # reported to the window, which raises it there
        study.close(f"stopped by an error ({error})")
        conn.send(("error", f"{type(error).__name__}: {error}"))
        return
    if driver is not None:
        raise_priority(priority)
        driver.attach(runtime.world, runtime.clock)
    runtime.world.set_pointer_target(mouse.target)
    conn.send(("snap", runtime.snapshot, 0))
    status = driver.status if driver is not None else mouse.device
    conn.send(("input", status))
    paused = False
    last = time.perf_counter()
    reported = study.status()
    conn.send(("study", reported))
    try:
        while True:
            while conn.poll():
                message = conn.recv()
                kind = message[0]
                if kind == "quit":
                    return
                if hand_message(message, mouse):
                    continue
                if kind == "set":
                    study.reconfigure(runtime, message[1], message[2])
                elif kind == "pause":
                    paused = bool(message[1])
                    study.set_paused(paused)
                    if driver is not None:
                        driver.set_paused(paused)
                elif kind == "step" and paused and not study.finished:
                    conn.send(("snap", runtime.tick(), 1))
                elif kind == "reset" and isinstance(runtime.driver, ResettableDriver):
                    runtime.driver.ask()
                elif kind == "mark":
                    study.mark(message[1])
                elif kind == "stop":
                    study.stop()
                elif kind == "end":
                    study.close(message[1])
            now = time.perf_counter()
            dt, last = now - last, now
            current = study.status()
            if worth_sending(reported, current):
                conn.send(("study", current))
                reported = current
            stopped = paused or study.finished
            if driver is None:
                ticks = 0 if stopped else runtime.advance(dt)
                if ticks:
                    conn.send(("snap", runtime.snapshot, ticks))
                else:
                    time.sleep(0.002)
                continue
            if stopped:
                driver.publish_paused()
                ticks = 0
            else:
                ticks = runtime.advance_steps(dt)
            if ticks:
                conn.send(("snap", runtime.snapshot, ticks))
                if driver.status != status:
                    status = driver.status
                    conn.send(("input", status))
            time.sleep(0.002 if stopped else runtime.next_step_in(PACE_STEPS))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        return  # the window went away
    finally:
        study.close()
        runtime.close()


class StudyLink:
    """The window's side of a session in the physics process: its latest status, and requests."""

    def __init__(self, sim: PhysicsProcess) -> None:
        self.sim = sim
        self.latest: StudyStatus | None = None

    def status(self) -> StudyStatus | None:
        """The status the physics process last sent."""
        return self.latest

    def mark(self, text: str) -> None:
        """Ask for a marker (written there at once)."""
        self.sim._send(("mark", str(text)))

    def stop(self) -> None:
        """Ask to end the session early."""
        self.sim._send(("stop",))

    def close(self, reason: str) -> None:
        """Ask to end the session (incomplete) with `reason`, e.g. the signal that ended the window."""
        self.sim._send(("end", str(reason)))


class PhysicsProcess:
    """The runtime in a child process; this side mirrors its config and keeps its latest snapshot."""

    inline = False

    def __init__(self, profile: str | None, mouse: MouseDriver, device: DeviceLoop | None = None,
                 study: StudySpec | None = None) -> None:
        self.device = device
        link, spec = (device.link, device.choice.spec) if device is not None else (None, None)
        # Real time for the physics only where the device loop asks for it too (0: neither does).
        priority = PHYSICS_REALTIME_PRIORITY if device is not None and device.settings.realtime_priority else 0
        config = study_config(study) if study is not None else load_config(profile)
        self.resettable = study is None  # R puts the scene back (a study logs no reset)
        self._spawn(_serve, (profile, link, spec, priority, study), config, mouse)

    def _spawn(self, target: Any, args: tuple[Any, ...], config: Config, mouse: MouseDriver,
               daemon: bool = True) -> None:
        """Start `target(conn, *args)` in a child process and wait for its first snapshot; build
        this side's never-stepped copy of the world for the renderer meanwhile.  A child that
        starts devices of its own must not be a daemon (daemons may not have children)."""
        from app.physics import Physics
        from app.world.body import load_body_spec
        from app.world.scene import World

        self.mouse = mouse
        self.input_status = mouse.device
        self.config = config
        self.study = StudyLink(self)
        context = multiprocessing.get_context("spawn")  # never fork a process holding a GL context
        self.conn, child = context.Pipe()
        self.proc = context.Process(target=target, args=(child, *args), name="vcreature-physics", daemon=daemon)
        self.proc.start()
        child.close()
        self._physics = Physics(self.config.physics.dt, self.config.physics.solver_iterations)
        self._world = World(self._physics, self.config, load_body_spec())
        self._posed: Any = None  # the state the mirror was last posed like
        self.paused = False
        self._sent: tuple[float, ...] | None = None
        self._pending: list[Snapshot] = []
        if not self.conn.poll(START_TIMEOUT_S):
            self.close()
            raise RuntimeError("the physics process did not start")
        first = self.conn.recv()
        if first[0] == "error":
            self.close()
            raise StartError(first[1])
        _, self.snapshot, _ = first
        self._pending.append(self.snapshot)

    @property
    def creature(self) -> Creature:
        """The creature (for the renderer)."""
        return self._world.creature

    def advance(self, dt: float) -> int:
        """Take the snapshots the physics process sent since the last call; returns their ticks."""
        ticks = 0
        try:
            while self.conn.poll():
                message = self.conn.recv()
                if message[0] == "input":
                    self.input_status = message[1]
                    continue
                if message[0] == "study":
                    self.study.latest = message[1]
                    continue
                if message[0] != "snap":
                    self._on_message(message)
                    continue
                _, snap, n = message
                self.snapshot = snap
                self._pending.append(snap)
                ticks += n
        except (EOFError, ConnectionResetError) as exc:
            raise RuntimeError("the physics process ended unexpectedly") from exc
        return ticks

    def _on_message(self, message: tuple[Any, ...]) -> None:
        """A message of a kind this class does not know (a subclass's child sends those)."""

    def step(self) -> None:
        """Ask for one control tick (while paused); it arrives with the next advance."""
        self._send(("step",))

    def set_paused(self, paused: bool) -> None:
        """Stop or restart time in the physics process."""
        self.paused = paused
        self._send(("pause", paused))

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Validate the changes here (a SettingsError is raised here), then apply them there."""
        self.config = self.config.with_overrides(changes, source)
        self._send(("set", dict(changes), source))

    def send_pointer(self) -> None:
        """Send the mouse's hand target when it changed."""
        target = tuple(float(v) for v in self.mouse.target)
        if target != self._sent:
            self._send(("pointer", target))
            self._sent = target

    def grab(self, name: str | None = None) -> None:
        """Ask the physics process's mouse driver to grasp `name` or the nearest apple in reach
        (after the hand's latest target)."""
        self.send_pointer()
        self._send(("grab", name, tuple(float(v) for v in self.mouse.target)))

    def pick(self, origin: np.ndarray, direction: np.ndarray, slack: float = 0.0) -> Pick | None:
        """The apple or body part a viewer's ray meets first in the latest snapshot (this side's
        world mirror, posed like it; at most once per snapshot)."""
        state = self.snapshot.state
        if self._posed is not state:
            self._world.pose_like(state)
            self._posed = state
        return self._world.pick(origin, direction, slack)

    def release(self) -> None:
        """Ask the physics process's mouse driver to let go (after the hand's latest target)."""
        self.send_pointer()
        self._send(("release",))

    def reset(self) -> None:
        """Ask the physics process to put the scene back as it started (R; not in a study)."""
        self._send(("reset",))

    def drain(self) -> list[Snapshot]:
        """Every snapshot received since the last drain."""
        out, self._pending = self._pending, []
        return out

    def _send(self, message: tuple[Any, ...]) -> None:
        try:
            self.conn.send(message)
        except (BrokenPipeError, ConnectionResetError, OSError) as exc:
            raise RuntimeError("the physics process ended unexpectedly") from exc

    def close(self) -> None:
        """Stop the physics process and release this side's world."""
        stop_child(self.conn, self.proc)
        self._physics.close()
        if self.device is not None:
            self.device.stop()  # after the physics: the loop's state goes stale, then it exits at zero force
