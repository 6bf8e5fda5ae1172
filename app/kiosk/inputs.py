"""The kiosk's input device, switchable while it runs: the mouse, or a device with its loop.

`InputSwitch` is the visitor's driver inside the kiosk's `KioskDriver`, in the process where
the runtime runs.  `use(name)` stops the running device loop (its device gets zero force) and
starts the one for `name` (a HID profile, `simulated`, `auto`), whose `DeviceDriver` falls back
to the mouse while the device is away; `mouse` runs no loop.  `events()` turns the driver's
status changes into the kiosk's `device_lost` / `device_found` inputs, which the counters
count.  The process that owns an `InputSwitch` must be allowed children (a device loop is one).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.devices.base import DeviceError
from app.devices.choice import choose_device
from app.devices.driver import LOST, DeviceDriver, start_device_loop
from app.devices.loop import DeviceLoop
from app.devices.mouse import MouseDriver
from app.kiosk.idle import Input
from app.runtime import Runtime
from app.world.scene import World, no_observer

log = logging.getLogger("vcreature.kiosk")


class InputSwitch:
    """The mouse, or the chosen device (the mouse its fallback), as the runtime's visitor driver."""

    def __init__(self, mouse: MouseDriver, pointer: Any) -> None:
        self.mouse = mouse
        self.pointer = pointer          # config.pointer: the device coupling's spring is the hand's
        self.name = "mouse"
        self.loop: DeviceLoop | None = None
        self.device: DeviceDriver | None = None
        self._runtime: Runtime | None = None
        self._was_driving = False

    def use(self, name: str) -> str:
        """Switch to the device `name`; returns the name in use (still the old one if it cannot start)."""
        if name == self.name:
            return name
        try:
            choice = choose_device(name)
            loop = start_device_loop(choice, self.pointer) if choice.uses_loop else None
        except DeviceError as error:
            log.error("input device %s not started: %s", name, error)
            return self.name
        self._stop_loop()
        self.loop, self.name = loop, name
        self.device = DeviceDriver(loop, self.mouse, choice.spec) if loop is not None else None
        self._was_driving = False
        if self._runtime is not None:
            self.attach(self._runtime)
        log.info("input device now %s", name)
        return name

    def attach(self, runtime: Runtime) -> None:
        """Publish the hand's state from `runtime`'s world to the device loop (again after a rebuild)."""
        self._runtime = runtime
        if self.device is not None:
            self.device.attach(runtime.world, runtime.clock)
        else:
            runtime.world.step_observer = no_observer

    @property
    def paced(self) -> bool:
        """A device loop needs the physics stepped against the wall clock, not in whole ticks."""
        return self.device is not None

    @property
    def using_device(self) -> bool:
        """The device, not the mouse, moves the hand now."""
        return self.device is not None and self.device.using_device

    @property
    def status(self) -> str:
        """What drives the hand, for the status line."""
        return self.device.status if self.device is not None else self.mouse.device

    def set_paused(self, paused: bool) -> None:
        """Tell the device loop the simulation stands still (it sends no force then)."""
        if self.device is not None:
            self.device.set_paused(paused)

    def publish_paused(self) -> None:
        """Keep the loop's state fresh while nothing steps."""
        if self.device is not None:
            self.device.publish_paused()

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """The device's target for the hand while it is connected, else the mouse's."""
        return (self.device or self.mouse).before_tick(t, world, rng)

    def events(self) -> list[Input]:
        """`device_found` / `device_lost` when the device starts or stops driving the hand (its
        motion itself counts as interaction through the hand's target, like the mouse's)."""
        if self.device is None:
            return []
        driving = self.device.using_device
        out = []
        if driving and not self._was_driving:
            out.append(Input("device_found", self.name))
        elif not driving and self._was_driving and self.device.status == LOST:
            out.append(Input("device_lost", self.name))
        self._was_driving = driving
        return out

    def _stop_loop(self) -> None:
        if self.loop is not None:
            self.loop.stop()
        self.loop, self.device = None, None

    def close(self) -> None:
        """Stop the device loop (zero force first)."""
        self._stop_loop()

