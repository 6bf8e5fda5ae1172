"""The windowed kiosk: the exhibit window over a kiosk sim, which runs a `KioskController`.

The sim is a `RemoteKiosk` (the controller and its runtime in a physics process of their
own, as `vcreature run` has it; the default) or a `LocalKiosk` (the controller in this
process), both `KioskSim`s.  Either way every key press goes to the controller: the window
acts on no key of its own, so Esc, Alt+F4, Ctrl+Q, Ctrl+W and the window manager's close request do nothing.
The operator chord and PIN open the operator menu, drawn here with imgui; its Quit ends the
loop with exit code 0.  While nobody interacts the attract caption is shown; the cursor is
hidden while a device, not the mouse, moves the hand.
"""

from __future__ import annotations

import logging

import glfw

from app.config import load_config
from app.devices.mouse import MouseDriver
from app.host.local import LocalKiosk
from app.host.protocol import KioskSim
from app.host.remote_kiosk import RemoteKiosk
from app.kiosk.controller import FrameResult, KioskController, open_controller
from app.kiosk.idle import Input
from app.kiosk.inputs import InputSwitch
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.operator import MenuView, key_from_glfw
from app.runtime import Snapshot
from app.signals import hold_signals, release_signals
from app.window.app import ExhibitApp, Options
from app.window.backends import Event, Window

MENU_TITLE = "Operator"
log = logging.getLogger("vcreature.kiosk")


class KioskApp(ExhibitApp):
    """The exhibit window in kiosk operation (see the module docstring)."""

    sim: KioskSim

    def __init__(self, sim: KioskSim, window: Window, options: Options | None = None) -> None:
        super().__init__(sim, window, options)  # type: ignore[arg-type]
        self.inputs: list[Input] = []
        self.result: FrameResult | None = None
        self.quit = False
        self.overlay_shown = False
        self.aids_shown = False
        self._cursor_shown: bool | None = None
        self._show_cursor()

    def bind_keys(self) -> None:
        """None of the window's own: every key press goes to the controller (`handle`)."""

    def _show_cursor(self) -> None:
        """The cursor is shown only while the mouse is the input device (a device that went away
        leaves the hand to the mouse: the cursor comes back)."""
        shown = self.sim.mouse_drives
        if shown != self._cursor_shown:
            self.window.set_cursor_visible(shown)
            self._cursor_shown = shown

    def handle(self, events: list[Event]) -> None:
        """Keys to the controller, the close request ignored, the mouse moves the hand."""
        for event in events:
            if event.kind in ("key", "button"):
                self._note_shift(event)
            if event.kind == "close":
                log.info("window close request ignored")
                self.window.cancel_close()
            elif event.kind == "key" and event.action == glfw.PRESS:
                self.sim.key(key_from_glfw(event.key, event.mods, glfw))
            elif event.kind == "move":
                self.mouse.point(self.camera(), (event.x, event.y), self.window.window_size, self._shift, event.t)
                self._moved(event.x, event.y)
                self.inputs.append(Input("move"))
            elif event.kind == "button" and event.button == glfw.MOUSE_BUTTON_LEFT:
                self._left_button(event.action == glfw.PRESS, False, event.t)
                self.inputs.append(Input("button"))
            elif event.kind == "scroll":
                self.mouse.push(self.camera(), event.dy, event.t)
                self.inputs.append(Input("scroll"))
        if self.window.should_close() and not self.quit:
            self.window.cancel_close()

    def apply(self, result: FrameResult) -> None:
        """Act on what the controller decided this frame."""
        self.result = result
        if result.reset_done:
            self.mouse.hold(self.sim.initial_pointer)
        self.overlay_shown = result.show_overlay
        if result.quit:
            self.quit = True
            self.window.request_close()

    def draw_front(self, snapshot: Snapshot, dt: float) -> None:
        """The scene is drawn; add the overlay (if the operator wants it), the caption and the menu."""
        from imgui_bundle import imgui

        super_overlay = self.overlay_shown
        if super_overlay:
            super().draw_front(snapshot, dt)  # brings the scene to the window and draws the overlay
        else:
            self._blit()
        result = self.result
        caption = result.caption if result is not None and result.menu is None else None
        menu = result.menu if result is not None else None
        if caption is None and menu is None:
            return
        size = self.window.window_size
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(float(size[0]), float(size[1]))
        io.delta_time = max(dt, 1e-4)
        if caption is not None and not super_overlay:
            self.overlay.build_hint(caption, size, dt)
            self.gui.render(imgui.get_draw_data(), self.window.framebuffer_size)
        if menu is not None:
            imgui.new_frame()
            draw_menu(menu, size)
            imgui.render()
            self.gui.render(imgui.get_draw_data(), self.window.framebuffer_size)

    def _blit(self) -> None:
        """Bring a reduced-size scene to the window (what the base class does before its overlay)."""
        import moderngl

        if self._target is not None and self.render_scale < 0.999:
            self.window.begin_frame()
            self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
            self._target[0].use(0)
            self.blit["u_tex"].value = 0
            self.blit_vao.render(moderngl.TRIANGLES, vertices=3)

    def running(self) -> bool:
        """Until the operator chose Quit (a close request alone is cancelled in `handle`)."""
        return not (self.quit and self.window.should_close())

    def after_advance(self) -> None:
        """Hand the frame's input events to the controller and act on what it decided."""
        inputs, self.inputs = self.inputs, []
        for result in self.sim.frame(inputs):
            self.apply(result)
        self._show_cursor()

    def on_sigterm(self) -> None:
        """SIGTERM (systemd stopping the unit): end the loop cleanly."""
        self.quit = True
        self.window.request_close()


def draw_menu(menu: MenuView, size: tuple[int, int]) -> None:
    """The operator's PIN prompt or menu as one centred imgui window (inside a new_frame)."""
    from imgui_bundle import imgui

    width = min(520.0, size[0] - 40.0)
    imgui.set_next_window_pos(imgui.ImVec2(size[0] / 2, size[1] / 2), imgui.Cond_.always, imgui.ImVec2(0.5, 0.5))
    imgui.set_next_window_size(imgui.ImVec2(width, 0.0), imgui.Cond_.always)
    flags = (imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_collapse
             | imgui.WindowFlags_.no_saved_settings)
    imgui.begin(MENU_TITLE, None, flags)
    if menu.state == "pin":
        imgui.text(menu.message or "Enter PIN")
        imgui.text(f"PIN: {menu.pin_mask}_")
        imgui.text_disabled("digits, Enter; Esc cancels")
    elif menu.state == "lockout":
        imgui.text("Locked after wrong PINs; try again later.")
    else:
        for i, item in enumerate(menu.items):
            if i == menu.selected:
                imgui.text_colored(imgui.ImVec4(1.0, 0.85, 0.3, 1.0), f"> {item}")
            else:
                imgui.text(f"  {item}")
        imgui.text_disabled("Up/Down and Enter, or a digit; Esc resumes")
        if menu.message:
            imgui.text(menu.message)
        for line in menu.status:
            imgui.text_wrapped(line)
    imgui.end()


def run_kiosk_window(kiosk: KioskConfig, profile: str | None = None, windowed: bool = False,
                     size: tuple[int, int] = (1280, 720), backend: str = "glfw",
                     render_scale: float | None = None, max_seconds: float | None = None,
                     verbose: bool = False, device: str | None = None, physics: str = "process") -> int:
    """`vcreature kiosk`: the exhibit window in kiosk operation until the operator quits; the exit
    code.  `profile` and `device` come first in the operator menu's lists (else the kiosk
    settings' first); `physics` 'process' runs the controller in its own process, 'inline' here."""
    from app.kiosk.notify import notifier_from_env
    from app.window.backends import GlfwWindow, open_window

    profiles = _first(profile, kiosk.input.profiles)
    devices = _first(device, kiosk.input.devices)
    fullscreen = kiosk.display.fullscreen and not windowed
    # The window first: where none can open, nothing (logs, counters) is touched.  Signals wait
    # while it opens and while its shaders compile (app/signals.py), not while the controller's
    # process starts: that process and the device loop it starts must hear SIGTERM.
    held = hold_signals()
    try:
        if backend == "glfw":
            window: Window = GlfwWindow(size, fullscreen, "vcreature", monitor_index=kiosk.display.monitor,
                                        decorated=windowed, auto_iconify=False)
        else:
            window = open_window(backend, size, fullscreen, "vcreature")
    except BaseException:
        release_signals(held)
        raise
    controller: KioskController | None = None
    try:
        release_signals(held)
        if physics == "process":
            sim: KioskSim = RemoteKiosk(kiosk, profiles[0], profiles, devices, devices[0],
                                                        notifier_from_env(), verbose)
        else:
            config = load_config(profiles[0])
            switch = InputSwitch(MouseDriver(config.pointer.start), config.pointer)
            controller = open_controller(config, kiosk, inner=switch, profiles=profiles, devices=devices,
                                         echo_log=verbose)
            sim = LocalKiosk(controller, switch)
    except BaseException:
        window.close()
        raise
    try:
        held = hold_signals()
        try:
            app = KioskApp(sim, window, Options(render_scale=render_scale, profile=profiles[0],
                                                max_seconds=max_seconds, layout="kiosk"))
        except BaseException:
            release_signals(held)
            window.close()
            raise
        try:
            release_signals(held)  # one that came meanwhile is handled now
            return app.run()
        finally:
            app.close()
    finally:
        sim.close()
        if controller is not None:
            controller.close()


def _first(chosen: str | None, configured: tuple[str, ...]) -> list[str]:
    """The configured names with `chosen` (if any) moved to the front."""
    names = list(configured)
    if chosen is None:
        return names
    return [chosen] + [n for n in names if n != chosen]
