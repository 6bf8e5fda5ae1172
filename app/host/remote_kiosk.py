"""The kiosk's runtime in a physics process of its own, as `vcreature run` has it.

The child (`modes.KioskMode`) owns everything that simulates and counts: the `KioskController`
(idle handling, resets, self-repair, counters, logs) around the runtime, and the `InputSwitch`
with the device loop the operator chose (a child of its own, so that process is no daemon).
The window sends the mouse hand's target, grasps, key presses and its input events; the child
sends each snapshot with the controller's `FrameResult`.

What the window's process logs to the kiosk's logger goes to the child, which writes the
kiosk's rotating log files, so there is one writer.  The systemd watchdog is fed from the
window's frame loop (`RemoteKiosk.frame`), and only while the child's messages keep coming: a
hang of either process stops the pings.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence

from app.config import load_config
from app.devices.mouse import MouseDriver
from app.host.child import ChildGone
from app.host.messages import FromChild, Key, KioskFrame, LogLine, VisitorInputs
from app.host.modes import KioskMode
from app.host.remote import RemoteHost
from app.kiosk.controller import FrameResult
from app.kiosk.idle import Input
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.notify import Heartbeat, NullNotifier, watchdog_interval
from app.kiosk.operator import KeyPress

log = logging.getLogger("vcreature.kiosk")

#: The watchdog is fed only if the physics process was heard from within this many seconds.
CHILD_SILENT_S = 2.0


class RemoteKiosk(RemoteHost):
    """The window's side of the kiosk's physics process: the sim `KioskApp` draws from."""

    def __init__(self, kiosk: KioskConfig, profile: str | None, profiles: list[str], devices: list[str],
                 device: str, notifier: NullNotifier, verbose: bool = False) -> None:
        config = load_config(profile)
        self.device_name = device
        self.using_device = False
        self._initial_pointer: tuple[float, ...] = tuple(config.pointer.start)
        self._results: list[FrameResult] = []
        self.heartbeat = Heartbeat(notifier, watchdog_interval(kiosk.watchdog.interval))
        self._heard = time.monotonic()
        # The device loop is the child's, not this process's: no daemon, so it may start one.
        super().__init__(KioskMode, (kiosk, profile, list(profiles), list(devices), device, verbose), config,
                         MouseDriver(config.pointer.start), daemon=False)
        self._log_handler = LogToChild(self)
        log.addHandler(self._log_handler)
        log.setLevel(logging.INFO)

    def advance(self, dt: float) -> int:
        """Take what the physics process sent; returns the ticks it ran."""
        before = len(self._pending)
        ticks = super().advance(dt)
        if len(self._pending) > before:
            self._heard = time.monotonic()
        return ticks

    def take(self, message: FromChild) -> None:
        """The controller's frame result."""
        if isinstance(message, KioskFrame):
            self.input_status, self.using_device = message.input_status, message.using_device
            self._initial_pointer = message.initial_pointer
            if message.result.device is not None:
                self.device_name = message.result.device
            self._results.append(message.result)
            self._heard = time.monotonic()

    @property
    def initial_pointer(self) -> Sequence[float]:
        """Where a reset puts the hand (as the child last said)."""
        return self._initial_pointer

    def key(self, press: KeyPress) -> None:
        """A key press, for the controller (every key is the kiosk's)."""
        self.send(Key(press))

    def frame(self, inputs: list[Input]) -> list[FrameResult]:
        """Hand over this frame's input events; the frame results that came since the last call.
        Feeds the watchdog while both this loop and the physics process are alive."""
        if inputs:
            self.send(VisitorInputs(tuple(inputs)))
        results, self._results = self._results, []
        now = time.monotonic()
        if now - self._heard < CHILD_SILENT_S:
            self.heartbeat.ready("running")
            mode = results[-1].mode if results else "running"
            self.heartbeat.beat(now, mode)
        return results

    @property
    def mouse_drives(self) -> bool:
        """The mouse moves the hand (no device, or the device is away): the cursor is shown."""
        return not self.using_device

    def set_paused(self, paused: bool) -> None:
        """A kiosk never pauses: its controller decides what runs."""

    def step(self) -> None:
        """A kiosk never single-steps."""

    def close(self) -> None:
        """Stop the physics process (it flushes the counters) and tell systemd we are stopping."""
        log.removeHandler(self._log_handler)
        self.heartbeat.notifier.stopping()
        super().close()
        self.heartbeat.notifier.close()


class LogToChild(logging.Handler):
    """Sends this process's kiosk log records to the physics process, which writes the log files."""

    def __init__(self, sim: RemoteKiosk) -> None:
        super().__init__(logging.INFO)
        self.sim = sim

    def emit(self, record: logging.LogRecord) -> None:
        """Forward one record (dropped if the physics process is gone)."""
        try:
            self.sim.send(LogLine(record.levelno, f"window: {record.getMessage()}"))
        except ChildGone:
            pass
