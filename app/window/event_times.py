"""When the visitor moved the mouse and pressed or let go its button: the input events' own times.

glfw hands a window its events when it polls, once a frame, and says nothing of when they
happened: a window drawing slowly (a loaded machine) gets a whole swing of the mouse at one
instant.  Under X11 every pointer event carries the X server's time of it (milliseconds), and
Xlib keeps the events it has read in a queue: just before glfw polls, `EventTimes.scan` walks
that queue (XCheckIfEvent with a predicate that takes nothing, so glfw still gets every event)
and notes the time of each motion and button event for the window, and the callbacks glfw then
makes take them in order (`motion`, `button`).  Server milliseconds become seconds of the
window's monotonic clock through the smallest delay seen from an event to its scan, so the
times keep their spacing.  Elsewhere (Wayland, another platform, an event that came in between
the scan and glfw's read) an event gets the time of its callback.
"""

from __future__ import annotations

import ctypes
import time
from collections import deque
from typing import Any

#: X event types (X.h) and the X buttons glfw reports as its left, middle and right.
BUTTON_PRESS, BUTTON_RELEASE, MOTION_NOTIFY = 4, 5, 6
#: Server time is 32-bit milliseconds: it wraps after about 49.7 days of the server running.
WRAP_MS = 1 << 32


class _XEvent(ctypes.Union):
    """Xlib's XEvent: 24 longs, the type first."""

    _fields_ = [("type", ctypes.c_int), ("pad", ctypes.c_long * 24)]


class _XPointerEvent(ctypes.Structure):
    """The head that XMotionEvent and XButtonEvent share, up to the button (Xlib.h)."""

    _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                ("display", ctypes.c_void_p), ("window", ctypes.c_ulong), ("root", ctypes.c_ulong),
                ("subwindow", ctypes.c_ulong), ("time", ctypes.c_ulong), ("x", ctypes.c_int), ("y", ctypes.c_int),
                ("x_root", ctypes.c_int), ("y_root", ctypes.c_int), ("state", ctypes.c_uint),
                ("button", ctypes.c_uint)]


_PREDICATE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(_XEvent), ctypes.c_void_p)


class EventTimes:
    """The times of a glfw window's pointer events: from the X server where glfw runs on X11."""

    def __init__(self, glfw: Any, window: Any) -> None:
        self._x11: Any = None
        self._display = None
        self._xwindow = 0
        self._found: list[tuple[int, int, int, int, int]] = []  # (type, ms, x, y, button) of one scan
        self._motions: deque[tuple[float, int, int]] = deque()  # (t, x, y) not yet taken by a callback
        self._buttons: deque[tuple[float, int, int]] = deque()  # (t, type, X button)
        self._offset: float | None = None  # monotonic seconds minus server seconds (least seen)
        self._epoch_ms = 0
        self._last_ms: int | None = None
        try:
            if glfw.get_platform() == glfw.PLATFORM_X11:
                self._display = glfw.get_x11_display()
                self._xwindow = int(glfw.get_x11_window(window))
                x11 = ctypes.CDLL("libX11.so.6")
                x11.XCheckIfEvent.argtypes = [ctypes.c_void_p, ctypes.POINTER(_XEvent), _PREDICATE, ctypes.c_void_p]
                x11.XCheckIfEvent.restype = ctypes.c_int
                self._x11 = x11
        except (AttributeError, OSError, TypeError):  # no X11 here, or a glfw without native access
            self._x11 = None
        self._event = _XEvent()
        self._predicate = _PREDICATE(self._note)  # kept referenced: Xlib calls it back

    @property
    def from_server(self) -> bool:
        """The times come from the X server (else from the callbacks)."""
        return self._x11 is not None

    def _note(self, _display: Any, event: Any, _arg: Any) -> int:
        """XCheckIfEvent's predicate: note a pointer event of the window; take none (0)."""
        head = ctypes.cast(event, ctypes.POINTER(_XPointerEvent)).contents
        if head.type in (BUTTON_PRESS, BUTTON_RELEASE, MOTION_NOTIFY) and head.window == self._xwindow:
            self._found.append((head.type, int(head.time), head.x, head.y, head.button))
        return 0

    def scan(self) -> None:
        """Note the times of the pointer events Xlib has queued (and reads now), before glfw polls."""
        if self._x11 is None:
            return
        self._found.clear()
        self._x11.XCheckIfEvent(self._display, ctypes.byref(self._event), self._predicate, None)
        now = time.monotonic()
        times = [self._server_s(ms) for _, ms, _, _, _ in self._found]
        if times:
            least = min(now - t for t in times)
            self._offset = least if self._offset is None else min(self._offset, least)
        for (kind, _, x, y, button), t in zip(self._found, times, strict=True):
            if kind == MOTION_NOTIFY:
                self._motions.append((t + self._offset, x, y))
            else:
                self._buttons.append((t + self._offset, kind, button))

    def _server_s(self, ms: int) -> float:
        """Server milliseconds as seconds, unwrapped across the 32-bit wrap."""
        if self._last_ms is not None and ms < self._last_ms - WRAP_MS // 2:
            self._epoch_ms += WRAP_MS
        self._last_ms = ms
        return (ms + self._epoch_ms) / 1000.0

    def motion(self, x: float, y: float) -> float:
        """The time of glfw's cursor move to (x, y): the first motion noted there (glfw skips
        motions that do not move the cursor), else now."""
        for k, (t, mx, my) in enumerate(self._motions):
            if mx == int(x) and my == int(y):
                for _ in range(k + 1):
                    self._motions.popleft()
                return t
        return time.monotonic()

    def button(self, press: bool, button: int) -> float:
        """The time of glfw's press (or release) of its `button` (0 left, 1 right, 2 middle), else now."""
        kind = BUTTON_PRESS if press else BUTTON_RELEASE
        xbutton = {0: 1, 1: 3, 2: 2}.get(button, button + 5)  # glfw's 3.. are X's 8.. (4-7 scroll)
        for k, (t, k_kind, k_button) in enumerate(self._buttons):
            if k_kind == kind and k_button == xbutton:
                del self._buttons[k]
                return t
        return time.monotonic()

    def now(self) -> float:
        """The time of an event with none of its own (keys, scrolling): now."""
        return time.monotonic()

    def forget(self) -> None:
        """Drop what no callback took by the end of a poll (events for which glfw made none)."""
        self._motions.clear()
        self._buttons.clear()
