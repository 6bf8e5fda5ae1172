"""The R key of `vcreature run`: put the scene back the way it started, as the kiosk does.

`ResettableDriver` wraps the hand's driver in the kiosk's `KioskDriver`, so a request runs the
kiosk's own `SceneReset` (apples and hand glide home, the body relaxes; config/kiosk.toml's
`idle.blend` and `idle.settle`), restores the config keys it changed, and hands the hand back
to the visitor at its start position once everything is home.  Studies do not get it: every
input of a session is logged, and a reset is none of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from app.devices.mouse import MouseDriver
from app.kiosk.controller import KioskDriver
from app.kiosk.kiosk_config import KIOSK_PROFILE, kiosk_from_dict
from app.kiosk.reset import InitialScene, SceneReset
from app.runtime import Driver
from app.settings import read_toml
from app.world.scene import World


class ResettableDriver:
    """A Driver: `inner` drives the hand, except while a scene reset asked for by `ask` runs."""

    def __init__(self, inner: Driver, mouse: MouseDriver) -> None:
        self.kiosk = KioskDriver(inner)
        self.mouse = mouse
        idle = kiosk_from_dict(read_toml(KIOSK_PROFILE), str(KIOSK_PROFILE)).idle
        self.blend, self.settle = idle.blend, idle.settle
        self.initial: InitialScene | None = None
        self._asked = False
        self.resets = 0  # finished resets

    @property
    def inner(self) -> Driver:
        """The visitor's driver."""
        return self.kiosk.inner

    @property
    def resetting(self) -> bool:
        """Whether a reset was asked for and is not finished."""
        return self._asked or self.kiosk.reset is not None

    def ask(self) -> None:
        """Start a reset at the next tick (none if one is running)."""
        if self.kiosk.reset is None:
            self._asked = True

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Capture the start-up scene at the first tick; start, run and finish a reset; else drive."""
        if self.initial is None:
            self.initial = InitialScene.capture(world.read_state(t, 0))
        if self._asked:
            self._asked = False
            self.kiosk.reset = SceneReset(self.initial, self.blend, self.settle)
        reset = self.kiosk.reset
        if reset is not None and reset.holding:
            reset.finish(world)
            self.kiosk.reset = None
            self.mouse.hold(self.initial.pointer)
            self.resets += 1
        return self.kiosk.before_tick(t, world, rng)
