"""What a host process runs (`serve.serve`): the exhibit, the kiosk controller, or a replay.

`ExhibitMode` is `vcreature run` and the windowed `vcreature study`: the runtime advanced by
wall time in whole ticks, or, with a device link, step by step against the wall clock (sleeping
until the next PACE_STEPS steps are due) with a `DeviceDriver` that hands the device loop the
hand's state after every step; with a study, a `LiveStudy` logs every tick and halts the
runtime at the protocol's end.  `KioskMode` runs the `KioskController` (idle handling, resets,
self-repair, counters, logs) around its runtime with the visitor's `InputSwitch`, its frame
after every batch of ticks (and at least FRAME_EVERY_S while nothing ticks, so the operator's
menu answers).  `ReplayMode` re-simulates a recorded session as fast as it runs and sends
every tick's packed snapshot in batches.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from app.config import load_config
from app.devices.base import DeviceSpec
from app.devices.driver import DeviceDriver
from app.devices.loop import DeviceLink, raise_priority
from app.devices.mouse import MouseDriver
from app.host.messages import (
    EndStudy,
    FromChild,
    Grab,
    HandTarget,
    InputStatus,
    Key,
    KioskFrame,
    LogLine,
    Mark,
    Pause,
    Release,
    ReplayConfig,
    ReplayDone,
    ReplayTicks,
    Reset,
    Snap,
    Step,
    StopStudy,
    StudyUpdate,
    ToChild,
    Tune,
    VisitorInputs,
)
from app.kiosk.idle import Input
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.notify import NullNotifier
from app.kiosk.scene_reset import ResettableDriver
from app.runtime import Runtime
from app.study.live import LiveStudy, NoStudy, StudySpec, worth_sending

log = logging.getLogger("vcreature.kiosk")

#: With a device, the runtime runs the steps it owes in chunks of this many (0.5 ms at 2 kHz):
#: the device loop's 1 kHz reads a coupling state at most a step old.
PACE_STEPS = 1
#: Wall seconds between kiosk controller frames while no tick runs (menus and captions stay live).
FRAME_EVERY_S = 1 / 60
#: Sleep while nothing is due (paused, a finished session or replay, no tick owed yet).
IDLE_SLEEP_S = 0.002
#: Sleep of a replay that has sent everything, until the window says Quit.
DONE_SLEEP_S = 0.05
#: Ticks a replay sends per message: few wake-ups on both sides, under 0.2 s of lag.
BATCH_TICKS = 10
#: A replay keeps at most this many ticks' snapshots (~5 kB each, ~200 MB: an hour at 50 Hz);
#: longer sessions keep every n-th tick, so seeking lands on the nearest one kept.
MAX_KEPT_TICKS = 36_000


def apply_hand(message: ToChild, mouse: MouseDriver) -> bool:
    """Apply a window's hand message (target, grab, release) to the child's mouse driver; False
    for any other message."""
    if isinstance(message, HandTarget):
        mouse.target = np.asarray(message.target, dtype=float)
    elif isinstance(message, Grab):
        mouse.grab(message.name, message.target)
    elif isinstance(message, Release):
        mouse.release()
    else:
        return False
    return True


class ExhibitMode:
    """The exhibit's runtime (see the module docstring); a device `link` and `spec` pace it step by
    step, at real-time `priority` when that is not 0; `study` runs a session with it."""

    ignore_sigterm = False

    def __init__(self, profile: str | None, link: DeviceLink | None = None, spec: DeviceSpec | None = None,
                 priority: int = 0, study: StudySpec | None = None) -> None:
        self.study: LiveStudy | NoStudy = NoStudy()
        try:
            if study is not None:
                self.study = LiveStudy(study)
            config = self.study.config if isinstance(self.study, LiveStudy) else load_config(profile)
            self.mouse = MouseDriver(config.pointer.start)
            self.driver = DeviceDriver(link, self.mouse, spec) if link is not None and spec is not None else None
            hand = self.driver or self.mouse
            self.runtime = self.study.build_runtime(hand) if isinstance(self.study, LiveStudy) \
                else Runtime(config, None, ResettableDriver(hand, self.mouse))
        except Exception as error:
            self.study.close(f"stopped by an error ({error})")
            raise
        if self.driver is not None:
            raise_priority(priority)
            self.driver.attach(self.runtime.world, self.runtime.clock)
        self.runtime.world.set_pointer_target(self.mouse.target)
        self.paused = False
        self.status = self.driver.status if self.driver is not None else self.mouse.device
        self.reported = self.study.status()
        self._wait = 0.0

    def opening(self) -> list[FromChild]:
        """The first snapshot, what drives the hand, the session's status."""
        return [Snap(self.runtime.snapshot, 0), InputStatus(self.status), StudyUpdate(self.reported)]

    def handle(self, message: ToChild) -> list[FromChild]:
        """The hand, tuning, pause and steps, R, and the session's requests."""
        study, runtime = self.study, self.runtime
        if apply_hand(message, self.mouse):
            return []
        if isinstance(message, Tune):
            study.reconfigure(runtime, message.changes, message.source)
        elif isinstance(message, Pause):
            self.paused = message.paused
            study.set_paused(self.paused)
            if self.driver is not None:
                self.driver.set_paused(self.paused)
        elif isinstance(message, Step) and self.paused and not study.finished:
            return [Snap(runtime.tick(), 1)]
        elif isinstance(message, Reset) and isinstance(runtime.driver, ResettableDriver):
            runtime.driver.ask()
        elif isinstance(message, Mark):
            study.mark(message.text)
        elif isinstance(message, StopStudy):
            study.stop()
        elif isinstance(message, EndStudy):
            study.close(message.reason)
        return []

    def run(self, dt: float) -> list[FromChild]:
        """The ticks `dt` owes (none while paused or once the session ended), the session's news."""
        out: list[FromChild] = []
        current = self.study.status()
        if worth_sending(self.reported, current):
            out.append(StudyUpdate(current))
            self.reported = current
        stopped = self.paused or self.study.finished
        driver = self.driver
        if driver is None:
            ticks = 0 if stopped else self.runtime.advance(dt)
            self._wait = 0.0 if ticks else IDLE_SLEEP_S
        else:
            if stopped:
                driver.publish_paused()
                ticks = 0
            else:
                ticks = self.runtime.advance_steps(dt)
            self._wait = IDLE_SLEEP_S if stopped else self.runtime.next_step_in(PACE_STEPS)
        if ticks:
            out.append(Snap(self.runtime.snapshot, ticks))
            if driver is not None and driver.status != self.status:
                self.status = driver.status
                out.append(InputStatus(self.status))
        return out

    def pause(self) -> float:
        """Until the next steps are due (with a device), a little while idle, else none."""
        return self._wait

    def close(self) -> None:
        """End the session (if still open) and release the physics client."""
        self.study.close()
        self.runtime.close()


class KioskMode:
    """The kiosk controller around its runtime, with the input device the operator chose (a
    child of this process: a kiosk's host process is no daemon)."""

    ignore_sigterm = True  # systemd stops the window, which stops this

    def __init__(self, kiosk: KioskConfig, profile: str | None, profiles: list[str], devices: list[str],
                 device: str, verbose: bool) -> None:
        from app.kiosk.controller import open_controller
        from app.kiosk.inputs import InputSwitch

        config = load_config(profile)
        self.mouse = MouseDriver(config.pointer.start)
        self.switch = InputSwitch(self.mouse, config.pointer)
        self.controller = open_controller(config, kiosk, inner=self.switch, profiles=profiles, devices=devices,
                                          echo_log=verbose, notifier=NullNotifier())
        self.first_device = device
        self.inputs: list[Input] = []
        self.last_frame = time.perf_counter()
        self._wait = 0.0

    def opening(self) -> list[FromChild]:
        """Attach the input switch, start the first device (a failure to start is logged)."""
        controller = self.controller
        self.switch.attach(controller.runtime)
        controller.device = self.switch.use(self.first_device)
        controller.runtime.world.set_pointer_target(self.mouse.target)
        return [Snap(controller.runtime.snapshot, 0)]

    def handle(self, message: ToChild) -> list[FromChild]:
        """The hand, key presses, visitors' input events, the window's log records."""
        if apply_hand(message, self.mouse):
            return []
        if isinstance(message, Key):
            self.controller.key(message.press)
        elif isinstance(message, VisitorInputs):
            self.inputs += message.inputs
        elif isinstance(message, LogLine):
            log.log(message.level, "%s", message.text)
        return []

    def run(self, dt: float) -> list[FromChild]:
        """The controller's protected advance, then its frame after ticks (or every FRAME_EVERY_S)."""
        controller, switch = self.controller, self.switch
        now = time.perf_counter()
        ticks = controller.advance_steps(dt) if switch.paced else controller.advance(dt)
        out: list[FromChild] = []
        if ticks or now - self.last_frame >= FRAME_EVERY_S:
            result = controller.frame(self.inputs + switch.events())
            self.inputs = []
            self.last_frame = now
            if result.rebuilt:
                switch.attach(controller.runtime)
            if result.reset_done:
                self.mouse.hold(controller.initial.pointer)
            if result.device is not None:
                controller.device_started(switch.use(result.device))
                result = replace(result, device=controller.device)
            out += [Snap(controller.runtime.snapshot, ticks),
                    KioskFrame(result, switch.status, switch.using_device, tuple(controller.initial.pointer))]
        if switch.paced:
            self._wait = controller.runtime.next_step_in(PACE_STEPS)
        else:
            self._wait = 0.0 if ticks else IDLE_SLEEP_S
        return out

    def pause(self) -> float:
        """Until the next steps are due (with a device), a little while idle, else none."""
        return self._wait

    def close(self) -> None:
        """Stop the device loop, then the controller (it flushes the counters)."""
        self.switch.close()
        self.controller.close()


class ReplayMode:
    """A recorded session re-simulated as fast as it runs, every kept tick sent packed."""

    ignore_sigterm = False

    def __init__(self, session: str) -> None:
        from app.study.replay import Replay

        self.replay = Replay.open(session)
        self.stride = max(1, -(-self.replay.ticks // MAX_KEPT_TICKS))
        self.config = self.replay.setup.config
        self.ticks = self.replay.run(start=True)
        self.done = False

    def opening(self) -> list[FromChild]:
        """Nothing before the first batch."""
        return []

    def handle(self, message: ToChild) -> list[FromChild]:
        """A replay takes no requests but Quit."""
        return []

    def run(self, dt: float) -> list[FromChild]:
        """The next batch of ticks (with the config changes among them); once all are sent, Done."""
        from app.study.player import pack

        if self.done:
            return []
        out: list[FromChild] = []
        batch: list[tuple[int, bytes]] = []
        last = self.replay.ticks
        for k, runtime, snapshot in self.ticks:
            if runtime.config is not self.config:
                self.config = runtime.config
                out.append(ReplayConfig(k, self.config.to_dict()))
            if k % self.stride == 0 or k == last:
                batch.append((k, pack(snapshot)))
            if len(batch) >= BATCH_TICKS or k == last:
                out.append(ReplayTicks(tuple(batch)))
                return out
        self.done = True
        return [*out, ReplayDone(last)]

    def pause(self) -> float:
        """None while re-simulating; a while once done."""
        return DONE_SLEEP_S if self.done else 0.0

    def close(self) -> None:
        """Release the replay's runtime."""
        self.ticks.close()
