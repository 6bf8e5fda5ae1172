"""A simulated haptic device: a handle with mass, moved by a scripted hand and by the force the
device loop sends, integrated at 1 kHz.  It runs through the same loop, coupling and safety
code as a real device, so tests (and `--device simulated`) exercise the whole force path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.devices.base import Device, DeviceReading, DeviceSpec
from app.devices.profiles import ButtonActions
from app.devices.safety import clamp
from app.settings import rule

SIMULATED_SPEC = DeviceSpec("simulated", has_position=True, has_rotation=False, has_force=True,
                            max_force=5.0, max_stiffness=2000.0, max_damping=10.0, workspace_radius=0.1)


#: The handle's grab button: bit 0, held to hold (what `--device simulated` grasps with).
SIMULATED_BUTTONS = ButtonActions(grab=0, mode="hold")


@dataclass(frozen=True)
class HandScript:
    """The player's hand: a spring-damper pulling the handle towards a target that circles
    `centre` (radius `circle_radius`, `circle_hz` turns per second in the x-y plane), plus a
    constant `push` force; it holds the grab button down from `grab_from` to `grab_until` s
    (a negative `grab_from`: never)."""

    centre: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(length=3))
    circle_radius: float = field(default=0.0, metadata=rule(0.0, 1.0))
    circle_hz: float = field(default=0.0, metadata=rule(0.0, 10.0))
    stiffness: float = field(default=200.0, metadata=rule(0.0, 1e5))
    damping: float = field(default=5.0, metadata=rule(0.0, 1e3))
    push: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(length=3))
    grab_from: float = field(default=-1.0, metadata=rule(-1.0, 1e6))
    grab_until: float = field(default=1e6, metadata=rule(0.0, 1e6))

    def buttons(self, t: float) -> int:
        """The button mask the hand holds at time t (s since open): bit 0 while grabbing."""
        return int(0.0 <= self.grab_from <= t < self.grab_until)

    def target(self, t: float) -> np.ndarray:
        """Where the hand holds the handle at time t (s since open)."""
        angle = 2.0 * math.pi * self.circle_hz * t
        ring = self.circle_radius * np.array([math.cos(angle) - 1.0, math.sin(angle), 0.0])
        return np.asarray(self.centre, dtype=float) + ring

    def force(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Force (N) of the hand on the handle."""
        return (self.stiffness * (self.target(t) - position) - self.damping * velocity
                + np.asarray(self.push, dtype=float))


class SimulatedDevice(Device):
    """A handle of `mass` kg with viscous friction, a stiff wall at the workspace radius, driven
    by `script` and by `set_wrench`; `poll` integrates it in fixed 1 ms steps up to now."""

    def __init__(self, script: HandScript = HandScript(), mass: float = 0.1, friction: float = 0.5,
                 spec: DeviceSpec = SIMULATED_SPEC, clock: Callable[[], float] = time.monotonic,
                 step: float = 0.001) -> None:
        self.script, self.mass, self.friction, self._spec = script, mass, friction, spec
        self.clock, self.step = clock, step
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.force = np.zeros(3)          # the last force the loop commanded (after safety)
        self.is_open = False
        self._t = 0.0
        self._start = 0.0

    @property
    def spec(self) -> DeviceSpec:
        """A desk-top device's limits."""
        return self._spec

    def open(self) -> None:
        """Start the handle at rest at the script's first target."""
        self._start = self.clock()
        self._t = 0.0
        self.position = self.script.target(0.0)
        self.velocity = np.zeros(3)
        self.force = np.zeros(3)
        self.is_open = True

    def close(self) -> None:
        """Stop."""
        self.is_open = False

    def advance(self, t: float) -> None:
        """Integrate (semi-implicit Euler, fixed steps) up to `t` s since open, at most 50 ms at once."""
        self._t = max(self._t, t - 0.05)
        radius = self._spec.workspace_radius
        while self._t + self.step <= t + 1e-12:
            hand = self.script.force(self._t, self.position, self.velocity)
            total = hand + self.force - self.friction * self.velocity
            distance = float(np.linalg.norm(self.position))
            if distance > radius:  # the mechanical stop
                normal = self.position / distance
                total = total - (5e4 * (distance - radius) + 50.0 * float(normal @ self.velocity)) * normal
            self.velocity = self.velocity + total / self.mass * self.step
            self.position = self.position + self.velocity * self.step
            self._t += self.step

    def poll(self) -> DeviceReading:
        """The handle's pose now."""
        now = self.clock()
        self.advance(now - self._start)
        return DeviceReading.make(self.position, velocity=self.velocity, buttons=self.script.buttons(self._t),
                                  timestamp=now)

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """The motors push the handle (capped at max_force, as real amplifiers are)."""
        self.force = clamp(np.asarray(force, dtype=float), self._spec.max_force)
