"""sd_notify: READY=1, then WATCHDOG=1 at the configured rate, over a real AF_UNIX datagram socket."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.config import load_config
from app.kiosk.controller import KioskController
from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
from app.kiosk.notify import Heartbeat, NullNotifier, SdNotifier, notifier_from_env, watchdog_interval


@pytest.fixture
def listener(tmp_path: Path) -> Iterator[tuple[str, socket.socket]]:
    path = str(tmp_path / "notify.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.setblocking(False)
    yield path, sock
    sock.close()


def received(sock: socket.socket) -> list[str]:
    out = []
    while True:
        try:
            out.append(sock.recv(4096).decode())
        except BlockingIOError:
            return out


def test_null_notifier_without_socket() -> None:
    notifier = notifier_from_env({})
    assert isinstance(notifier, NullNotifier) and not notifier.enabled
    assert notifier.watchdog() is False and notifier.ready() is False


def test_datagrams_reach_the_socket(listener: tuple[str, socket.socket]) -> None:
    path, sock = listener
    notifier = notifier_from_env({"NOTIFY_SOCKET": path})
    assert isinstance(notifier, SdNotifier)
    notifier.ready("starting")
    notifier.watchdog()
    notifier.status("idle 3 s")
    notifier.stopping()
    assert received(sock) == ["READY=1\nSTATUS=starting", "WATCHDOG=1", "STATUS=idle 3 s", "STOPPING=1"]
    notifier.close()


def test_abstract_namespace() -> None:
    name = f"vcreature-test-{os.getpid()}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind("\0" + name)
    sock.settimeout(1.0)
    try:
        notifier = notifier_from_env({"NOTIFY_SOCKET": "@" + name})
        assert notifier.watchdog()
        assert sock.recv(100) == b"WATCHDOG=1"
    finally:
        sock.close()


def test_gone_socket_does_not_raise(tmp_path: Path) -> None:
    notifier = SdNotifier(str(tmp_path / "nobody.sock"))
    assert notifier.watchdog() is False and notifier.failed == 1


def test_heartbeat_rate_in_real_time(listener: tuple[str, socket.socket]) -> None:
    path, sock = listener
    beat = Heartbeat(SdNotifier(path), 0.05)
    start = time.monotonic()
    while time.monotonic() - start < 0.5:
        beat.beat(time.monotonic())
        time.sleep(0.002)
    pings = [m for m in received(sock) if m.startswith("WATCHDOG=1")]
    assert 9 <= len(pings) <= 11


def test_interval_respects_systemd() -> None:
    assert watchdog_interval(2.0, {}) == 2.0
    assert watchdog_interval(2.0, {"WATCHDOG_USEC": "10000000"}) == 2.0
    assert watchdog_interval(2.0, {"WATCHDOG_USEC": "1000000"}) == 0.5
    assert watchdog_interval(2.0, {"WATCHDOG_USEC": "junk"}) == 2.0


def test_frame_loop_pings_at_configured_rate_and_stops_when_it_hangs(listener: tuple[str, socket.socket]) -> None:
    path, sock = listener
    kiosk = with_kiosk_overrides(load_kiosk_config(), watchdog={"interval": 0.5})
    controller = KioskController(load_config(), kiosk, notifier=SdNotifier(path), clock=lambda: 0.0)
    try:
        for i in range(100):  # 2 s of 50 Hz frames
            controller.frame((), wall=i * 0.02)
        messages = received(sock)
        assert messages[0].startswith("READY=1")
        pings = [m for m in messages if m.startswith("WATCHDOG=1")]
        assert len(pings) == 4  # at 0, 0.5, 1.0, 1.5 s
        assert all("STATUS=" in m for m in pings)
        assert received(sock) == []  # the loop stopped: so did the pings
    finally:
        controller.close()
    assert received(sock) == ["STOPPING=1"]


def test_watchdog_stops_when_the_kiosk_physics_process_hangs(listener: tuple[str, socket.socket],
                                                             tmp_path: Path) -> None:
    """With the kiosk's simulation in its own process, the window's loop pings only while that
    process is heard from: frozen (SIGSTOP), the pings stop and systemd would restart the unit."""
    import signal

    from app.host.remote_kiosk import CHILD_SILENT_S, RemoteKiosk

    path, sock = listener
    kiosk = with_kiosk_overrides(load_kiosk_config(), watchdog={"interval": 0.2},
                                 counters={"db": str(tmp_path / "counters.sqlite3")},
                                 logs={"dir": str(tmp_path / "logs")})
    sim = RemoteKiosk(kiosk, None, ["default"], ["mouse"], "mouse", notifier_from_env({"NOTIFY_SOCKET": path}))
    try:
        def loop_for(seconds: float) -> list[str]:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                sim.advance(0.02)
                sim.frame([])
                time.sleep(0.02)
            return received(sock)

        alive = loop_for(1.5)
        assert any("READY=1" in m for m in alive)
        assert sum("WATCHDOG=1" in m for m in alive) >= 5
        os.kill(sim.proc.pid, signal.SIGSTOP)
        try:
            loop_for(CHILD_SILENT_S + 0.3)  # the last pings while it was still heard from
            frozen = loop_for(1.5)
        finally:
            os.kill(sim.proc.pid, signal.SIGCONT)
        assert not any("WATCHDOG=1" in m for m in frozen), "pings went on while the simulation hung"
        assert sum("WATCHDOG=1" in m for m in loop_for(1.5)) >= 3, "pings did not resume"
    finally:
        sim.close()
