"""The kiosk's runtime in a physics process of its own, as `vcreature run` has it.

The child process owns everything that simulates and counts: the `KioskController` (idle
handling, resets, self-repair, counters, logs) around the runtime, and the `InputSwitch`
with the device loop the operator chose (a child of its own, so this process is no daemon).
It advances by wall time, in whole ticks with the mouse or step by step with a device (as
`sim._serve` does), runs the controller's frame after every batch (and at least
FRAME_EVERY_S while nothing ticks, so the operator's menu answers), and sends each snapshot
with the frame's `FrameResult`.  The window sends the mouse hand's target, grasps, key
presses and its input events.

What the window's process logs to the kiosk's logger goes to the child, which writes the
kiosk's rotating log files, so there is one writer.  The systemd watchdog is fed from the
window's frame loop (`KioskProcess.frame`), and only
while the child's messages keep coming: a hang of either process stops the pings.
"""

from __future__ import annotations

import logging
import signal
import time
from dataclasses import replace
from typing import Any

from app.config import load_config
from app.devices.mouse import MouseDriver
from app.kiosk.controller import FrameResult
from app.kiosk.idle import Input
from app.kiosk.inputs import InputSwitch
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.notify import Heartbeat, NullNotifier, watchdog_interval
from app.kiosk.operator import KeyPress
from app.window.sim import PACE_STEPS, PhysicsProcess, hand_message

log = logging.getLogger("vcreature.kiosk")

#: Wall seconds between controller frames while no tick runs (menus and captions stay live).
FRAME_EVERY_S = 1 / 60
#: The watchdog is fed only if the physics process was heard from within this many seconds.
CHILD_SILENT_S = 2.0


def _serve_kiosk(conn: Any, kiosk: KioskConfig, profile: str | None, profiles: list[str], devices: list[str],
                 device: str, verbose: bool) -> None:
    """The kiosk's physics process (see the module docstring)."""
    from app.kiosk.controller import open_controller

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the window's to handle
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # systemd stops the window, which stops this
    config = load_config(profile)
    mouse = MouseDriver(config.pointer.start)
    switch = InputSwitch(mouse, config.pointer)
    try:
        controller = open_controller(config, kiosk, inner=switch, profiles=profiles, devices=devices,
                                     echo_log=verbose, notifier=NullNotifier())
    except Exception as error:  # reported to the window, which raises it there
        conn.send(("error", f"{type(error).__name__}: {error}"))
        return
    try:
        switch.attach(controller.runtime)
        controller.device = switch.use(device)  # the first: a failure to start is logged
        controller.runtime.world.set_pointer_target(mouse.target)
        conn.send(("snap", controller.runtime.snapshot, 0))
        inputs: list[Input] = []
        last = last_frame = time.perf_counter()
        while True:
            while conn.poll():
                message = conn.recv()
                kind = message[0]
                if kind == "quit":
                    return
                if hand_message(message, mouse):
                    continue
                if kind == "key":
                    controller.key(message[1])
                elif kind == "inputs":
                    inputs += message[1]
                elif kind == "log":
                    log.log(message[1], "%s", message[2])
            now = time.perf_counter()
            dt, last = now - last, now
            ticks = controller.advance_steps(dt) if switch.paced else controller.advance(dt)
            if ticks or now - last_frame >= FRAME_EVERY_S:
                result = controller.frame(inputs + switch.events())
                inputs = []
                last_frame = now
                if result.rebuilt:
                    switch.attach(controller.runtime)
                if result.reset_done:
                    mouse.hold(controller.initial.pointer)
                if result.device is not None:
                    controller.device_started(switch.use(result.device))
                    result = replace(result, device=controller.device)
                conn.send(("snap", controller.runtime.snapshot, ticks))
                conn.send(("kiosk", result, switch.status, switch.using_device, tuple(controller.initial.pointer)))
            if switch.paced:
                time.sleep(controller.runtime.next_step_in(PACE_STEPS))
            elif not ticks:
                time.sleep(0.002)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        return  # the window went away
    finally:
        switch.close()
        controller.close()


class KioskProcess(PhysicsProcess):
    """The window's side of the kiosk's physics process: the sim interface `KioskApp` draws from."""

    def __init__(self, kiosk: KioskConfig, profile: str | None, profiles: list[str], devices: list[str],
                 device: str, notifier: NullNotifier, verbose: bool = False) -> None:
        config = load_config(profile)
        self.device_name = device
        self.using_device = False
        self.initial_pointer: tuple[float, ...] = tuple(config.pointer.start)
        self._results: list[FrameResult] = []
        self.heartbeat = Heartbeat(notifier, watchdog_interval(kiosk.watchdog.interval))
        self._heard = time.monotonic()
        self.device = None  # the device loop is the child's, not this process's
        self._spawn(_serve_kiosk, (kiosk, profile, list(profiles), list(devices), device, verbose), config,
                    MouseDriver(config.pointer.start), daemon=False)
        self._log_handler = ToChild(self)
        log.addHandler(self._log_handler)
        log.setLevel(logging.INFO)

    def advance(self, dt: float) -> int:
        """Take what the physics process sent; returns the ticks it ran."""
        before = len(self._pending)
        ticks = super().advance(dt)
        if len(self._pending) > before:
            self._heard = time.monotonic()
        return ticks

    def _on_message(self, message: tuple[Any, ...]) -> None:
        if message[0] == "kiosk":
            result, self.input_status, self.using_device, pointer = message[1:]
            self.initial_pointer = pointer
            if result.device is not None:
                self.device_name = result.device
            self._results.append(result)
            self._heard = time.monotonic()

    def key(self, press: KeyPress) -> None:
        """A key press, for the controller (every key is the kiosk's)."""
        self._send(("key", press))

    def frame(self, inputs: list[Input]) -> list[FrameResult]:
        """Hand over this frame's input events; the frame results that came since the last call.
        Feeds the watchdog while both this loop and the physics process are alive."""
        if inputs:
            self._send(("inputs", list(inputs)))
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
        """A kiosk never pauses."""

    def step(self) -> None:
        """A kiosk never single-steps."""

    def close(self) -> None:
        """Stop the physics process (it flushes the counters) and tell systemd we are stopping."""
        log.removeHandler(self._log_handler)
        self.heartbeat.notifier.stopping()
        super().close()
        self.heartbeat.notifier.close()


class ToChild(logging.Handler):
    """Sends this process's kiosk log records to the physics process, which writes the log files."""

    def __init__(self, sim: KioskProcess) -> None:
        super().__init__(logging.INFO)
        self.sim = sim

    def emit(self, record: logging.LogRecord) -> None:
        """Forward one record (dropped if the physics process is gone)."""
        try:
            self.sim._send(("log", record.levelno, f"window: {record.getMessage()}"))
        except RuntimeError:
            pass
