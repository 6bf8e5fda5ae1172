"""Force devices sold for labs, behind the same `Device` interface, each loaded only when its
maker's Python package (and under it the maker's SDK or driver) is installed.

No product on sale takes a raw force stream in a HID output report, so a real force device needs
its maker's software: Force Dimension's (omega, delta, sigma, lambda and the Novint Falcon) through
`forcedimension-core` and the Force Dimension SDK (libdhd); 3D Systems Touch / Phantom devices
through `pyopenhaptics` and the OpenHaptics runtime (libHD) with the Touch device driver; Haply's
Inverse3 through `haplyhardwareapi` over its serial port.  None of these packages is a dependency
of vcreature: `vcreature devices` says which are usable here and why the others are not, and
`--device forcedimension|openhaptics|haply` picks one.  What was tried: the adapters follow each
package's published API (forcedimension-core 1.0.0: dhd.open/getPosition/getLinearVelocity/
getButtonMask/setForce/close; pyopenhaptics 1.0.1: HapticDevice with a scheduler callback,
get_transform/get_buttons/set_force; haplyhardwareapi 0.1.13: detect_inverse3s, SerialStream,
Inverse3.device_wakeup_dict/end_effector_force); none has been run against the hardware here.
Each maker's frame is turned into the device frame (x right, y away from the user, z up) as its
documentation states it; check the signs on a real unit with `vcreature devices --test NAME`.
The limits are conservative continuous figures, below the makers' peaks.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.devices.base import Device, DeviceDisconnected, DeviceError, DeviceReading, DeviceSpec


@dataclass(frozen=True)
class Backend:
    """One optional force-device backend: its `--device` name, the module it imports, the pip
    package that provides it and what else it needs."""

    name: str
    module: str
    package: str
    needs: str
    spec: DeviceSpec
    factory: Callable[[], Device]


def _import(module: str) -> Any:
    """The backend's module; DeviceError saying what is missing."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise DeviceError(f"{module} cannot be imported ({error})") from None
    except OSError as error:  # the package is there, its native library is not
        raise DeviceError(f"{module} is installed but its native library is missing ({error})") from None


class ForceDimensionDevice(Device):
    """A Force Dimension device (or a Novint Falcon) through forcedimension-core's dhd."""

    def __init__(self, spec: DeviceSpec) -> None:
        self._spec, self._dhd, self._id = spec, None, -1
        self._pos, self._vel = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]

    @property
    def spec(self) -> DeviceSpec:
        """Conservative desk-top limits."""
        return self._spec

    def open(self) -> None:
        """Open the first device; DeviceDisconnected (retried) while none answers."""
        dhd = self._dhd = self._dhd or _import("forcedimension_core.dhd")
        self._id = dhd.open()
        if self._id < 0:
            raise DeviceDisconnected(f"Force Dimension: no device ({dhd.errorGetLastStr()})")
        dhd.enableForce(True, ID=self._id)

    def close(self) -> None:
        """Zero force and close."""
        if self._dhd is not None and self._id >= 0:
            self._dhd.setForce([0.0, 0.0, 0.0], ID=self._id)
            self._dhd.close(ID=self._id)
        self._id = -1

    def poll(self) -> DeviceReading:
        """The handle now: dhd's frame is x towards the user, y right, z up."""
        dhd = self._dhd
        if dhd.getPosition(out=self._pos, ID=self._id) < 0 or dhd.getLinearVelocity(out=self._vel, ID=self._id) < 0:
            raise DeviceDisconnected(f"Force Dimension: {dhd.errorGetLastStr()}")
        p, v = self._pos, self._vel
        return DeviceReading.make((p[1], -p[0], p[2]), velocity=(v[1], -v[0], v[2]),
                                  buttons=int(dhd.getButtonMask(ID=self._id)), timestamp=time.monotonic())

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """Force (device frame) into dhd's frame."""
        if self._id >= 0 and self._dhd.setForce([-float(force[1]), float(force[0]), float(force[2])],
                                                ID=self._id) < 0:
            raise DeviceDisconnected(f"Force Dimension: {self._dhd.errorGetLastStr()}")


class OpenHapticsDevice(Device):
    """A 3D Systems Touch (Phantom) through pyopenhaptics: OpenHaptics runs its own 1 kHz servo
    callback; this keeps the latest pose it saw and hands it the latest force."""

    def __init__(self, spec: DeviceSpec) -> None:
        self._spec, self._device = spec, None
        self._lock = threading.Lock()
        self._pose: tuple[tuple[float, ...], int, float] | None = None
        self._force = [0.0, 0.0, 0.0]
        self._last = (np.zeros(3), 0.0)

    @property
    def spec(self) -> DeviceSpec:
        """Conservative limits (the Touch's continuous force is under 1 N)."""
        return self._spec

    def open(self) -> None:
        """Start the device and its servo callback."""
        ohd = _import("pyOpenHaptics.hd_device")
        hd = _import("pyOpenHaptics.hd")
        callback = _import("pyOpenHaptics.hd_callback").hd_callback

        @callback
        def servo() -> None:
            transform = hd.get_transform()
            with self._lock:
                self._pose = ((transform[3][0], transform[3][1], transform[3][2]), int(hd.get_buttons()),
                              time.monotonic())
                force = list(self._force)
            hd.set_force(force)

        self._servo = servo  # keep the ctypes callback alive
        try:
            self._device = ohd.HapticDevice(callback=servo, scheduler_type="async")
        except Exception as error:  # noqa: BLE001 - OpenHaptics raises its own kinds
            raise DeviceDisconnected(f"OpenHaptics: {error}") from None

    def close(self) -> None:
        """Zero force, stop the scheduler."""
        with self._lock:
            self._force = [0.0, 0.0, 0.0]
        if self._device is not None:
            self._device.close()
            self._device = None

    def poll(self) -> DeviceReading | None:
        """HD's frame is x right, y up, z towards the user, in mm."""
        with self._lock:
            pose = self._pose
        if pose is None:
            return None
        (x, y, z), buttons, stamp = pose
        position = np.array([x, -z, y]) * 0.001
        before, then = self._last
        velocity = (position - before) / (stamp - then) if stamp > then else np.zeros(3)
        self._last = (position, stamp)
        return DeviceReading.make(position, velocity=velocity, buttons=buttons, timestamp=stamp)

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """Force (device frame) into HD's frame, for the next servo tick."""
        with self._lock:
            self._force = [float(force[0]), float(force[2]), -float(force[1])]


class HaplyInverse3Device(Device):
    """A Haply Inverse3 through haplyhardwareapi over its serial port: each exchange sends the
    force and returns the end effector's position and velocity (its frame taken as the device
    frame: x right, y away, z up)."""

    def __init__(self, spec: DeviceSpec) -> None:
        self._spec, self._device = spec, None
        self._force = [0.0, 0.0, 0.0]

    @property
    def spec(self) -> DeviceSpec:
        """Conservative limits."""
        return self._spec

    def open(self) -> None:
        """Find the first Inverse3 and wake it up."""
        api = _import("HaplyHardwareAPI")
        ports = api.detect_inverse3s()
        if not ports:
            raise DeviceDisconnected("Haply: no Inverse3 found on a serial port")
        self._device = api.Inverse3(api.SerialStream(ports[0]))
        self._device.device_wakeup_dict()

    def close(self) -> None:
        """Zero force."""
        if self._device is not None:
            try:
                self._device.end_effector_force([0.0, 0.0, 0.0])
            finally:
                self._device = None

    def poll(self) -> DeviceReading:
        """One exchange with the device."""
        try:
            position, velocity = self._device.end_effector_force(self._force)
        except Exception as error:  # noqa: BLE001 - a serial error: the device went away
            raise DeviceDisconnected(f"Haply: {error}") from None
        if not all(math.isfinite(float(v)) for v in (*position, *velocity)):
            raise DeviceDisconnected("Haply: non-finite reading")
        return DeviceReading.make(position, velocity=velocity, timestamp=time.monotonic())

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """Sent with the next exchange."""
        self._force = [float(f) for f in force[:3]]


def _spec(name: str, max_force: float, stiffness: float, damping: float, radius: float) -> DeviceSpec:
    return DeviceSpec(name, has_position=True, has_rotation=False, has_force=True, max_force=max_force,
                      max_stiffness=stiffness, max_damping=damping, workspace_radius=radius)


# Limits: continuous forces well under each family's smallest model's (Falcon about 9 N peak, Touch
# 3.3 N peak / 0.88 N continuous, Inverse3 a few N), stiffness under what a desk-top device renders
# without buzzing, workspace radii of the smallest model's reach.
FORCE_DIMENSION = _spec("forcedimension", 3.0, 1000.0, 5.0, 0.05)
OPENHAPTICS = _spec("openhaptics", 0.8, 500.0, 2.0, 0.06)
HAPLY = _spec("haply", 2.0, 1000.0, 5.0, 0.1)

BACKENDS = (
    Backend("forcedimension", "forcedimension_core", "forcedimension-core",
            "the Force Dimension SDK (libdhd) and the device's udev rule", FORCE_DIMENSION,
            lambda: ForceDimensionDevice(FORCE_DIMENSION)),
    Backend("openhaptics", "pyOpenHaptics", "pyopenhaptics",
            "the OpenHaptics runtime (libHD) and the Touch device driver", OPENHAPTICS,
            lambda: OpenHapticsDevice(OPENHAPTICS)),
    Backend("haply", "HaplyHardwareAPI", "haplyhardwareapi",
            "an Inverse3 on a serial port this user may open (group dialout)", HAPLY,
            lambda: HaplyInverse3Device(HAPLY)),
)


def find_backend(name: str) -> Backend | None:
    """The backend with this `--device` name, if any."""
    return next((b for b in BACKENDS if b.name == name), None)


def availability(backend: Backend) -> tuple[bool, str]:
    """Whether the backend can be used here, and why not (its package or native library missing)."""
    if importlib.util.find_spec(backend.module) is None:
        return False, f"not installed (pip install {backend.package}; it needs {backend.needs})"
    try:
        _import(backend.module if backend.name != "forcedimension" else "forcedimension_core.dhd")
    except DeviceError as error:
        return False, f"{error}; it needs {backend.needs}"
    return True, f"installed (needs {backend.needs})"


def describe_backends() -> list[str]:
    """Lines for `vcreature devices`: each force-device backend and whether it is usable."""
    lines = []
    for backend in BACKENDS:
        ok, why = availability(backend)
        lines.append(f"{backend.name:<15} {'available' if ok else 'unavailable'}: {why}")
    return lines
