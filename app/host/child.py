"""A child process hosting a simulation: start it, wait for its first message, talk to it, stop it.

The one place that spawns a host process (`serve.serve` with a mode runs in it).  Processes
are spawned, never forked: the window's process holds a GL context and threads.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Iterator
from typing import Any

from app.host.messages import Failed, FromChild, Quit, ToChild
from app.signals import whole

#: Longest wait for a child's first message (imports, building the world).
START_TIMEOUT_S = 60.0
#: Longest wait for a child to exit after Quit (it closes its runtime, session or counters), and
#: again after terminating it.
STOP_TIMEOUT_S = 5.0


class StartError(RuntimeError):
    """The child could not build what it hosts (or did not answer in time); says why."""


class ChildGone(RuntimeError):
    """The child process ended unexpectedly (its pipe closed)."""


class Child:
    """A spawned child running `target(conn, *args)`, and this side's end of its pipe; `name` says
    what it is in messages ('physics', 'replay').  A child that starts processes of its own (a
    device loop) must not be a daemon."""

    def __init__(self, target: Any, args: tuple[Any, ...], name: str, daemon: bool = True) -> None:
        self.name = name
        context = multiprocessing.get_context("spawn")
        self.conn, child = context.Pipe()
        self.proc = context.Process(target=target, args=(child, *args), name=f"vcreature-{name}", daemon=daemon)
        self.proc.start()
        child.close()

    def first(self, timeout: float = START_TIMEOUT_S) -> FromChild:
        """The child's first message; StartError (the child stopped) if it is a `Failed` or none
        comes within `timeout` seconds."""
        try:
            ready = self.conn.poll(timeout)
            message = whole(self.conn.recv) if ready else None
        except (EOFError, ConnectionResetError, OSError):
            message = None
        if message is None:
            self.stop()
            raise StartError(f"the {self.name} process did not start")
        if isinstance(message, Failed):
            self.stop()
            raise StartError(message.error)
        return message

    def wait(self, timeout: float = START_TIMEOUT_S) -> bool:
        """Whether a message is waiting, or comes within `timeout` seconds."""
        try:
            return bool(self.conn.poll(timeout))
        except (EOFError, ConnectionResetError, OSError):
            return False

    def send(self, message: ToChild) -> None:
        """Send one request; ChildGone if the child is gone."""
        try:
            self.conn.send(message)
        except (BrokenPipeError, ConnectionResetError, OSError) as exc:
            raise ChildGone(f"the {self.name} process ended unexpectedly") from exc

    def received(self) -> Iterator[FromChild]:
        """Every message waiting now; ChildGone if the child is gone."""
        try:
            while self.conn.poll():
                yield whole(self.conn.recv)
        except (EOFError, ConnectionResetError, OSError) as exc:
            raise ChildGone(f"the {self.name} process ended unexpectedly") from exc

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> None:
        """Ask the child to quit, wait, terminate it if it does not, close the pipe (idempotent)."""
        if self.conn.closed:
            return
        try:
            self.conn.send(Quit())
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass
        # What the child still sends is read and dropped meanwhile: a child that sent a snapshot a
        # tick into a pipe nobody read (a window ended before its first frame) stays stuck in that
        # send, never reads Quit (or the session's end before it) and is killed without its end row.
        deadline = time.monotonic() + timeout
        try:
            while self.proc.is_alive() and time.monotonic() < deadline:
                if self.conn.poll(0.02):
                    whole(self.conn.recv)
        except (EOFError, OSError):
            pass
        self.proc.join(timeout=max(deadline - time.monotonic(), 0.0))
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=timeout)
        self.conn.close()
