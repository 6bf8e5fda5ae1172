"""One device interface for every input: what a device is, what it reports, what it can take.

Modelled on the generic device of haptic frameworks (CHAI3D's cGenericHapticDevice, HAPI's
HAPIHapticsDevice): a device opens, is polled for its latest pose and buttons, and takes a
wrench.  A device says what it lacks through its `DeviceSpec` (`has_force` False: `set_wrench`
is a no-op), so nothing outside this package special-cases a device by name.  The mouse is
not a device here: `MOUSE` is a `NullDevice` that reports nothing, so the app falls back to
the mouse by asking `device.spec.has_position`, not by checking for None.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from app.settings import rule


class DeviceError(Exception):
    """A device cannot be opened or used; the message says what to do about it."""


class DeviceDisconnected(DeviceError):
    """The device went away (unplugged, reset): the loop zeroes force and tries to reopen."""


@dataclass(frozen=True)
class DeviceSpec:
    """What a device can do: its inputs, whether it takes force, and its safe limits."""

    name: str
    has_position: bool
    has_rotation: bool
    has_force: bool
    max_force: float = field(default=0.0, metadata=rule(0.0, 100.0))          # N
    max_stiffness: float = field(default=0.0, metadata=rule(0.0, 1e5))        # N/m
    max_damping: float = field(default=0.0, metadata=rule(0.0, 1e3))          # N s/m
    workspace_radius: float = field(default=0.1, metadata=rule(0.0, 10.0, low_open=True))  # m
    max_torque: float = field(default=0.0, metadata=rule(0.0, 10.0))          # N m; 0: no torque out


IDENTITY_QUAT = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class DeviceReading:
    """One sample: pose in the device frame (x right, y away from the user, z up), buttons, time.

    position and velocity are (3,) arrays in m and m/s, orientation a unit quaternion
    (x, y, z, w); buttons a bitmask (bit i: button i held); timestamp is `time.monotonic()`.
    """

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    buttons: int
    timestamp: float

    @staticmethod
    def make(position: object, orientation: object = IDENTITY_QUAT, velocity: object = (0.0, 0.0, 0.0),
             buttons: int = 0, timestamp: float = 0.0) -> DeviceReading:
        """A reading from plain sequences, its arrays copied and made read-only."""
        arrays = []
        for value, size in ((position, 3), (orientation, 4), (velocity, 3)):
            array = np.array(value, dtype=float).reshape(size)
            array.flags.writeable = False
            arrays.append(array)
        return DeviceReading(arrays[0], arrays[1], arrays[2], int(buttons), float(timestamp))


class Device(abc.ABC):
    """A pointing device: open it, poll it at up to 1 kHz, send it a wrench, close it."""

    @property
    @abc.abstractmethod
    def spec(self) -> DeviceSpec:
        """What the device can do and its limits."""

    @abc.abstractmethod
    def open(self) -> None:
        """Start talking to the device; DeviceError (with advice) if it cannot be opened."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop talking to the device; safe to call twice or after a failed open."""

    @abc.abstractmethod
    def poll(self) -> DeviceReading | None:
        """The latest reading, or None when nothing new arrived; DeviceDisconnected if it is gone."""

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:  # noqa: B027 - no-op default
        """Command force (N) and torque (N m) in the device frame; a no-op without has_force."""

    def __enter__(self) -> Device:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class NullDevice(Device):
    """No device: reports nothing and takes nothing, so the app drives the hand with the mouse."""

    def __init__(self, name: str = "mouse") -> None:
        self._spec = DeviceSpec(name, has_position=False, has_rotation=False, has_force=False)

    @property
    def spec(self) -> DeviceSpec:
        """A spec with no inputs and no force."""
        return self._spec

    def open(self) -> None:
        """Nothing to open."""

    def close(self) -> None:
        """Nothing to close."""

    def poll(self) -> DeviceReading | None:
        """Never a reading."""
        return None


MOUSE = NullDevice()
