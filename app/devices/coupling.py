"""Virtual coupling: a spring-damper between the device's pose, mapped into the world, and the
simulated pointer body; the device feels minus the coupling force times a gain.

The device position maps to the world as `scale * basis @ p + offset`.  A device displacement
d then stretches the spring by scale*d, so the device feels a stiffness
gain * stiffness * scale; the gain is capped so that stays within the device's max_stiffness
(CHAI3D's k_max / (k * scale)), and likewise for damping where the device gives max_damping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from app.devices.base import DeviceReading, DeviceSpec
from app.rotations import quat_to_rotvec, rotvec_to_quat
from app.settings import rule

IDENTITY_BASIS = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Workspace:
    """How the device's workspace sits in the world: world = scale * basis @ device + offset.

    `basis` is a rotation matrix, row-major: its columns are the device's x, y, z in the world.
    """

    scale: float = field(default=1.0, metadata=rule(0.0, 1000.0, low_open=True))
    offset: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(length=3))
    basis: tuple[float, ...] = field(default=IDENTITY_BASIS, metadata=rule(length=9))

    @cached_property
    def matrix(self) -> np.ndarray:
        """The basis as a (3, 3) rotation matrix (made once: the device loop uses it every tick)."""
        matrix = np.array(self.basis, dtype=float).reshape(3, 3)
        matrix.flags.writeable = False
        return matrix

    @cached_property
    def _offset(self) -> np.ndarray:
        offset = np.asarray(self.offset, dtype=float)
        offset.flags.writeable = False
        return offset

    def to_world(self, position: np.ndarray) -> np.ndarray:
        """A device position (m) as a world position (m)."""
        return self.scale * self.matrix @ np.asarray(position, dtype=float) + self._offset

    def velocity_to_world(self, velocity: np.ndarray) -> np.ndarray:
        """A device velocity as a world velocity."""
        return self.scale * self.matrix @ np.asarray(velocity, dtype=float)

    def orientation_to_world(self, orientation: np.ndarray) -> np.ndarray:
        """A device orientation (quaternion x, y, z, w, device frame) as the same turn in the world:
        its rotation vector carried by the basis (scale does not turn anything)."""
        return rotvec_to_quat(self.matrix @ quat_to_rotvec(np.asarray(orientation, dtype=float)))

    def force_to_device(self, force: np.ndarray) -> np.ndarray:
        """A world force as the same force in the device frame (forces are not scaled)."""
        return self.matrix.T @ np.asarray(force, dtype=float)


@dataclass(frozen=True)
class CouplingSettings:
    """The coupling spring-damper (world units) and the device gain asked for (capped)."""

    stiffness: float = field(default=400.0, metadata=rule(0.0, 1e6, low_open=True))   # N/m
    damping: float = field(default=22.0, metadata=rule(0.0, 1e4))                      # N s/m
    gain: float = field(default=1.0, metadata=rule(0.0, 10.0))


@dataclass(frozen=True)
class CouplingState:
    """The simulation's side of the coupling: the pointer body and when it was read.

    `stamp` is the `time.monotonic()` at which the simulation published it (its age decides
    staleness); `sim_time` the simulated time; `paused` whether the simulation is paused.
    """

    position: np.ndarray
    velocity: np.ndarray
    sim_time: float
    stamp: float
    paused: bool = False


def coupling_for_pointer(stiffness: float, damping_ratio: float, mass: float,
                         gain: float = 1.0) -> CouplingSettings:
    """The coupling the simulation's own pointer spring uses (config.pointer), so both sides agree."""
    return CouplingSettings(stiffness, 2.0 * damping_ratio * (stiffness * mass) ** 0.5, gain)


def device_gain(settings: CouplingSettings, workspace: Workspace, spec: DeviceSpec) -> float:
    """The gain on the force sent to the device: as asked, capped by its stiffness (and damping)."""
    gain = min(settings.gain, spec.max_stiffness / (settings.stiffness * workspace.scale))
    if spec.max_damping > 0.0 and settings.damping > 0.0:
        gain = min(gain, spec.max_damping / (settings.damping * workspace.scale))
    return max(gain, 0.0)


def coupling_force(target: np.ndarray, target_velocity: np.ndarray, pointer: np.ndarray,
                   pointer_velocity: np.ndarray, settings: CouplingSettings) -> np.ndarray:
    """Force (N, world) the coupling puts on the pointer: pulls it towards the device's target."""
    return (settings.stiffness * (np.asarray(target) - np.asarray(pointer))
            + settings.damping * (np.asarray(target_velocity) - np.asarray(pointer_velocity)))


class Coupling:
    """Device pose -> world target, and (target, pointer) -> the force the device should feel."""

    def __init__(self, settings: CouplingSettings, workspace: Workspace, spec: DeviceSpec) -> None:
        self.settings, self.workspace, self.spec = settings, workspace, spec
        self.gain = device_gain(settings, workspace, spec)
        self._last: tuple[DeviceReading, tuple[np.ndarray, np.ndarray]] | None = None

    def target(self, reading: DeviceReading) -> tuple[np.ndarray, np.ndarray]:
        """Where the device wants the pointer in the world, and how fast that point moves (worked
        out once per reading: the loop asks for the force and then publishes the target)."""
        last = self._last
        if last is not None and last[0] is reading:
            return last[1]
        target = self.workspace.to_world(reading.position), self.workspace.velocity_to_world(reading.velocity)
        for array in target:
            array.flags.writeable = False  # shared by both askers
        self._last = (reading, target)
        return target

    def device_force(self, reading: DeviceReading, state: CouplingState) -> np.ndarray:
        """Force (N, device frame) for the device: minus the coupling force on the pointer, times gain.

        A pointer held back by the creature lags behind the target, so the spring pulls it
        forward and the device is pushed back, out of the creature.
        """
        target, target_velocity = self.target(reading)
        force = coupling_force(target, target_velocity, state.position, state.velocity, self.settings)
        return -self.gain * self.workspace.force_to_device(force)

