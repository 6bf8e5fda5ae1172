"""Sims in the window's own process: advanced by the window's loop (tests, screenshots, videos,
`--physics inline`).

`LocalSim` is the exhibit's runtime (tunable, R resets it); `LocalStudySim` the same with a
study session logging every tick (tuning goes in as a logged input, no reset); `LocalKiosk`
the kiosk controller's (replaceable) runtime with the visitor's `InputSwitch`; `PlaybackSim`
shows snapshots it does not simulate (a replay's, a video's).  With a device loop, the runtime
runs step by step (`Runtime.advance_steps`) and its `DeviceDriver` publishes the hand's state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from app.config import Config
from app.devices.driver import DeviceDriver
from app.devices.loop import DeviceLoop
from app.devices.mouse import MouseDriver
from app.kiosk.controller import FrameResult, KioskController
from app.kiosk.idle import Input
from app.kiosk.inputs import InputSwitch
from app.kiosk.operator import KeyPress
from app.kiosk.scene_reset import ResettableDriver
from app.runtime import Runtime, Snapshot
from app.study.live import LiveStudy
from app.world.body import Creature
from app.world.scene import Pick


class LocalHost:
    """What every local sim shares: a runtime in this process, the mouse's hand, and a device
    loop (`device`) whose `driver` is the runtime's (found inside a ResettableDriver if not given)."""

    def __init__(self, runtime: Runtime, mouse: MouseDriver, device: DeviceLoop | None = None,
                 driver: DeviceDriver | None = None) -> None:
        self._runtime = runtime
        self.mouse = mouse
        self.device = device
        if driver is None:
            outer = runtime.driver
            inner = outer.inner if isinstance(outer, ResettableDriver) else outer
            driver = inner if isinstance(inner, DeviceDriver) else None
        self.driver = driver
        if driver is not None:
            driver.attach(runtime.world, runtime.clock)
        self.paused = False
        self._last_t = -1.0

    @property
    def runtime(self) -> Runtime:
        """The runtime this sim advances."""
        return self._runtime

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
        """Run the ticks `dt` of wall time owes (none while paused or once the runtime halted);
        step by step with a device."""
        if self.paused or self.runtime.halted is not None:
            if self.driver is not None:
                self.driver.publish_paused()
            return 0
        return self.runtime.advance_steps(dt) if self.driver is not None else self.runtime.advance(dt)

    def step(self) -> None:
        """One control tick (while paused; none once halted)."""
        self.runtime.tick()

    def set_paused(self, paused: bool) -> None:
        """Stop or restart time."""
        self.paused = paused
        if self.driver is not None:
            self.driver.set_paused(paused)

    def send_pointer(self) -> None:
        """The mouse driver is the runtime's own driver: nothing to send."""

    def grab(self, name: str | None = None) -> None:
        """Ask the mouse driver to grasp `name` (or the nearest apple in reach) from its next tick."""
        self.mouse.grab(name)

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Ask the mouse driver to let go at its next tick, with `velocity` (3,) m/s from timed
        input (None: from its last ticks)."""
        self.mouse.release(velocity)

    def pick(self, origin: np.ndarray, direction: np.ndarray, slack: float = 0.0) -> Pick | None:
        """The apple or body part a viewer's ray meets first in the world as it is now."""
        return self.runtime.world.pick(origin, direction, slack)

    def drain(self) -> list[Snapshot]:
        """The snapshot, once per new simulated time."""
        snap = self.runtime.snapshot
        if snap.state.t == self._last_t:
            return []
        self._last_t = snap.state.t
        return [snap]

    def close(self) -> None:
        """Release the physics client and stop the device loop (zero force)."""
        self.runtime.close()
        if self.device is not None:
            self.device.stop()


class LocalSim(LocalHost):
    """The exhibit's runtime in this process: tunable live, and R puts its scene back (when its
    driver is a ResettableDriver, as `start.local_sim` builds it)."""

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys live."""
        self.runtime.reconfigure(changes, source)

    def reset(self) -> None:
        """Ask for the scene to be put back as it started."""
        if isinstance(self.runtime.driver, ResettableDriver):
            self.runtime.driver.ask()


class LocalStudySim(LocalHost):
    """A study session's runtime in this process (`study` built it, and logs every tick)."""

    def __init__(self, study: LiveStudy, runtime: Runtime, mouse: MouseDriver, device: DeviceLoop | None = None,
                 driver: DeviceDriver | None = None) -> None:
        super().__init__(runtime, mouse, device, driver)
        self.study = study

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Tuning, checked now and applied as a logged input of the next tick."""
        self.study.reconfigure(self.runtime, changes, source)

    def set_paused(self, paused: bool) -> None:
        """Stop or restart time; the session logs it."""
        super().set_paused(paused)
        self.study.set_paused(paused)

    def close(self) -> None:
        """End the session (if still open), then release the runtime and the device loop."""
        self.study.close()
        super().close()


class LocalKiosk(LocalHost):
    """The kiosk controller's runtime in this process, which the controller may rebuild, with the
    visitor's `InputSwitch` (mouse or device)."""

    def __init__(self, controller: KioskController, switch: InputSwitch) -> None:
        super().__init__(controller.runtime, switch.mouse)
        self.controller = controller
        self.switch = switch
        self.attach()
        self.device_name = controller.device = switch.use(controller.device)

    def attach(self) -> None:
        """Let the (new) runtime's world show the mouse hand's target and feed the device loop."""
        self.controller.runtime.world.set_pointer_target(self.mouse.target)
        self.switch.attach(self.controller.runtime)

    @property
    def runtime(self) -> Runtime:
        """The controller's runtime now."""
        return self.controller.runtime

    @property
    def input_status(self) -> str:
        """What drives the hand."""
        return self.switch.status

    @property
    def mouse_drives(self) -> bool:
        """The mouse moves the hand (no device, or the device is away): the cursor is shown."""
        return not self.switch.using_device

    @property
    def initial_pointer(self) -> Sequence[float]:
        """Where a reset puts the hand."""
        return self.controller.initial.pointer

    def advance(self, dt: float) -> int:
        """The controller's protected advance (step by step with a device)."""
        return self.controller.advance_steps(dt) if self.switch.paced else self.controller.advance(dt)

    def key(self, press: KeyPress) -> None:
        """A key press, for the controller."""
        self.controller.key(press)

    def frame(self, inputs: list[Input]) -> list[FrameResult]:
        """The controller's frame; a rebuilt runtime is attached, a chosen device started."""
        result = self.controller.frame(inputs + self.switch.events())
        if result.rebuilt:
            self.attach()
        if result.device is not None:
            self.controller.device_started(self.switch.use(result.device))
            self.device_name = self.controller.device
            result = replace(result, device=self.device_name)
        return [result]

    def step(self) -> None:
        """One protected control tick."""
        self.controller.tick()

    def set_paused(self, paused: bool) -> None:
        """A kiosk never pauses: its controller decides what runs."""

    def close(self) -> None:
        """Stop the device loop; the controller owns the runtime and closes it."""
        self.switch.close()


class PlaybackSim:
    """The sim of a window that shows snapshots it does not simulate: the creature of a world built
    like the recorded session's (never stepped), no hand to drive, no tuning."""

    input_status = "replay"

    def __init__(self, config: Config, objects: Any, snapshot: Snapshot) -> None:
        from app.physics import Physics
        from app.world.body import load_body_spec
        from app.world.scene import World

        self.config = config
        self.mouse = MouseDriver(config.pointer.start)  # moved by the window, drives nothing
        self._physics = Physics(config.physics.dt, config.physics.solver_iterations)
        self._world = World(self._physics, config, load_body_spec(), objects)
        self.snapshot = snapshot
        self.paused = False

    @property
    def creature(self) -> Creature:
        """The creature (for the renderer)."""
        return self._world.creature

    def advance(self, dt: float) -> int:
        """Nothing moves by itself."""
        return 0

    def step(self) -> None:
        """Nothing to step."""

    def set_paused(self, paused: bool) -> None:
        """Remember it."""
        self.paused = paused

    def send_pointer(self) -> None:
        """No hand to move."""

    def grab(self, name: str | None = None) -> None:
        """No hand to grasp with."""

    def pick(self, origin: Any, direction: Any, slack: float = 0.0) -> None:
        """A recording's apples are not for taking: nothing is picked."""
        return None

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """No hand to let go."""

    def drain(self) -> list[Snapshot]:
        """No new snapshots of its own."""
        return []

    def close(self) -> None:
        """Release this side's world."""
        self._physics.close()
