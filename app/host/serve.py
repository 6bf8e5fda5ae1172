"""The one loop of a child process that hosts a simulation; what it hosts is a `Mode`.

`serve` builds the mode (a `Failed` message if that fails), sends its opening messages, then
in each round answers the window's requests, lets the mode run for the wall time since the
last round and sends what it reports, and sleeps as long as the mode says.  It ends on `Quit`
or when the window's end of the pipe goes away (then it first answers the requests still in the
pipe, `last_words`), and always closes the mode (which closes its
session, runtime and counters).  The modes (`app.host.modes`): the exhibit (optionally with a
study session, optionally paced step by step for a device), the kiosk controller, and a
recorded session's replay.
"""

from __future__ import annotations

import signal
import time
from typing import Any, Protocol

from app.host.messages import Failed, FromChild, Quit, ToChild


class Mode(Protocol):
    """What a host process runs: built in the child from picklable arguments."""

    #: The child ignores SIGTERM too (the kiosk: systemd stops the window, which stops the child).
    ignore_sigterm: bool

    def opening(self) -> list[FromChild]:
        """The first messages (the first is the window's start signal: a snapshot or a batch)."""
        ...

    def handle(self, message: ToChild) -> list[FromChild]:
        """Answer one request of the window (Quit is the loop's)."""
        ...

    def run(self, dt: float) -> list[FromChild]:
        """Let `dt` wall seconds pass; what to report."""
        ...

    def pause(self) -> float:
        """Seconds to sleep before the next round (0: go on at once)."""
        ...

    def close(self) -> None:
        """Release everything the mode holds."""
        ...


def serve(conn: Any, mode_type: Any, *args: Any) -> None:
    """The child process's main: host `mode_type(*args)` over `conn` (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the window's to handle
    if mode_type.ignore_sigterm:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        mode: Mode = mode_type(*args)
    except Exception as error:  # reported to the window, which raises it there
        conn.send(Failed(f"{type(error).__name__}: {error}"))
        return
    try:
        for message in mode.opening():
            conn.send(message)
        last = time.perf_counter()
        while True:
            while conn.poll():
                request = conn.recv()
                if isinstance(request, Quit):
                    return
                for message in mode.handle(request):
                    conn.send(message)
            now = time.perf_counter()
            dt, last = now - last, now
            for message in mode.run(dt):
                conn.send(message)
            wait = mode.pause()
            if wait > 0:
                time.sleep(wait)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        last_words(conn, mode)  # the window went away
    finally:
        mode.close()


def last_words(conn: Any, mode: Mode) -> None:
    """Answer what the window sent before its end of the pipe went away (up to a Quit): a window
    that ends while this process is stuck sending to it has told it why first (a session's end
    reason), and the session must end with that reason, not as a closed window."""
    try:
        while conn.poll():
            request = conn.recv()
            if isinstance(request, Quit):
                return
            mode.handle(request)  # nobody is left to hear the answers
    except (EOFError, OSError):
        return
