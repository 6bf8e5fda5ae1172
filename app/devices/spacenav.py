"""spacenavd: the free driver many Linux users of 3Dconnexion devices run, read over its socket.

The protocol is libspnav's "native" one (FreeSpacenav/spacenavd src/proto_unix.c, libspnav
src/spnav.c): a client connects to the AF_UNIX stream socket (`SPNAV_SOCKET` if set, else
/var/run/spnav.sock) and, without sending anything (protocol version 0), receives events of
eight native-endian int32 each: motion `0, x, y, z, rx, ry, rz, period_ms`; button press
`1, button, 1, ...`; release `2, button, 0, ...`.  The daemon gets these from the kernel's evdev
node, so it and the hidraw path can run side by side; this backend is what `--device auto`
takes when the device's own node cannot be opened (no udev rule) but the daemon is running.

spacenavd swaps and negates y and z of every USB 3Dconnexion device (its DF_SWAPYZ | DF_INVYZ
flags, src/dev.c), so its frame is x right, y up, z away from the user; the device frame here
(x right, y away, z up) is that with y and z swapped, for the translation and the rotation
alike (with the daemon's default axis settings; an inverted or remapped axis in spnavrc shows
here too).  Values are the device's counts times the daemon's sensitivity (1 by default).
evdev sends nothing while an axis does not change, so a cap held dead still is not "silent":
the stale-report stop is off for this backend.
"""

from __future__ import annotations

import errno
import os
import socket
import struct
from dataclasses import replace
from pathlib import Path

from app.devices.base import DeviceDisconnected
from app.devices.hid import HidDevice, Transport
from app.devices.profiles import Profile

SOCKET = "/var/run/spnav.sock"
PACKET = struct.Struct("=8i")   # eight native int32
MOTION, PRESS, RELEASE = 0, 1, 2
#: The daemon's frame to the device frame: device axis i is spacenavd axis ORDER[i].
ORDER = (0, 2, 1)
#: Counts at full deflection (the devices' logical maximum, sensitivity 1).
FULL_SCALE = 350.0


def socket_path() -> str:
    """Where spacenavd listens: $SPNAV_SOCKET as libspnav honours it, else the default."""
    return os.environ.get("SPNAV_SOCKET") or SOCKET


def daemon_running(path: str | None = None) -> bool:
    """Whether a spacenavd answers on its socket (a connection is accepted)."""
    path = path or socket_path()
    if not Path(path).exists():
        return False
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(0.2)
    try:
        probe.connect(path)
    except OSError:
        return False
    finally:
        probe.close()
    return True


class SpacenavTransport(Transport):
    """spacenavd's socket: each read is one whole 32-byte event, or None; never blocks."""

    def __init__(self, path: str | None = None) -> None:
        self.path = path or socket_path()
        self.description = f"spacenavd at {self.path}"
        self._socket: socket.socket | None = None
        self._buffer = b""

    def open(self) -> None:
        """Connect; DeviceDisconnected (retried by the loop) while the daemon is not there."""
        self.close()
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(self.path)
        except OSError as error:
            sock.close()
            raise DeviceDisconnected(f"{self.description}: not running ({error.strerror or error})") from None
        sock.setblocking(False)
        self._socket, self._buffer = sock, b""

    def close(self) -> None:
        """Disconnect."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    def read(self) -> bytes | None:
        """The next whole event; DeviceDisconnected when the daemon closed the connection."""
        if self._socket is None:
            raise DeviceDisconnected(f"{self.description}: not connected")
        if len(self._buffer) < PACKET.size:
            try:
                chunk = self._socket.recv(64 * PACKET.size)
            except BlockingIOError:
                chunk = None
            except OSError as error:
                if error.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    chunk = None
                else:
                    raise DeviceDisconnected(f"{self.description}: {error}") from None
            if chunk == b"":
                raise DeviceDisconnected(f"{self.description}: the daemon closed the connection")
            if chunk:
                self._buffer += chunk
        if len(self._buffer) < PACKET.size:
            return None
        packet, self._buffer = self._buffer[:PACKET.size], self._buffer[PACKET.size:]
        return packet

    def write(self, data: bytes) -> None:
        """A 6-DOF cap takes no force: nothing is ever written."""


class SpacenavDevice(HidDevice):
    """A SpaceMouse through spacenavd: the profile gives the [spacemouse], [buttons] and
    [workspace] settings and limits (its HID layout is unused); the socket gives the events."""

    def __init__(self, profile: Profile, transport: Transport | None = None, **kwargs: object) -> None:
        settings = profile.spacemouse
        if settings is not None:
            profile = replace(profile, spacemouse=replace(settings, stale_periods=0.0))
        super().__init__(profile, transport or SpacenavTransport(), **kwargs)  # type: ignore[arg-type]
        self._spec = replace(self._spec, name=f"{profile.name} via spacenavd")
        self._buttons = 0

    def decode(self, data: bytes) -> dict[str, float] | None:
        """One spacenavd event as values (device frame, full deflection 1); others are counted
        as known (device and configuration events of protocol 1) or dropped."""
        if len(data) != PACKET.size:
            self.counter.bad_length += 1
            return None
        kind, *rest = PACKET.unpack(data)
        if kind == MOTION:
            self.counter.parsed += 1
            axes = rest[:6]
            values = {f"position.{a}": axes[ORDER[i]] / FULL_SCALE for i, a in enumerate("xyz")}
            values.update({f"rotation.{a}": axes[3 + ORDER[i]] / FULL_SCALE for i, a in enumerate("xyz")})
            return values
        if kind in (PRESS, RELEASE) and 0 <= rest[0] < 64:
            self.counter.parsed += 1
            bit = 1 << rest[0]
            self._buttons = self._buttons | bit if kind == PRESS else self._buttons & ~bit
            return {"buttons": self._buttons}
        if 3 <= kind <= 6:  # device, configuration and raw events (protocol 1): not used here
            self.counter.known += 1
            return {}
        self.counter.unknown += 1
        return None

    def open(self) -> None:
        """Connect; the buttons start up (the daemon sends presses, not state)."""
        super().open()
        self._buttons = 0


def describe_daemon(path: str | None = None) -> str:
    """A line for `vcreature devices`: whether spacenavd runs, and what that means here."""
    path = path or socket_path()
    if daemon_running(path):
        return (f"spacenavd       running ({path}): `--device spacenavd` reads it; `--device auto` does "
                "when a device's own node cannot be opened (both can run side by side)")
    return f"spacenavd       not running (no answer on {path})"
