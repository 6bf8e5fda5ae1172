"""The spacenavd backend against a real AF_UNIX socket in a temporary folder speaking the daemon's
protocol (libspnav's native protocol, version 0: eight int32 per event)."""

from __future__ import annotations

import socket
import struct
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from captures import NAVIGATOR_TAP

from app.devices.base import DeviceDisconnected
from app.devices.choice import choose_device
from app.devices.coupling import CouplingState
from app.devices.loop import LoopCore
from app.devices.profiles import PROFILE_DIR, load_profile, load_profiles
from app.devices.spacenav import SpacenavDevice, SpacenavTransport, daemon_running, describe_daemon

NAVIGATOR = load_profile(PROFILE_DIR / "spacenavigator.toml")


def hid_to_spacenavd(x: int, y: int, z: int) -> tuple[int, int, int]:
    """What spacenavd sends for a SpaceNavigator report's axes: its DF_SWAPYZ | DF_INVYZ flags
    (src/dev.c) swap y and z and negate both."""
    return x, -z, -y


def motion(axes: tuple[int, int, int], turn: tuple[int, int, int] = (0, 0, 0), period: int = 8) -> bytes:
    return struct.pack("=8i", 0, *axes, *turn, period)


def button(number: int, press: bool) -> bytes:
    return struct.pack("=8i", 1 if press else 2, number, int(press), 0, 0, 0, 0, 0)


class FakeDaemon:
    """A listening AF_UNIX socket like spacenavd's; `send` writes to the connected client."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.server.bind(str(path))
        self.server.listen(8)
        self.client: socket.socket | None = None
        self.accepted = threading.Event()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        try:
            self.client, _ = self.server.accept()
        except OSError:
            return
        self.accepted.set()

    def send(self, *events: bytes) -> None:
        assert self.accepted.wait(5.0)
        self.client.sendall(b"".join(events))

    def drop_client(self) -> None:
        """The daemon goes away (stopped, restarted): the connection closes."""
        assert self.accepted.wait(5.0)
        self.client.close()
        self.accepted.clear()
        threading.Thread(target=self._accept, daemon=True).start()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        self.server.close()


@pytest.fixture()
def daemon(tmp_path: Path) -> Iterator[FakeDaemon]:
    fake = FakeDaemon(tmp_path / "spnav.sock")
    yield fake
    fake.close()


class Clock:
    def __init__(self) -> None:
        self.t = 10.0

    def __call__(self) -> float:
        return self.t


def read_until(device: SpacenavDevice, clock: Clock, test: object, polls: int = 2000) -> object:
    for _ in range(polls):
        clock.t += 0.001
        reading = device.poll()
        if test(reading):
            return reading
    raise AssertionError("the device never got there")


def test_motion_and_buttons_in_the_device_frame(daemon: FakeDaemon) -> None:
    """The SpaceNavigator's tap on top as spacenavd sends it (x -8, y up -85, z away -20): the hand
    goes down and towards the user, as over hidraw; button 0 pressed and released."""
    x, y, z = struct.unpack("<3h", bytes.fromhex(NAVIGATOR_TAP[0])[1:])
    clock = Clock()
    device = SpacenavDevice(NAVIGATOR, SpacenavTransport(str(daemon.path)), clock=clock)
    device.open()
    assert daemon_running(str(daemon.path))
    assert describe_daemon(str(daemon.path)).split()[:2] == ["spacenavd", "running"]
    daemon.send(motion(hid_to_spacenavd(x, y, z)), button(0, True))
    reading = read_until(device, clock, lambda r: r.buttons == 1 and r.velocity[2] < 0.0)
    assert reading.velocity[1] < 0.0 and reading.velocity[0] == 0.0  # y towards the user; x in the dead zone
    from app.devices.hid import response

    settings = NAVIGATOR.spacemouse
    expected = settings.speed * response(np.array([x, -y, -z]) / 350, settings.deadband, settings.curve)
    assert reading.velocity == pytest.approx(expected, rel=1e-6)
    daemon.send(button(0, False), motion((0, 0, 0)))
    reading = read_until(device, clock, lambda r: r.buttons == 0 and not r.velocity.any())
    # A cap held dead still sends nothing through evdev: no stale stop on this backend.
    daemon.send(motion(hid_to_spacenavd(x, y, z)))
    read_until(device, clock, lambda r: r.velocity[2] < 0.0)
    for _ in range(500):
        clock.t += 0.001
        reading = device.poll()
    assert reading.velocity[2] < 0.0 and device.stale_stops == 0
    assert device.counter.parsed == 5 and device.counter.dropped == 0
    assert device.spec.name == "spacenavigator via spacenavd"
    device.close()


def test_daemon_gone_and_back_through_the_loop(daemon: FakeDaemon, tmp_path: Path) -> None:
    """The daemon closes the connection: the loop counts a disconnect, reopens, and reads again."""
    clock = Clock()
    core = LoopCore(SpacenavDevice(NAVIGATOR, SpacenavTransport(str(daemon.path)), clock=clock),
                    reopen_every=0.05)
    state = CouplingState(np.zeros(3), np.zeros(3), 0.0, 0.0)
    core.step(clock.t, state)
    assert core.connected and core.opens == 1
    daemon.send(motion((100, 0, 0)))
    for _ in range(50):
        clock.t += 0.001
        core.step(clock.t, state)
    assert core.reading is not None and core.reading.velocity[0] > 0.0
    daemon.drop_client()
    for _ in range(50):
        clock.t += 0.001
        core.step(clock.t, state)
        if not core.connected:
            break
    assert not core.connected and "closed the connection" in core.last_error
    for _ in range(200):
        clock.t += 0.001
        core.step(clock.t, state)
    assert core.connected and core.reconnects == 1
    daemon.send(motion((0, 0, 0)))


def test_no_daemon_is_a_disconnect_not_a_crash(tmp_path: Path) -> None:
    with pytest.raises(DeviceDisconnected, match="not running"):
        SpacenavTransport(str(tmp_path / "none.sock")).open()
    assert not daemon_running(str(tmp_path / "none.sock"))
    assert "not running" in describe_daemon(str(tmp_path / "none.sock"))


def test_auto_takes_spacenavd_when_the_node_cannot_be_opened(monkeypatch: pytest.MonkeyPatch) -> None:
    """A SpaceMouse Compact enumerated on a hidraw node this user may not open: with spacenavd
    running, `--device auto` reads it through the daemon (with the Compact's settings); without,
    it takes the node (the loop then says which rule to install)."""
    from app.devices import choice as choicemod

    profiles = load_profiles()
    info = {"path": b"/dev/hidraw5", "vendor_id": 0x256F, "product_id": 0xC635, "serial_number": ""}
    monkeypatch.setattr(choicemod, "_openable", lambda info: False)
    got = choose_device("auto", profiles, enumerate_fn=lambda: [info], spacenavd=lambda: True)
    assert got.backend == "spacenavd" and got.profile.name == "spacemouse-compact"
    assert got.spec.name == "spacemouse-compact via spacenavd" and got.uses_loop
    assert isinstance(got.create(), SpacenavDevice)
    got = choose_device("auto", profiles, enumerate_fn=lambda: [info], spacenavd=lambda: False)
    assert got.backend == "hid" and got.profile.name == "spacemouse-compact"
    assert choose_device("auto", profiles, enumerate_fn=lambda: [], spacenavd=lambda: True).backend == "spacenavd"
    assert not choose_device("auto", profiles, enumerate_fn=lambda: [], spacenavd=lambda: False).uses_loop
    assert choose_device("spacenavd", profiles).backend == "spacenavd"
