"""systemd's sd_notify protocol with the stdlib socket module: READY=1, WATCHDOG=1, STATUS=...

systemd passes $NOTIFY_SOCKET (a path, or '@name' for the abstract namespace) to a
Type=notify service; each state change is one datagram.  `Heartbeat` is called from the
frame loop, never from a thread, so a hung loop stops the pings and systemd restarts the app
after WatchdogSec.  Without $NOTIFY_SOCKET every call is a no-op (`NullNotifier`).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping


class NullNotifier:
    """Nobody listens (not started by systemd): every notification is dropped."""

    enabled = False

    def notify(self, message: str) -> bool:
        """Drop the message."""
        return False

    def ready(self, status: str = "") -> bool:
        """READY=1 (dropped)."""
        return self.notify("READY=1" + (f"\nSTATUS={status}" if status else ""))

    def watchdog(self, status: str = "") -> bool:
        """WATCHDOG=1 (dropped)."""
        return self.notify("WATCHDOG=1" + (f"\nSTATUS={status}" if status else ""))

    def status(self, text: str) -> bool:
        """STATUS=... (dropped)."""
        return self.notify(f"STATUS={text}")

    def stopping(self) -> bool:
        """STOPPING=1 (dropped)."""
        return self.notify("STOPPING=1")

    def close(self) -> None:
        """Nothing to release."""


class SdNotifier(NullNotifier):
    """Sends datagrams to the notify socket; errors are swallowed (notifying must never crash the app)."""

    enabled = True

    def __init__(self, address: str) -> None:
        if not address:
            raise ValueError("empty notify socket address")
        # '@name' is Linux's abstract namespace: the leading byte is NUL on the wire.
        self.address = "\0" + address[1:] if address.startswith("@") else address
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
        self.sent = 0
        self.failed = 0

    def notify(self, message: str) -> bool:
        """Send one datagram; False when the socket is gone (systemd restarting, tests ended)."""
        try:
            self._sock.sendto(message.encode("utf-8"), self.address)
        except OSError:
            self.failed += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


def notifier_from_env(environ: Mapping[str, str] | None = None) -> NullNotifier:
    """An SdNotifier when $NOTIFY_SOCKET is set, else the NullNotifier."""
    env = os.environ if environ is None else environ
    address = env.get("NOTIFY_SOCKET", "")
    return SdNotifier(address) if address else NullNotifier()


def watchdog_interval(configured: float, environ: Mapping[str, str] | None = None) -> float:
    """The ping interval: the configured one, but at most half of systemd's $WATCHDOG_USEC."""
    env = os.environ if environ is None else environ
    try:
        usec = int(env.get("WATCHDOG_USEC", "0"))
    except ValueError:
        usec = 0
    return min(configured, usec / 2e6) if usec > 0 else configured


class Heartbeat:
    """Rate-limits WATCHDOG=1 to one per `interval` seconds of the caller's clock."""

    def __init__(self, notifier: NullNotifier, interval: float) -> None:
        self.notifier = notifier
        self.interval = interval
        self._last: float | None = None
        self.beats = 0
        self.is_ready = False

    def ready(self, status: str = "") -> None:
        """Tell systemd start-up is done (once)."""
        if not self.is_ready:
            self.notifier.ready(status)
            self.is_ready = True

    def beat(self, now: float, status: str = "") -> bool:
        """Ping if `interval` has passed since the last ping; returns whether it pinged."""
        if self._last is not None and now - self._last < self.interval:
            return False
        self._last = now
        self.beats += 1
        self.notifier.watchdog(status)
        return True
