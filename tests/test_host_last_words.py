"""Messages between the window and its physics process survive how a window ends: a Ctrl-C in
the middle of reading one, and a window that goes away while the child is stuck sending to it
(what the window said first, the session's end reason, is still heard)."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time

import pytest

from app.host import serve as serve_module
from app.host.messages import EndStudy, HandTarget, Quit
from app.signals import whole

#: More than a pipe holds: the child's send of it blocks until the window reads or goes away.
BIG = b"x" * (4 << 20)


class Talkative:
    """A mode whose every round reports a big message, recording what it is asked and closed."""

    ignore_sigterm = False
    running = threading.Event()
    last: Talkative

    def __init__(self) -> None:
        self.handled: list = []
        self.closed = False
        Talkative.last = self

    def opening(self) -> list:
        """Nothing first."""
        return []

    def handle(self, message: object) -> list:
        """Remember the request."""
        self.handled.append(message)
        return []

    def run(self, dt: float) -> list:
        """A report bigger than the pipe."""
        Talkative.running.set()
        return [BIG]

    def pause(self) -> float:
        """No sleep."""
        return 0.0

    def close(self) -> None:
        """Remember being closed."""
        self.closed = True


def test_the_end_reason_sent_before_the_window_went_away_is_heard(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(serve_module.signal, "signal", lambda *args: None)  # serve runs in a thread here
    window, child = multiprocessing.Pipe()
    Talkative.running.clear()
    host = threading.Thread(target=serve_module.serve, args=(child, Talkative), daemon=True)
    host.start()
    assert Talkative.running.wait(30.0)
    host.join(0.3)  # it is stuck sending the big report, which nobody reads
    assert host.is_alive()
    window.send(EndStudy("interrupted (SIGINT)"))
    window.send(HandTarget((0.3, 0.0, 0.0)))
    window.send(Quit())
    window.send(EndStudy("not heard: after Quit"))
    window.close()  # the window's process is gone
    host.join(30.0)
    assert not host.is_alive()
    mode = Talkative.last
    assert mode.closed
    assert mode.handled == [EndStudy("interrupted (SIGINT)"), HandTarget((0.3, 0.0, 0.0))]


def test_a_ctrl_c_while_a_message_is_read_raises_once_it_is_read_whole() -> None:
    done = []

    def read() -> int:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # unmasked, Ctrl-C would raise here, half-way through the message
        done.append(True)
        return 7

    with pytest.raises(KeyboardInterrupt):
        whole(read)
    assert done == [True]
