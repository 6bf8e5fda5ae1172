"""Window backends behind one interface: a real glfw window and a null (EGL offscreen) one.

Both hand the exhibit loop the same things: a moderngl context, a framebuffer to draw the
frame into, input events in glfw's vocabulary (key codes, actions, buttons), and pixels
read back for screenshots.  The null window exists for tests and benchmarks without a
display: events are injected by the caller.  Anything that keeps a window from opening
(no display, no OpenGL 3.3 core context) is a `WindowUnavailable` saying what is missing
and that `vcreature scenario` runs headless.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.render.common import RenderUnavailable
from app.window.event_times import EventTimes

HEADLESS_HINT = "Run headless instead: vcreature scenario config/scenarios/demo.toml --trace out.jsonl"
BACKENDS = ("glfw", "null")


class WindowUnavailable(RenderUnavailable):
    """The window cannot open here: no display, no OpenGL 3.3 core context, a refused shader."""


@dataclass(frozen=True)
class Event:
    """One input event, in glfw's codes so that every backend speaks the same language.

    kind: 'key' (key, action, mods), 'char' (codepoint in key), 'move' (x, y window pixels),
    'button' (button, action, mods), 'scroll' (dx, dy), 'close'.  `t`: when the visitor made it,
    in seconds of the window's input clock (`event_times`), None where nothing says (an
    injected event without one): the hand's throw is measured over these times.
    """

    kind: str
    key: int = 0
    action: int = 0
    mods: int = 0
    x: float = 0.0
    y: float = 0.0
    button: int = 0
    dx: float = 0.0
    dy: float = 0.0
    t: float | None = None


class Window:
    """What the exhibit loop needs from a window; subclasses fill it in."""

    ctx: Any
    kind = "abstract"

    def poll(self) -> list[Event]:
        """Events since the last poll."""
        raise NotImplementedError

    def begin_frame(self) -> None:
        """Bind the framebuffer the frame is drawn into."""
        raise NotImplementedError

    def end_frame(self) -> None:
        """Show the frame (swap buffers)."""
        raise NotImplementedError

    def flush(self) -> None:
        """Start the driver on the queued drawing without waiting for it (glFlush)."""

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        """Pixels of the drawable (width, height)."""
        raise NotImplementedError

    @property
    def window_size(self) -> tuple[int, int]:
        """Size in window coordinates, the space mouse events come in."""
        return self.framebuffer_size

    def cursor(self) -> tuple[float, float]:
        """Mouse position in window coordinates."""
        return (0.0, 0.0)

    def should_close(self) -> bool:
        """True once a close was requested."""
        raise NotImplementedError

    def request_close(self) -> None:
        """Ask the loop to end after this frame."""
        raise NotImplementedError

    def read_pixels(self) -> np.ndarray:
        """The drawn frame (height, width, 3) uint8, top row first (call before `end_frame`)."""
        fbo = self.ctx.detect_framebuffer() if self.kind == "glfw" else self.fbo  # type: ignore[attr-defined]
        width, height = self.framebuffer_size
        data = fbo.read(viewport=(0, 0, width, height), components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(height, width, 3)[::-1].copy()

    def set_title(self, title: str) -> None:
        """The window's title, where there is one."""

    def set_cursor_visible(self, visible: bool) -> None:
        """Show or hide the mouse cursor, where there is one."""

    def cancel_close(self) -> None:
        """Undo a close request from the window system (a kiosk ignores it)."""

    def close(self) -> None:
        """Release the context and the window."""


class NullWindow(Window):
    """An EGL offscreen 'window' of a fixed size: for tests, screenshots and benchmarks."""

    kind = "null"

    def __init__(self, size: tuple[int, int] = (1280, 720), **_: object) -> None:
        from app.render.offscreen import create_context

        try:
            self.ctx = create_context()
        except RenderUnavailable as exc:
            raise WindowUnavailable(f"{exc} {HEADLESS_HINT}") from exc
        self.size = (int(size[0]), int(size[1]))
        self.fbo = self.ctx.framebuffer(color_attachments=[self.ctx.renderbuffer(self.size, 4)],
                                        depth_attachment=self.ctx.depth_renderbuffer(self.size))
        self.events: list[Event] = []
        self._close = False
        self._cursor = (0.0, 0.0)
        self.frames = 0

    def inject(self, event: Event) -> None:
        """Queue an input event for the next poll."""
        if event.kind == "move":
            self._cursor = (event.x, event.y)
        self.events.append(event)

    def poll(self) -> list[Event]:
        """Injected events since the last poll."""
        events, self.events = self.events, []
        if any(e.kind == "close" for e in events):
            self._close = True
        return events

    def begin_frame(self) -> None:
        """Bind the offscreen framebuffer."""
        self.fbo.use()

    def end_frame(self) -> None:
        """Wait for the frame to finish, as a swap would."""
        self.ctx.finish()
        self.frames += 1

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        """The fixed size."""
        return self.size

    def cursor(self) -> tuple[float, float]:
        """The last injected mouse position."""
        return self._cursor

    def should_close(self) -> bool:
        """True once a 'close' event was polled or `request_close` called."""
        return self._close

    def request_close(self) -> None:
        """End the loop."""
        self._close = True

    def cancel_close(self) -> None:
        """Forget a close request."""
        self._close = False

    def close(self) -> None:
        """Release the framebuffer and the context."""
        self.fbo.release()
        self.ctx.release()


class GlfwWindow(Window):
    """A glfw window with an OpenGL 3.3 core context, windowed or fullscreen."""

    kind = "glfw"

    def __init__(self, size: tuple[int, int] = (1280, 720), fullscreen: bool = False,
                 title: str = "vcreature", vsync: bool = True, monitor_index: int = 0,
                 decorated: bool = True, auto_iconify: bool = True) -> None:
        try:
            import glfw
        except Exception as exc:  # noqa: BLE001 - the glfw wheel raises ImportError or a library error
            raise WindowUnavailable(f"the glfw library cannot be loaded ({exc}). {HEADLESS_HINT}") from exc
        self.glfw = glfw
        glfw.set_error_callback(None)
        if not glfw.init():
            display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            why = (f"glfw could not connect to the display {display!r}" if display
                   else "there is no display (DISPLAY is not set)")
            raise WindowUnavailable(f"cannot open the exhibit window: {why}. {HEADLESS_HINT}")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.DOUBLEBUFFER, True)
        glfw.window_hint(glfw.DEPTH_BITS, 24)
        glfw.window_hint(glfw.DECORATED, bool(decorated))
        glfw.window_hint(glfw.AUTO_ICONIFY, bool(auto_iconify))
        monitor = None
        if fullscreen:
            monitors = glfw.get_monitors() or []
            monitor = monitors[monitor_index] if 0 <= monitor_index < len(monitors) else glfw.get_primary_monitor()
        width, height = size
        if monitor is not None:
            mode = glfw.get_video_mode(monitor)
            width, height = mode.size.width, mode.size.height
        self.window = glfw.create_window(int(width), int(height), title, monitor, None)
        if not self.window:
            glfw.terminate()
            raise WindowUnavailable("the display gave no OpenGL 3.3 core context (the graphics driver is too old "
                                    f"or missing). {HEADLESS_HINT}")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1 if vsync else 0)
        try:
            import moderngl

            self.ctx = moderngl.create_context(require=330)
        except Exception as exc:  # noqa: BLE001 - moderngl raises plain Exceptions
            self.close()
            raise WindowUnavailable(f"moderngl cannot use the window's OpenGL context ({exc}). {HEADLESS_HINT}") \
                from exc
        address = glfw.get_proc_address("glFlush")
        self._gl_flush = ctypes.CFUNCTYPE(None)(address) if address else None
        self.events: list[Event] = []
        self._callbacks: list[Callable[..., None]] = []
        self.times = EventTimes(glfw, self.window)
        self._install_callbacks()
        self._sizes = self._query_sizes()

    def _install_callbacks(self) -> None:
        """Turn glfw callbacks into queued Events with their times (kept referenced so they are not
        collected)."""
        glfw, push, times = self.glfw, self.events.append, self.times

        def key(_w: Any, k: int, _sc: int, action: int, mods: int) -> None:
            push(Event("key", key=k, action=action, mods=mods, t=times.now()))

        def char(_w: Any, cp: int) -> None:
            push(Event("char", key=cp, t=times.now()))

        def move(_w: Any, x: float, y: float) -> None:
            push(Event("move", x=x, y=y, t=times.motion(x, y)))

        def button(_w: Any, b: int, action: int, mods: int) -> None:
            push(Event("button", button=b, action=action, mods=mods, t=times.button(action == glfw.PRESS, b)))

        def scroll(_w: Any, dx: float, dy: float) -> None:
            push(Event("scroll", dx=dx, dy=dy, t=times.now()))

        def close(_w: Any) -> None:
            push(Event("close"))

        self._callbacks = [key, char, move, button, scroll, close]
        glfw.set_key_callback(self.window, key)
        glfw.set_char_callback(self.window, char)
        glfw.set_cursor_pos_callback(self.window, move)
        glfw.set_mouse_button_callback(self.window, button)
        glfw.set_scroll_callback(self.window, scroll)
        glfw.set_window_close_callback(self.window, close)

    def poll(self) -> list[Event]:
        """Process the window system's events and return them; sizes are read once here, since
        each query is a round trip to the X server (about a millisecond under Xvfb).  The events'
        times are noted from the X server's queue first (`event_times`)."""
        self.times.scan()
        self.glfw.poll_events()
        self.times.forget()
        self._sizes = self._query_sizes()
        events, self.events[:] = list(self.events), []
        return events

    def _query_sizes(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """(framebuffer size, window size) from glfw."""
        fw, fh = self.glfw.get_framebuffer_size(self.window)
        ww, wh = self.glfw.get_window_size(self.window)
        return (max(int(fw), 1), max(int(fh), 1)), (max(int(ww), 1), max(int(wh), 1))

    def begin_frame(self) -> None:
        """Bind the window's default framebuffer at its current size."""
        self.ctx.screen.use()
        self.ctx.viewport = (0, 0, *self.framebuffer_size)

    def flush(self) -> None:
        """glFlush through the context's own function pointer."""
        if self._gl_flush is not None:
            self._gl_flush()

    def end_frame(self) -> None:
        """Swap buffers."""
        self.glfw.swap_buffers(self.window)

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        """Drawable pixels at the last poll (differs from window_size on HiDPI screens)."""
        return self._sizes[0]

    @property
    def window_size(self) -> tuple[int, int]:
        """Window coordinates (mouse events) at the last poll."""
        return self._sizes[1]

    def cursor(self) -> tuple[float, float]:
        """Current mouse position."""
        x, y = self.glfw.get_cursor_pos(self.window)
        return (float(x), float(y))

    def should_close(self) -> bool:
        """The window was asked to close (title bar, Esc, a signal)."""
        return bool(self.glfw.window_should_close(self.window))

    def request_close(self) -> None:
        """Mark the window for closing."""
        self.glfw.set_window_should_close(self.window, True)

    def set_title(self, title: str) -> None:
        """Set the title bar text."""
        self.glfw.set_window_title(self.window, title)

    def set_cursor_visible(self, visible: bool) -> None:
        """Show or hide the mouse cursor over the window."""
        self.glfw.set_input_mode(self.window, self.glfw.CURSOR,
                                 self.glfw.CURSOR_NORMAL if visible else self.glfw.CURSOR_HIDDEN)

    def cancel_close(self) -> None:
        """Undo a close request (the kiosk ignores the window manager's close)."""
        self.glfw.set_window_should_close(self.window, False)

    def close(self) -> None:
        """Destroy the window and end glfw."""
        if getattr(self, "window", None):
            self.glfw.destroy_window(self.window)
            self.window = None
        self.glfw.terminate()


def open_window(backend: str = "glfw", size: tuple[int, int] = (1280, 720), fullscreen: bool = False,
                title: str = "vcreature") -> Window:
    """The window of the named backend ('glfw' or 'null'); raises WindowUnavailable."""
    if backend == "glfw":
        return GlfwWindow(size, fullscreen, title)
    if backend == "null":
        return NullWindow(size)
    raise WindowUnavailable(f"unknown window backend {backend!r}; choose one of {', '.join(BACKENDS)}")
