"""HID devices over hidapi: a small Transport interface, the hidapi transport, a replay
transport of recorded reports for tests, the `HidDevice` that turns reports into readings,
and the enumeration behind `vcreature devices`.

On Linux the transport uses the hidapi wheel's `hidraw` module, not its `hid` module (which is
the libusb backend there: it opens /dev/bus/usb/..., detaches the kernel's usbhid driver and so
takes the device from spacenavd and the desktop, and reports no usage page).  hidraw nodes
(/dev/hidraw*) get every report even while spacenavd grabs the evdev node, so both can run; only
root may open them until the shipped udev rule hands them to the logged-in user, and a refused
open names the node and the rule.
"""

from __future__ import annotations

import abc
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.devices.base import IDENTITY_QUAT, Device, DeviceDisconnected, DeviceError, DeviceReading, DeviceSpec
from app.devices.descriptor import layout_family, parse_descriptor
from app.devices.layouts import layout_of
from app.devices.profiles import Profile, SpaceMouseSettings, match_profile, with_layout
from app.devices.reports import ReportCounter, build_reports, input_table, parse_report
from app.rotations import quat_multiply, rotvec_to_quat

UDEV_RULE = Path(__file__).resolve().parents[2] / "packaging" / "udev" / "70-vcreature-hid.rules"
READ_SIZE = 64            # bytes asked of each hidapi read: more than any report here
MAX_REPORTS_PER_POLL = 32  # a poll drains at most this many queued reports


class DevicePermissionError(DeviceError):
    """The OS refuses to open the device node (on Linux: no udev rule for it)."""


def permission_advice(node: str) -> str:
    """How to let the logged-in user open a HID device node without root."""
    if not sys.platform.startswith("linux"):
        return f"cannot open {node}: permission denied"
    return (f"cannot open {node}: permission denied. Install the udev rule shipped in {UDEV_RULE}: "
            f"sudo cp {UDEV_RULE} /etc/udev/rules.d/ && sudo udevadm control --reload-rules && "
            "sudo udevadm trigger, then unplug and replug the device (the rule gives the logged-in "
            "user access to its hidraw node with TAG+=\"uaccess\"; no need to run vcreature as root)")


class Transport(abc.ABC):
    """Bytes in and out of one device; `read` never blocks."""

    description: str = "device"

    @abc.abstractmethod
    def open(self) -> None:
        """Open the device; DeviceError (DevicePermissionError with advice) if it cannot be."""

    @abc.abstractmethod
    def close(self) -> None:
        """Close the device; safe when it is not open."""

    @abc.abstractmethod
    def read(self) -> bytes | None:
        """The next pending report, or None; DeviceDisconnected if the device went away."""

    @abc.abstractmethod
    def write(self, data: bytes) -> None:
        """Send one output report (byte 0 is its id); DeviceDisconnected if the device went away."""


def _hid() -> Any:
    """hidapi's hidraw backend on Linux, its default (the OS's HID API) elsewhere."""
    # imported on use: the app runs without hidapi when no device is wanted
    if sys.platform.startswith("linux"):
        import hidraw

        return hidraw
    import hid

    return hid


#: The interface of a composite device (e.g. the Universal Receiver's five) that carries the
#: axes: HID usage page 1 (Generic Desktop), usage 8 (Multi-axis Controller).
MULTI_AXIS = (1, 8)


def pick_interface(infos: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The interface to open among a device's: the multi-axis controller; None when the usages are
    known and none is one (e.g. a Universal Receiver with only a CadMouse paired).  Without usage
    information (0/absent), the first interface."""
    if not infos:
        return None
    usages = [(int(i.get("usage_page") or 0), int(i.get("usage") or 0)) for i in infos]
    for info, usage in zip(infos, usages, strict=True):
        if usage == MULTI_AXIS:
            return info
    if all(page == 0 for page, _ in usages):
        return infos[0]
    return None


class HidTransport(Transport):
    """hidapi, finding the device by vendor/product id (and serial) on every open, so a
    replugged device that came back under another /dev/hidraw* is found again."""

    def __init__(self, vendor_id: int, product_id: int, serial: str | None = None,
                 enumerate_fn: Callable[[int, int], list[dict[str, Any]]] | None = None) -> None:
        self.vendor_id, self.product_id, self.serial = vendor_id, product_id, serial
        self._enumerate = enumerate_fn
        self._device: Any = None
        self.description = f"{vendor_id:04x}:{product_id:04x}"

    def _find(self) -> dict[str, Any]:
        enumerate_fn = self._enumerate or _hid().enumerate
        found = [d for d in enumerate_fn(self.vendor_id, self.product_id)
                 if self.serial is None or d.get("serial_number") == self.serial]
        if not found:
            raise DeviceDisconnected(f"{self.description} is not connected")
        info = pick_interface(found)
        if info is None:
            raise DeviceDisconnected(f"{self.description}: none of its {len(found)} interfaces is a "
                                     "multi-axis controller (usage page 1, usage 8): is a 6-DOF device paired?")
        return info

    def open(self) -> None:
        """Open the first matching device non-blocking."""
        self.close()
        info = self._find()
        path = info["path"]
        node = path.decode(errors="replace") if isinstance(path, bytes) else str(path)
        device = _hid().device()
        try:
            device.open_path(path)
            device.set_nonblocking(1)
        except OSError as error:
            device.close()
            if os.path.exists(node) and not os.access(node, os.R_OK | os.W_OK):
                raise DevicePermissionError(permission_advice(node)) from None
            raise DeviceError(f"cannot open {node} ({self.description}): {error}") from None
        self._device = device
        self.description = f"{self.description} at {node}"

    def descriptor(self) -> bytes | None:
        """The open device's HID report descriptor (None where the backend cannot give it)."""
        try:
            return bytes(self._device.get_report_descriptor())
        except (AttributeError, OSError, ValueError, TypeError):
            return None

    def close(self) -> None:
        """Release the hidapi handle."""
        if self._device is not None:
            try:
                self._device.close()
            finally:
                self._device = None

    def read(self) -> bytes | None:
        """One pending report without waiting."""
        if self._device is None:
            raise DeviceDisconnected(f"{self.description} is not open")
        try:
            data = self._device.read(READ_SIZE)
        except (OSError, ValueError) as error:
            raise DeviceDisconnected(f"{self.description}: read failed ({error})") from None
        return bytes(data) if data else None

    def write(self, data: bytes) -> None:
        """One output report."""
        if self._device is None:
            raise DeviceDisconnected(f"{self.description} is not open")
        try:
            written = self._device.write(data)
        except (OSError, ValueError) as error:
            raise DeviceDisconnected(f"{self.description}: write failed ({error})") from None
        if written < 0:
            raise DeviceDisconnected(f"{self.description}: write failed")


UNPLUG = "unplug"
"""In a ReplayTransport script: the device goes away here (reads raise, opens fail a while)."""


class ReplayTransport(Transport):
    """Plays back recorded reports: each read gives the next script item.

    Items are report bytes, None (nothing pending on that read) or UNPLUG: the read raises
    DeviceDisconnected and the next `fail_opens` opens fail, after which the script resumes.
    When the script runs out reads give None.  Written reports are kept in `written`.
    """

    def __init__(self, script: Iterable[bytes | None | str], fail_opens: int = 2) -> None:
        self.script = list(script)
        self.fail_opens = fail_opens
        self.position = 0
        self.is_open = False
        self.unplugged = False
        self._failures_left = 0
        self.opens = 0
        self.written: list[bytes] = []
        self.description = "replay"

    @staticmethod
    def from_lines(lines: Iterable[str], fail_opens: int = 2) -> ReplayTransport:
        """A replay from `RecordingTransport.lines()` text: 'seconds hex' per line, or 'unplug'."""
        script: list[bytes | None | str] = []
        for line in lines:
            parts = line.split()
            if not parts or parts[0].startswith("#"):
                continue
            script.append(UNPLUG if parts[-1] == UNPLUG else bytes.fromhex(parts[-1]))
        return ReplayTransport(script, fail_opens)

    def open(self) -> None:
        """Opens unless the device is 'unplugged' and still has failed opens to give."""
        if self.unplugged:
            if self._failures_left > 0:
                self._failures_left -= 1
                raise DeviceDisconnected("replay: device is unplugged")
            self.unplugged = False
        self.is_open = True
        self.opens += 1

    def close(self) -> None:
        """Closes."""
        self.is_open = False

    def read(self) -> bytes | None:
        """The next scripted report."""
        if not self.is_open:
            raise DeviceDisconnected("replay: not open")
        if self.position >= len(self.script):
            return None
        item = self.script[self.position]
        self.position += 1
        if item == UNPLUG:
            self.is_open, self.unplugged, self._failures_left = False, True, self.fail_opens
            raise DeviceDisconnected("replay: device unplugged")
        return item  # type: ignore[return-value]

    def write(self, data: bytes) -> None:
        """Keeps the report."""
        if not self.is_open:
            raise DeviceDisconnected("replay: not open")
        self.written.append(bytes(data))


class RecordingTransport(Transport):
    """Wraps a transport and records every report read, for a ReplayTransport later."""

    def __init__(self, inner: Transport, clock: Callable[[], float] = time.monotonic) -> None:
        self.inner, self.clock = inner, clock
        self.records: list[tuple[float, bytes | str]] = []
        self.description = f"recording {inner.description}"

    def open(self) -> None:
        """Opens the wrapped transport."""
        self.inner.open()

    def close(self) -> None:
        """Closes the wrapped transport."""
        self.inner.close()

    def read(self) -> bytes | None:
        """Reads and records."""
        try:
            data = self.inner.read()
        except DeviceDisconnected:
            self.records.append((self.clock(), UNPLUG))
            raise
        if data is not None:
            self.records.append((self.clock(), data))
        return data

    def write(self, data: bytes) -> None:
        """Writes through."""
        self.inner.write(data)

    def lines(self) -> list[str]:
        """'seconds hex' per recorded report (seconds from the first), as `from_lines` reads."""
        if not self.records:
            return []
        t0 = self.records[0][0]
        return [f"{t - t0:.6f} {d if isinstance(d, str) else d.hex()}" for t, d in self.records]


def response(value: np.ndarray, band: float, curve: float = 1.0) -> np.ndarray:
    """A cap's deflection through the dead zone and the sensitivity curve: zero inside the band,
    then ((|v| - band) / (1 - band)) ** curve with v's sign, so full deflection still reaches 1."""
    magnitude = np.maximum(np.abs(value) - band, 0.0) / (1.0 - band)
    return np.sign(value) * magnitude**curve


class HidDevice(Device):
    """A device described by a profile, over a transport: reports in, readings and wrenches out.

    For a SpaceMouse the cap's deflection becomes a pose as the profile's [spacemouse] table
    says (rate: integrated velocity kept inside the workspace radius; position: deflection is
    position), through its dead zone and curve; in rate mode a cap silent for `stale_periods`
    report periods counts as released (a wireless one out of range sends nothing, not zeros).
    A haptic device's position is used as reported, its velocity differentiated and low-pass
    filtered (`velocity_cutoff_hz`).
    """

    def __init__(self, profile: Profile, transport: Transport,
                 clock: Callable[[], float] = time.monotonic, velocity_cutoff_hz: float = 40.0) -> None:
        self.profile, self.transport, self.clock = profile, transport, clock
        self._spec = profile.spec
        self._table = input_table(profile)
        self.counter = ReportCounter()
        self.velocity_cutoff_hz = velocity_cutoff_hz
        self._values: dict[str, float] = {}
        self._position = np.zeros(3)
        self._orientation = np.array(IDENTITY_QUAT)
        self._velocity = np.zeros(3)
        self._last_time: float | None = None
        self._last_motion = -math.inf   # when the last report with axes arrived
        self.layout_note = ""           # set when the device's descriptor overrode the profile's layout
        self.stale_stops = 0            # times a silent, deflected cap was taken as released
        self._open = False

    @property
    def spec(self) -> DeviceSpec:
        """From the profile."""
        return self._spec

    def open(self) -> None:
        """Open the transport; the pose carries on from before a reconnect, at rest.  A 6-DOF cap
        whose report descriptor declares the other 3Dconnexion layout than its profile's is read
        by the descriptor's (`layout_note` says so): the device knows its reports best."""
        self.transport.open()
        self._follow_descriptor()
        self._values = {}
        self._velocity = np.zeros(3)
        self._last_time = None
        self._open = True

    def close(self) -> None:
        """Close the transport."""
        self._open = False
        self.transport.close()

    def _follow_descriptor(self) -> None:
        descriptor = getattr(self.transport, "descriptor", None)
        data = descriptor() if descriptor is not None and self.profile.kind == "spacemouse" else None
        if not data:
            return
        try:
            family = layout_family(parse_descriptor(data))
        except ValueError:
            return
        current = layout_of({r.report: r.length for r in self.profile.input.lengths})
        if family is not None and current is not None and family != current:
            self._table = input_table(with_layout(self.profile, family))
            self.layout_note = (f"{self.profile.name}: the device's report descriptor declares the "
                                f"{family!r} layout, not the profile's {current!r}; reading it as {family!r}")

    @property
    def battery(self) -> float:
        """The charge (%) the device last reported (a wireless model's report 0x17); nan: none yet."""
        return float(self._values.get("battery", math.nan))

    def decode(self, data: bytes) -> dict[str, float] | None:
        """One report's values by the profile's layout (None: dropped and counted)."""
        return parse_report(data, self._table, self.counter)

    def _vector(self, group: str, default: Sequence[float]) -> np.ndarray:
        return np.array([self._values.get(f"{group}.{a}", d) for a, d in zip("xyz", default, strict=True)])

    def poll(self) -> DeviceReading | None:
        """Drain pending reports and give the pose they make (None if nothing new for a haptic)."""
        fresh = motion = False
        for _ in range(MAX_REPORTS_PER_POLL):
            data = self.transport.read()
            if data is None:
                break
            values = self.decode(data)
            if values:
                self._values.update(values)
                fresh = True
                if "buttons" not in values and "battery" not in values:
                    motion = True
        settings = self.profile.spacemouse
        if settings is None and not fresh:
            return None
        now = self.clock()  # a SpaceMouse integrates every poll, a haptic pose changes per report
        if motion:
            self._last_motion = now
        elif settings is not None and settings.mode == "rate" and settings.stale_periods > 0 and \
                now - self._last_motion > settings.stale_periods * settings.report_period:
            self._release_cap()
        dt = 0.0 if self._last_time is None else min(max(now - self._last_time, 0.0), 0.05)
        self._last_time = now
        if settings is not None:
            self._spacemouse_step(dt, settings)
        else:
            self._haptic_step(dt)
        return DeviceReading.make(self._position, self._orientation, self._velocity,
                                  int(self._values.get("buttons", 0)), now)

    def _release_cap(self) -> None:
        """Take a silent cap as let go: its axes read zero until it reports again."""
        axes = [k for k, v in self._values.items() if k.startswith(("position.", "rotation.")) and v != 0.0]
        if axes:
            self.stale_stops += 1
            for key in axes:
                self._values[key] = 0.0

    def _spacemouse_step(self, dt: float, settings: SpaceMouseSettings) -> None:
        radius = self._spec.workspace_radius
        move = response(self._vector("position", (0.0, 0.0, 0.0)), settings.deadband, settings.curve)
        turn = response(self._vector("rotation", (0.0, 0.0, 0.0)), settings.deadband, settings.curve)
        if settings.mode == "rate":
            before = self._position
            after = before + settings.speed * move * dt
            distance = float(np.linalg.norm(after))
            if distance > radius:
                after = after * (radius / distance)
            self._velocity = (after - before) / dt if dt > 0 else np.zeros(3)
            self._position = after
            step = rotvec_to_quat(settings.turn_speed * turn * dt)
            q = quat_multiply(step, self._orientation)
            self._orientation = q / np.linalg.norm(q)
        else:
            after = np.clip(move, -1.0, 1.0) * radius
            self._velocity = (after - self._position) / dt if dt > 0 else np.zeros(3)
            self._position = after
            self._orientation = rotvec_to_quat(np.clip(turn, -1.0, 1.0) * settings.max_angle)

    def _haptic_step(self, dt: float) -> None:
        position = self._vector("position", self._position)
        if dt > 0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * dt)
            raw = (position - self._position) / dt
            self._velocity = self._velocity + alpha * (raw - self._velocity)
        self._position = position
        if self.profile.input.orientation is not None:
            q = np.array([self._values.get(f"orientation.{a}", d)
                          for a, d in zip("xyzw", IDENTITY_QUAT, strict=True)])
            norm = float(np.linalg.norm(q))
            if norm > 1e-6:
                self._orientation = q / norm
        elif self.profile.input.rotation is not None:
            self._orientation = rotvec_to_quat(self._vector("rotation", (0.0, 0.0, 0.0)))

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """Write the profile's output reports (nothing for a device without output)."""
        if not self._open:
            return
        for report in build_reports(force, torque, self.profile):
            self.transport.write(report)


def open_hid_device(profile: Profile, serial: str | None = None) -> HidDevice:
    """A HidDevice for a profile over hidapi (not yet opened); for the device loop's child."""
    return HidDevice(profile, HidTransport(profile.vendor_id, profile.product_id, serial))


@dataclass(frozen=True)
class DeviceRow:
    """One connected HID interface, and the profile that describes it (None: no profile)."""

    vendor_id: int
    product_id: int
    path: str
    product: str
    manufacturer: str
    serial: str
    interface: int
    profile: str | None
    accessible: bool | None  # can this user open it? None where that cannot be told

    @property
    def ids(self) -> str:
        """'vvvv:pppp'."""
        return f"{self.vendor_id:04x}:{self.product_id:04x}"


def device_interfaces(infos: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Of each connected device (vendor, product, serial), the interface that would be opened
    (`pick_interface`): one entry per device, none for a receiver without a 6-DOF cap."""
    groups: dict[tuple[Any, Any, Any], list[dict[str, Any]]] = {}
    for info in infos:
        key = (info.get("vendor_id"), info.get("product_id"), info.get("serial_number") or "")
        groups.setdefault(key, []).append(info)
    return [chosen for group in groups.values() if (chosen := pick_interface(group)) is not None]


def list_devices(profiles: tuple[Profile, ...], only_known: bool = False,
                 enumerate_fn: Callable[[], list[dict[str, Any]]] | None = None) -> list[DeviceRow]:
    """Connected HID interfaces with the matching profile's name, known devices first."""
    try:
        infos = (enumerate_fn or _hid().enumerate)()
    except ImportError as error:
        raise DeviceError(f"hidapi is not installed ({error}); pip install hidapi") from None
    rows = []
    opened = {id(info) for info in device_interfaces(infos)}
    for info in infos:
        path = info.get("path", b"")
        node = path.decode(errors="replace") if isinstance(path, bytes) else str(path)
        profile = match_profile(info.get("vendor_id", 0), info.get("product_id", 0), profiles)
        if profile is not None and id(info) not in opened:
            profile = None  # another interface of a composite device: not the one read
        if only_known and profile is None:
            continue
        accessible = os.access(node, os.R_OK | os.W_OK) if os.path.exists(node) else None
        rows.append(DeviceRow(int(info.get("vendor_id", 0)), int(info.get("product_id", 0)), node,
                              info.get("product_string") or "", info.get("manufacturer_string") or "",
                              info.get("serial_number") or "", int(info.get("interface_number", -1)),
                              profile.name if profile else None, accessible))
    rows.sort(key=lambda r: (r.profile is None, r.ids, r.path))
    return rows


def format_rows(rows: list[DeviceRow]) -> str:
    """A table for the terminal, with the udev advice when a known device cannot be opened."""
    if not rows:
        return "no HID devices found (the mouse will drive the hand)"
    lines = [f"{'ids':<10} {'profile':<22} {'access':<7} {'path':<22} product"]
    for row in rows:
        access = {True: "ok", False: "denied", None: "?"}[row.accessible]
        name = f"{row.manufacturer} {row.product}".strip()
        lines.append(f"{row.ids:<10} {row.profile or '-':<22} {access:<7} {row.path:<22} {name}")
    if any(row.profile and row.accessible is False for row in rows):
        denied = next(row for row in rows if row.profile and row.accessible is False)
        lines.append(permission_advice(denied.path))
    return "\n".join(lines)


#: Receivers that also carry a desktop mouse or keyboard (spacenavd skips the Universal Receiver's
#: "Universal Receiver Mouse" interface for the same reason): no libinput rule for them.
SHARED_RECEIVERS = {(0x256F, 0xC652)}


def udev_rules(profiles: tuple[Profile, ...]) -> str:
    """The udev rules giving the logged-in user (uaccess, not everyone) each real profile's hidraw
    node, and telling libinput to leave its input nodes alone."""
    lines = ["# vcreature: let the logged-in user open these HID devices (hidraw) without root, and keep",
             "# libinput (X, Wayland) off them so a 6-DOF cap never moves the desktop's cursor.",
             "# Install: sudo cp 70-vcreature-hid.rules /etc/udev/rules.d/ && sudo udevadm control "
             "--reload-rules && sudo udevadm trigger",
             "# The number 70 orders it before 73-seat-late.rules, which applies the uaccess tag, and",
             "# before libinput's own rules (80-, 90-).  uaccess gives the seat's current user access and",
             "# nobody else's (the node is not made world-writable).  KERNELS matches the HID device",
             "# (bus:vendor:product.instance), so a Bluetooth connection (bus 0005) is covered as well as",
             "# USB (0003).  spacenavd reads the evdev node itself, not through libinput: it keeps working.",
             "# Example profiles are left out: their ids belong to no product."]
    for profile in sorted(profiles, key=lambda p: (p.vendor_id, p.product_id)):
        if profile.example:
            continue
        hid_id = f"*:{profile.vendor_id:04X}:{profile.product_id:04X}.*"
        lines.append(f"# {profile.title or profile.name}")
        lines.append(f'KERNEL=="hidraw*", SUBSYSTEMS=="hid", KERNELS=="{hid_id}", TAG+="uaccess"')
        if (profile.vendor_id, profile.product_id) in SHARED_RECEIVERS:
            lines.append("# (no libinput rule: the receiver also carries a paired CadMouse and keyboard,")
            lines.append("# which the desktop needs; its multi-axis interface cannot be told apart here)")
            continue
        lines.append(f'SUBSYSTEM=="input", SUBSYSTEMS=="hid", KERNELS=="{hid_id}", '
                     'ENV{LIBINPUT_IGNORE_DEVICE}="1"')
    return "\n".join(lines) + "\n"
