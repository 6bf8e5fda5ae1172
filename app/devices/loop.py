"""The 1 kHz device loop, in a child process the app starts, owns and stops.

The child opens the device, polls it, evaluates the virtual coupling against the latest
pointer state the simulation published, passes the force through the safety filter and
sends it; it publishes the device pose, what it sent and its timing.  The two sides share
two blocks of doubles, each written by one side only under a seqlock (writer: odd counter,
data, even counter; reader: retry until the counter is even and unchanged), so neither side
ever waits on the other.  pybullet is never imported or called in the child.

`LoopCore.step` is one tick without the process or the timing, so tests drive it directly.
"""

from __future__ import annotations

import gc
import math
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.devices.base import Device, DeviceDisconnected, DeviceError, DeviceReading
from app.devices.choice import DeviceChoice
from app.devices.coupling import Coupling, CouplingSettings, CouplingState, Workspace
from app.devices.profiles import ButtonActions
from app.devices.safety import REASONS, ZERO, SafetyFilter, SafetySettings
from app.settings import rule


@dataclass(frozen=True)
class LoopSettings:
    """Rate of the device loop and how it waits and reconnects."""

    rate_hz: float = field(default=1000.0, metadata=rule(10.0, 10000.0))
    reopen_every: float = field(default=0.5, metadata=rule(0.01, 60.0))   # s between reopen tries
    spin: float = field(default=0.0002, metadata=rule(0.0, 0.01))         # s busy-waited before a tick
    stats_every: float = field(default=0.25, metadata=rule(0.01, 10.0))   # s between timing summaries
    window: int = field(default=2000, metadata=rule(10, 1000000))        # ticks the percentiles cover
    # SCHED_FIFO priority the loop asks for (0: none); granted to root or with an rtprio limit
    # (e.g. limits.conf "@audio - rtprio 20"), else the loop runs at normal priority.
    realtime_priority: int = field(default=10, metadata=rule(0, 99))
    # s busy-waited before a tick when real-time scheduling was granted: it wakes on time, so the
    # spin (a quarter of a core at 200 us) can be short and the CPU goes to the physics.
    realtime_spin: float = field(default=0.00005, metadata=rule(0.0, 0.01))


class Layout:
    """Named fields (name, size) in a flat block of doubles."""

    def __init__(self, fields: Sequence[tuple[str, int]]) -> None:
        self.slices: dict[str, slice] = {}
        self._scalars: dict[str, int] = {}  # one-number fields: their index (set without a slice)
        at = 0
        for name, size in fields:
            self.slices[name] = slice(at, at + size)
            if size == 1:
                self._scalars[name] = at
            at += size
        self.size = at

    def pack(self, values: dict[str, Any], into: np.ndarray) -> None:
        """Write the given fields into `into` (others are left as they are).  The device loop
        does it every tick, so a plain number goes in by index, the cheapest numpy write."""
        scalars, slices = self._scalars, self.slices
        for name, value in values.items():
            at = scalars.get(name)
            if at is not None and isinstance(value, (int, float)):
                into[at] = value
            else:
                into[slices[name]] = value

    def get(self, data: np.ndarray, name: str) -> np.ndarray:
        """One field's values."""
        return data[self.slices[name]]


class SeqBlock:
    """A block of doubles shared between processes, one writer, readers never block.

    Element 0 is the sequence counter.  This relies on stores becoming visible in program
    order, as they do on x86-64 (and in practice for these separate numpy copies elsewhere).
    """

    def __init__(self, layout: Layout, raw: Any = None) -> None:
        self.layout = layout
        self.raw = raw if raw is not None else mp.RawArray("d", layout.size + 1)
        self._array = np.frombuffer(self.raw, dtype=np.float64)
        self._data = self._array[1:]
        self._scratch = np.zeros(layout.size)

    def write(self, values: dict[str, Any]) -> None:
        """Publish fields (the rest keep their last values)."""
        self._array[0] += 1.0
        self.layout.pack(values, self._scratch)
        self._data[:] = self._scratch
        self._array[0] += 1.0

    def read(self, tries: int = 100) -> np.ndarray | None:
        """A consistent copy of the block, or None if never written (or no clean read in `tries`)."""
        for _ in range(tries):
            before = self._array[0]
            if before == 0.0:
                return None
            if int(before) % 2:
                continue
            data = self._data.copy()
            if self._array[0] == before:
                return data
        return None


STATE = Layout([("position", 3), ("velocity", 3), ("sim_time", 1), ("stamp", 1), ("paused", 1)])
OUT = Layout([
    ("started", 1), ("connected", 1), ("has_reading", 1), ("timestamp", 1), ("position", 3),
    ("orientation", 4), ("velocity", 3), ("buttons", 1), ("target", 3), ("target_velocity", 3),
    ("force", 3), ("reason", 1), ("level", 1), ("iterations", 1), ("rate_hz", 1), ("period_p50", 1),
    ("period_p99", 1), ("period_max", 1), ("age_p50", 1), ("age_p99", 1), ("overruns", 1),
    ("parsed", 1), ("dropped", 1), ("reconnects", 1), ("errors", 1), ("stopped", 1), ("realtime", 1),
    ("grasp", 1), ("target_orientation", 4), ("battery", 1),
])


@dataclass(frozen=True)
class LoopStats:
    """The loop's timing over its last `window` ticks (s), and its counters.

    age_*: how old the simulation's coupling state was when a tick used it; overruns: ticks
    that came more than 1.5 periods after the previous one.
    """

    iterations: int
    rate_hz: float
    period_p50: float
    period_p99: float
    period_max: float
    age_p50: float
    age_p99: float
    overruns: int
    parsed: int
    dropped: int
    reconnects: int
    errors: int
    realtime: bool = False   # the loop runs with real-time scheduling (LoopSettings.realtime_priority)


@dataclass(frozen=True)
class DeviceSample:
    """What the app reads from the loop: the latest pose (device frame and world), what was sent."""

    connected: bool
    reading: DeviceReading | None
    target: np.ndarray            # (3,) world position the device puts the pointer at
    target_velocity: np.ndarray   # (3,) world velocity of that point
    force: np.ndarray             # (3,) N the device was last sent (device frame)
    reason: str                   # the safety filter's state ("ok", "ramping", "stale", ...)
    level: float                  # the force ramp, 0..1
    stats: LoopStats
    stopped: bool
    grasp: bool = False           # the profile's grab button asks the hand to hold what is in reach
    battery: float = math.nan     # % charge a wireless device last reported (nan: none)
    target_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))  # (4,) world


class GraspButton:
    """The profile's grab button as a level, "hold the apple" or not: "hold" mode follows the
    button, "toggle" flips on each press."""

    def __init__(self, actions: ButtonActions) -> None:
        self.actions = actions
        self.wanted = False
        self._down = False

    def update(self, buttons: int) -> bool:
        """The grasp wanted after a reading with this button mask."""
        if self.actions.grab < 0:
            return False
        down = bool(buttons >> self.actions.grab & 1)
        if self.actions.mode == "hold":
            self.wanted = down
        elif down and not self._down:
            self.wanted = not self.wanted
        self._down = down
        return self.wanted

    def reset(self) -> None:
        """Let go (the device went away)."""
        self.wanted = self._down = False


class LoopCore:
    """One device-loop tick: reconnect if needed, poll, couple, filter, send."""

    def __init__(self, device: Device, workspace: Workspace | None = None,
                 coupling: CouplingSettings | None = None, safety: SafetySettings | None = None,
                 reopen_every: float = 0.5, buttons: ButtonActions | None = None) -> None:
        self.device = device
        self.grasp = GraspButton(buttons or ButtonActions(grab=-1))
        self.spec = device.spec
        self.workspace = workspace or Workspace()
        self.coupling = Coupling(coupling or CouplingSettings(), self.workspace, self.spec)
        self.safety = SafetyFilter(self.spec, safety or SafetySettings())
        self.reopen_every = reopen_every
        self.connected = False
        self.reading: DeviceReading | None = None
        self.force = ZERO
        self.state_age = math.nan
        self.next_open = -math.inf
        self.opens = 0
        self.errors = 0
        self.last_error = ""

    @property
    def reconnects(self) -> int:
        """Successful opens after the first."""
        return max(self.opens - 1, 0)

    def _send(self, force: np.ndarray, torque: np.ndarray) -> None:
        self.force = force
        self.device.set_wrench(force, torque)

    def _drop(self, now: float, error: BaseException) -> None:
        """Zero the force and close after a disconnect or an exception; reopen later."""
        fault = not isinstance(error, DeviceDisconnected)
        force, torque = self.safety.fault() if fault else self.safety.disconnected()
        if fault:
            self.errors += 1
        self.last_error = f"{type(error).__name__}: {error}"
        try:
            self._send(force, torque)
        except Exception:  # noqa: BLE001 - the device may be gone; zero was all there was to do
            self.force = ZERO
        try:
            self.device.close()
        except Exception:  # noqa: BLE001
            pass
        self.connected = False
        self.reading = None
        self.grasp.reset()
        self.next_open = now + self.reopen_every

    def step(self, now: float, state: CouplingState | None) -> None:
        """One tick at time `now` (monotonic s) with the latest simulation state (None: none yet)."""
        if not self.connected:
            if now < self.next_open:
                return
            try:
                self.device.open()
            except Exception as error:  # noqa: BLE001 - not there yet, or no permission: retry later
                self.errors += not isinstance(error, DeviceError)
                self.last_error = str(error)
                self.next_open = now + self.reopen_every
                return
            self.connected = True
            self.opens += 1
            self.safety.restart()
        try:
            reading = self.device.poll()
            if reading is not None:
                self.reading = reading
                self.grasp.update(reading.buttons)
            if not self.spec.has_force:
                return
            if self.reading is None or state is None:
                self.state_age = math.inf if state is None else now - state.stamp
                self._send(*self.safety.apply(ZERO, ZERO, now, state_age=None))
                return
            self.state_age = now - state.stamp
            force = self.coupling.device_force(self.reading, state)
            self._send(*self.safety.apply(force, ZERO, now, state_age=self.state_age, paused=state.paused))
        except Exception as error:  # noqa: BLE001 - any failure: zero force, then reopen
            self._drop(now, error)

    def shutdown(self) -> None:
        """Zero force and close (on exit)."""
        try:
            if self.connected:
                self._send(*self.safety.exit())
        finally:
            self.connected = False
            self.device.close()


def _state_from(block: SeqBlock) -> CouplingState | None:
    data = block.read()
    if data is None:
        return None
    get = STATE.get
    return CouplingState(get(data, "position").copy(), get(data, "velocity").copy(),
                         float(get(data, "sim_time")[0]), float(get(data, "stamp")[0]),
                         bool(get(data, "paused")[0]))


def _percentile(values: np.ndarray, q: float) -> float:
    finite = values[np.isfinite(values)]
    return float(np.percentile(finite, q)) if finite.size else math.nan


def raise_priority(priority: int) -> bool:
    """Ask for real-time scheduling (SCHED_FIFO at `priority`) for this process, so a busy machine
    does not delay its ticks; False (and normal scheduling) where it is not allowed."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:
        return False
    return True


def run_child(choice: DeviceChoice, workspace: Workspace, coupling: CouplingSettings, safety: SafetySettings,
              settings: LoopSettings, out_raw: Any, state_raw: Any, stop_raw: Any) -> None:
    """The child process: tick at `settings.rate_hz` until told to stop or the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the loop; Ctrl-C goes to it
    stop = np.frombuffer(stop_raw, dtype=np.int32)
    signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__(0, 1))
    out, state_block = SeqBlock(OUT, out_raw), SeqBlock(STATE, state_raw)
    core = LoopCore(choice.create(), workspace, coupling, safety, settings.reopen_every, choice.buttons)
    realtime = float(raise_priority(settings.realtime_priority))
    spin = settings.realtime_spin if realtime else settings.spin
    parent = mp.parent_process()
    period = 1.0 / settings.rate_hz
    periods = np.full(settings.window, np.nan)
    ages = np.full(settings.window, np.nan)
    stats = {"rate_hz": 0.0, "period_p50": math.nan, "period_p99": math.nan, "period_max": math.nan,
             "age_p50": math.nan, "age_p99": math.nan, "realtime": realtime}
    iterations = overruns = 0
    gc.collect()
    gc.freeze()  # what exists now is never scanned again: shorter collections in the loop
    start = last = next_tick = time.monotonic()
    next_stats = start + settings.stats_every
    out.write({"started": 1.0})
    state = None
    try:
        while not stop[0]:
            now = time.monotonic()
            # No clean read (the writer was preempted mid-write): the last state, its age honest.
            state = _state_from(state_block) or state
            core.step(now, state)
            if iterations:
                periods[iterations % settings.window] = now - last
                overruns += now - last > 1.5 * period
            ages[iterations % settings.window] = core.state_age if math.isfinite(core.state_age) else np.nan
            iterations += 1
            last = now
            if now >= next_stats:
                next_stats = now + settings.stats_every
                p = periods[np.isfinite(periods)]
                stats = {"rate_hz": 1.0 / float(np.mean(p)) if p.size else 0.0,
                         "period_p50": _percentile(p, 50), "period_p99": _percentile(p, 99),
                         "period_max": float(p.max()) if p.size else math.nan,
                         "age_p50": _percentile(ages, 50), "age_p99": _percentile(ages, 99),
                         "realtime": realtime}
                if parent is not None and not parent.is_alive():
                    break
            _publish(out, core, iterations, overruns, stats)
            next_tick += period
            after = time.monotonic()
            if after > next_tick + period:  # fell behind: skip the missed ticks, do not burst
                next_tick = after
            if next_tick - after > spin:
                time.sleep(next_tick - after - spin)
            while time.monotonic() < next_tick:
                pass
    finally:
        core.shutdown()
        _publish(out, core, iterations, overruns, stats, stopped=True)


def _publish(out: SeqBlock, core: LoopCore, iterations: int, overruns: int, stats: dict[str, float],
             stopped: bool = False) -> None:
    reading = core.reading
    counter = getattr(core.device, "counter", None)
    values: dict[str, Any] = {
        "started": 1.0, "connected": float(core.connected), "has_reading": float(reading is not None),
        "force": core.force, "reason": float(REASONS.index(core.safety.reason)), "level": core.safety.level,
        "iterations": iterations, "overruns": overruns, "reconnects": core.reconnects, "errors": core.errors,
        "parsed": counter.parsed if counter is not None else 0,
        "dropped": counter.dropped if counter is not None else 0,
        "stopped": float(stopped), "grasp": float(core.grasp.wanted),
        "battery": getattr(core.device, "battery", math.nan), **stats,
    }
    if reading is not None:
        target, target_velocity = core.coupling.target(reading)
        values.update(timestamp=reading.timestamp, position=reading.position, orientation=reading.orientation,
                      velocity=reading.velocity, buttons=reading.buttons, target=target,
                      target_velocity=target_velocity)
        if core.spec.has_rotation:
            values["target_orientation"] = core.workspace.orientation_to_world(reading.orientation)
    out.write(values)


class DeviceLink:
    """The simulation's side of the loop's shared state: publish the pointer, read the device.

    It holds only the two shared blocks, so it can be handed to a child process when that
    process is started (the physics process), which then publishes from where pybullet runs.
    """

    def __init__(self, out_raw: Any, state_raw: Any) -> None:
        self._out = SeqBlock(OUT, out_raw)
        self._state = SeqBlock(STATE, state_raw)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle the shared blocks themselves (only while starting a process), not copies of them."""
        return DeviceLink, (self._out.raw, self._state.raw)

    def publish_state(self, position: Sequence[float], velocity: Sequence[float], sim_time: float,
                      paused: bool = False) -> None:
        """The pointer body's state, for the coupling; call after every physics step."""
        self._state.write({"position": position, "velocity": velocity, "sim_time": sim_time,
                           "stamp": time.monotonic(), "paused": float(paused)})

    def latest(self) -> DeviceSample | None:
        """The loop's latest publication, or None before its first."""
        data = self._out.read()
        if data is None:
            return None
        get = OUT.get
        scalar = lambda name: float(get(data, name)[0])  # noqa: E731
        reading = None
        if scalar("has_reading"):
            reading = DeviceReading.make(get(data, "position"), get(data, "orientation"),
                                         get(data, "velocity"), int(scalar("buttons")), scalar("timestamp"))
        stats = LoopStats(int(scalar("iterations")), scalar("rate_hz"), scalar("period_p50"),
                          scalar("period_p99"), scalar("period_max"), scalar("age_p50"), scalar("age_p99"),
                          int(scalar("overruns")), int(scalar("parsed")), int(scalar("dropped")),
                          int(scalar("reconnects")), int(scalar("errors")), bool(scalar("realtime")))
        return DeviceSample(bool(scalar("connected")), reading, get(data, "target").copy(),
                            get(data, "target_velocity").copy(), get(data, "force").copy(),
                            REASONS[int(scalar("reason"))], scalar("level"), stats, bool(scalar("stopped")),
                            grasp=bool(scalar("grasp")),
                            target_orientation=get(data, "target_orientation").copy(), battery=scalar("battery"))


class DeviceLoop:
    """The app's handle on the device loop: start it, publish the pointer state, read the device.

    Usage: `loop = DeviceLoop(choice, workspace, coupling); loop.start()`; every physics step
    `loop.publish_state(pointer_pos, pointer_vel, sim_time, paused)`; each frame or control
    tick `sample = loop.latest()` and, while `sample.connected`, drive the hand to
    `sample.target` (else fall back to the mouse); at exit `loop.stop()`.
    """

    def __init__(self, choice: DeviceChoice, workspace: Workspace | None = None,
                 coupling: CouplingSettings | None = None, safety: SafetySettings | None = None,
                 settings: LoopSettings | None = None, start_method: str = "spawn") -> None:
        self.choice, self.workspace = choice, workspace or Workspace()
        self.coupling, self.safety = coupling or CouplingSettings(), safety or SafetySettings()
        self.settings = settings or LoopSettings()
        self._context = mp.get_context(start_method)
        self._out = SeqBlock(OUT, self._context.RawArray("d", OUT.size + 1))
        self._state = SeqBlock(STATE, self._context.RawArray("d", STATE.size + 1))
        self._stop = self._context.RawArray("i", 1)
        self._link = DeviceLink(self._out.raw, self._state.raw)
        self._process: Any = None

    def start(self, timeout: float = 20.0) -> None:
        """Start the child and wait until it runs (DeviceError if it dies or does not start)."""
        if self._process is not None:
            raise DeviceError("the device loop is already running")
        self._stop[0] = 0
        self._process = self._context.Process(
            target=run_child, name="vcreature-device-loop", daemon=True,
            args=(self.choice, self.workspace, self.coupling, self.safety, self.settings,
                  self._out.raw, self._state.raw, self._stop))
        self._process.start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            data = self._out.read()
            if data is not None and OUT.get(data, "started")[0]:
                return
            if not self._process.is_alive():
                break
            time.sleep(0.01)
        code = self._process.exitcode
        self.stop()
        raise DeviceError(f"the device loop did not start (exit code {code})")

    @property
    def running(self) -> bool:
        """Whether the child is alive."""
        return self._process is not None and self._process.is_alive()

    @property
    def link(self) -> DeviceLink:
        """The shared-state handle, to pass to the process that runs the simulation."""
        return self._link

    def publish_state(self, position: Sequence[float], velocity: Sequence[float], sim_time: float,
                      paused: bool = False) -> None:
        """The pointer body's state, for the coupling; call after every physics step."""
        self._link.publish_state(position, velocity, sim_time, paused)

    def latest(self) -> DeviceSample | None:
        """The loop's latest publication, or None before its first."""
        return self._link.latest()

    def stop(self, timeout: float = 2.0) -> int | None:
        """Stop the child (it sends zero force and closes the device); its exit code."""
        process, self._process = self._process, None
        if process is None:
            return None
        self._stop[0] = 1
        process.join(timeout)
        if process.is_alive():
            process.terminate()
            process.join(timeout)
        return process.exitcode

    def __enter__(self) -> DeviceLoop:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def measure(seconds: float = 2.0, choice: DeviceChoice | None = None, settings: LoopSettings | None = None,
            publish_hz: float = 1000.0) -> LoopStats:
    """Run the loop for `seconds` with a stand-in simulation publishing a pointer that follows
    the device at `publish_hz`, and return the loop's timing (a benchmark of this machine)."""
    from app.devices.choice import SIMULATED_CHOICE

    loop = DeviceLoop(choice or SIMULATED_CHOICE, settings=settings)
    loop.start()
    try:
        end = time.monotonic() + seconds
        sim_time = 0.0
        while time.monotonic() < end:
            sample = loop.latest()
            target = sample.target if sample is not None else np.zeros(3)
            loop.publish_state(target, np.zeros(3), sim_time)
            sim_time += 1.0 / publish_hz
            time.sleep(1.0 / publish_hz)
        sample = loop.latest()
    finally:
        loop.stop()
    if sample is None:
        raise DeviceError("the device loop published nothing")
    return sample.stats


if __name__ == "__main__":
    stats = measure()
    print(f"device loop: {stats.rate_hz:.0f} Hz over {stats.iterations} ticks, period p50 "
          f"{stats.period_p50 * 1e3:.3f} ms, p99 {stats.period_p99 * 1e3:.3f} ms, max "
          f"{stats.period_max * 1e3:.3f} ms, overruns {stats.overruns}; coupling state age p50 "
          f"{stats.age_p50 * 1e3:.3f} ms, p99 {stats.age_p99 * 1e3:.3f} ms")
