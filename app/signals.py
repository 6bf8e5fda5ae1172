"""Signals held back while a window opens.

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

#: The signals a window holds back while it opens.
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
