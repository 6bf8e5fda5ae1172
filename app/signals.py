"""Signals held back: while a window opens (`hold_signals`), and while a message is read
(`whole`).

A Ctrl-C or SIGTERM that arrived while Mesa's software renderer compiled the window's shaders
crashed the process (SIGSEGV in `ctx.program`, about 1 run in 20 with the machine loaded), and
a study session then ended as a closed window instead of with the signal's name.  So the window
blocks both while it opens: threads started meanwhile (the rasteriser's) inherit the block and
never take a signal, and one that came meanwhile is handled, in the main thread, once the
window is made.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any, TypeVar

#: The signals held back.  While a window opens: see above.  While a message is read from the
#: physics process's pipe: Ctrl-C or SIGTERM raising in the middle of one (a snapshot is several
#: reads) would leave the rest of it in the pipe, to be read as the start of the next, and every
#: later message unreadable.  (What the window sends is small, one write each, and a send that
#: blocks must stay interruptible.)
HELD = (signal.SIGINT, signal.SIGTERM)


def hold_signals() -> set[int] | None:
    """Block SIGINT and SIGTERM in this thread (and the threads it starts from now on); the mask
    to give `release_signals`, or None where that cannot be done (not the main thread, no
    `pthread_sigmask`)."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, HELD)


def release_signals(held: set[int] | None) -> None:
    """Restore the mask `hold_signals` replaced: a signal that came meanwhile is handled now."""
    if held is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


T = TypeVar("T")


def whole(transfer: Callable[[], T]) -> T:
    """Run one receive with SIGINT and SIGTERM held back: their handlers run, and raise, once the
    message is read whole.  (Masking the signal would not do: the process's other threads, a
    software rasteriser's, take it, and Python runs the handler in the main thread all the same.)
    Only the main thread sets handlers; elsewhere it just runs `transfer`."""
    if threading.current_thread() is not threading.main_thread():
        return transfer()
    caught: list[tuple[int, Any]] = []
    previous = {number: signal.signal(number, lambda n, frame: caught.append((n, frame)))
                for number in HELD}
    try:
        return transfer()
    finally:
        for number, handler in previous.items():  # (None: set outside Python; the default then)
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
        for number, frame in caught:
            handler = previous[number]
            if callable(handler):
                handler(number, frame)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(number)
