"""The exhibit loop: wall time drives the runtime, the latest snapshot is drawn, input moves the hand.

Each frame: poll input (the overlay sees it first when shown), draw the 3D scene of the
latest snapshot, flush, advance the sim by the wall time since the last frame, then draw
the overlay and swap.  The sim is the runtime in a physics process of its own (`vcreature
run`: it advances itself by wall time, `Runtime.advance` owning catch-up, and the advance
here only collects its snapshots) or in this process (tests: the advance runs the ticks,
while a software rasteriser's threads draw the flushed scene).

Keys: F1/Tab overlay, F2 extra panels (a study's experimenter panel), O exhibit/orbit camera
(orbit: right-drag or arrow keys), Space pause, period one control tick while paused, V visual
aids, R reset the scene (not in a study), F12 screenshot, Esc quit.  Mouse: moving moves the
hand (with Shift held, level); a left press on an apple or the creature, as seen, sends the hand
to it at its depth and grasps it (a press on nothing grasps the nearest apple in reach), and
releasing lets it go (thrown when moving); a touch screen's single touches arrive the same way.
"""

from __future__ import annotations

import os
import signal
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import glfw
import moderngl

from app.devices.choice import DeviceChoice
from app.devices.driver import LOST
from app.devices.mouse import PICK_SLACK, MouseDriver
from app.host.protocol import Resettable, Sim, Studied, Tunable
from app.host.remote import DEVICE_WINDOW_NICENESS, WINDOW_NICENESS, favour_physics
from app.host.start import start_sim
from app.input_map import InputMap
from app.render.camera import Camera, OrbitCamera, exhibit_camera
from app.render.common import Aids, RenderUnavailable, as_point
from app.render.face import look_of
from app.render.hand_cues import HandCues
from app.runtime import Snapshot
from app.signals import hold_signals, release_signals
from app.study.live import StudySpec
from app.study.session import END_SIGINT, END_SIGTERM, END_WINDOW_CLOSED, terminate_on_sigterm
from app.ui.overlay import Panel
from app.window.backends import HEADLESS_HINT, Event, Window, WindowUnavailable
from app.world.scene import Pick

#: Software rasterisers whose fill rate cannot draw the lit scene at full size and 30 fps.
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "software")
#: Shadow-map lookups per shaded pixel on a software renderer (the renderer's `shadow_taps`): one
#: bilinear tap, a 2x2 texel filter, where 4 taps (4x4) cost about a tenth of the frame
#: there; at half resolution the edges of the contact shadows stay as soft on screen.
SOFTWARE_SHADOW_TAPS = 1
SCREENSHOT_DIR_ENV = "VCREATURE_SCREENSHOT_DIR"
#: The PNG note (tEXt keyword) of an F12 screenshot giving the simulated time it shows, in seconds:
#: screenshots can be matched with a session's log, and a test can wait on simulated time.
SIM_TIME_NOTE = "Simulated time"
#: Shown to visitors in the exhibit view when nobody has moved the mouse for HINT_AFTER_S.
HINT = "Move the mouse: the blue hand is yours. Press on an apple to take it."
HINT_AFTER_S = 20.0
#: Degrees of (yaw, pitch) an arrow key turns the orbit camera by.
ORBIT_KEYS = {glfw.KEY_LEFT: (-4.0, 0.0), glfw.KEY_RIGHT: (4.0, 0.0), glfw.KEY_UP: (0.0, 3.0),
              glfw.KEY_DOWN: (0.0, -3.0)}
#: Shown at the top while simulated time stands still (Space), overlay or not.
PAUSED_CAPTION = "Paused - press Space to go on"

BLIT_VS = """
#version 330
out vec2 v_uv;
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    v_uv = p * 0.5 + 0.5;
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
BLIT_FS = """
#version 330
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 f_color;
void main() { f_color = vec4(texture(u_tex, v_uv).rgb, 1.0); }
"""


@dataclass
class Options:
    """How the exhibit starts: operator view shows overlay and aids; render_scale None = automatic."""

    operator: bool = False
    render_scale: float | None = None
    profile: str | None = None
    max_frames: int | None = None
    max_seconds: float | None = None
    hint: bool = True          # visitors' captions: idle hint, paused (off in studies: all participants alike)
    layout: str | None = None  # the app whose panel layout is kept between runs (None: built-in, not kept)


def aids_for(snapshot: Snapshot) -> Aids:
    """Visual aids from what the creature perceived and decided this tick."""
    thought = snapshot.thought
    decision = thought.decision
    touch = thought.touch
    contacts = tuple((as_point(p), float(q)) for p, q in zip(touch.position, touch.pressure, strict=False))
    target = as_point(decision.target) if decision.target is not None else None
    reach = tuple(as_point(p) for p in thought.motion.reach_targets.values() if p is not None)
    return Aids(fov_cone=True, gaze_ray=True, gaze_target=target, focus=decision.focus, contacts=contacts,
                reach_targets=reach)


class Meter:
    """Frame rate, real-time factor and control rate over the last `window` seconds of wall time."""

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self.samples: deque[tuple[float, float, int]] = deque()  # (wall, sim seconds, ticks)

    def add(self, wall: float, sim: float, ticks: int) -> None:
        """One frame at wall time `wall` that advanced `sim` seconds in `ticks` ticks."""
        self.samples.append((wall, sim, ticks))
        while len(self.samples) > 2 and self.samples[0][0] < wall - self.window:
            self.samples.popleft()

    def figures(self) -> tuple[float, float, float]:
        """(frames per second, simulated / wall seconds, control ticks per wall second)."""
        if len(self.samples) < 2:
            return 0.0, 0.0, 0.0
        span = self.samples[-1][0] - self.samples[0][0]
        if span <= 0:
            return 0.0, 0.0, 0.0
        sims = sum(s[1] for s in list(self.samples)[1:])
        ticks = sum(s[2] for s in list(self.samples)[1:])
        return (len(self.samples) - 1) / span, sims / span, ticks / span


class ExhibitApp:
    """The windowed exhibit: one sim (the runtime), one window, the renderer and the overlay."""

    def __init__(self, sim: Sim, window: Window, options: Options | None = None) -> None:
        self.sim = sim
        self.window = window
        self.mouse: MouseDriver = sim.mouse
        self.options = options or Options()
        self.ctx: moderngl.Context = window.ctx
        renderer_name = str(self.ctx.info.get("GL_RENDERER", "")).lower()
        software = any(s in renderer_name for s in SOFTWARE_RENDERERS)
        try:
            from app.render.renderer import Renderer

            # A software rasteriser gets a smaller shadow map (the same soft shadows, a third less fill),
            # FXAA (llvmpipe offers 4x multisampling, but it doubles the scene's cost there) and the
            # skin's lighter level of detail (its vertices are skinned on one thread there).
            self.renderer = Renderer(self.ctx, sim.creature, sim.config, shadow_size=512 if software else 1024,
                                     antialias="fxaa" if software else "auto", lite_skin=software,
                                     shadow_taps=SOFTWARE_SHADOW_TAPS if software else 4)
            self.renderer.prepare_fingers()
            self.blit = self.ctx.program(vertex_shader=BLIT_VS, fragment_shader=BLIT_FS)
        except RenderUnavailable as exc:
            raise WindowUnavailable(f"{exc} {HEADLESS_HINT}") from exc
        except moderngl.Error as exc:
            raise WindowUnavailable(f"the OpenGL driver refused a shader ({exc}). {HEADLESS_HINT}") from exc
        self.blit_vao = self.ctx.vertex_array(self.blit, [])
        self.render_scale = self.options.render_scale or (0.5 if software else 1.0)
        self._target: tuple[Any, Any, Any] | None = None
        self.overlay_shown = self.options.operator
        self.aids_shown = self.options.operator
        self.orbit_view = False
        self.orbit = OrbitCamera(yaw=35.0, pitch=18.0, distance=1.9)
        self.paused = False
        self.step_once = False
        self.end_reason = END_WINDOW_CLOSED  # what ended the loop, for a session's end row
        self.meter = Meter()
        self._right_drag: tuple[float, float] | None = None
        self._left_down = False  # the left button (or a touch) is down and asked for a grasp
        self._shift = False  # a Shift key is held: the hand moves level
        self._shots = 0
        self._last_move = -1e9  # the visitors' hint shows until the mouse first moves
        self._cursor_seen: tuple[float, float] | None = None
        self._event_xy: tuple[float, float] | None = None  # where the last move event put the cursor
        self.frame_times: list[float] = []
        self.panels: list[Panel] = []    # extra overlay panels (F2 shows or hides them)
        self.panels_shown = True
        self.overlay: Any = None
        self.gui: Any = None
        self._init_overlay()
        self.keys = InputMap()
        self.bind_keys()

    def _init_overlay(self) -> None:
        """Create the overlay and its moderngl ImGui renderer."""
        from app.ui.imgui_gl import ImGuiRenderer
        from app.ui.overlay import Overlay

        self.overlay = Overlay(self.options.profile, self.options.layout)
        try:
            self.gui = ImGuiRenderer(self.ctx)
        except moderngl.Error as exc:
            raise WindowUnavailable(f"the OpenGL driver refused the overlay's shader ({exc}). {HEADLESS_HINT}") \
                from exc

    # -- cameras ---------------------------------------------------------------------------------
    def camera(self) -> Camera:
        """The current view at the window's aspect."""
        w, h = self.window.framebuffer_size
        return self.orbit.camera(w / h) if self.orbit_view else exhibit_camera(w / h)

    # -- input -----------------------------------------------------------------------------------
    def handle(self, events: list[Event]) -> None:
        """Route events to the overlay, the keys and the mouse hand."""
        from imgui_bundle import imgui

        from app.window.imgui_platform import feed

        io = imgui.get_io()
        for event in events:
            gui = self.overlay_shown or bool(self.panels and self.panels_shown)
            if gui:
                feed(io, event)
            gui_mouse = gui and io.want_capture_mouse
            gui_keys = gui and io.want_text_input
            if event.kind in ("key", "button"):
                self._note_shift(event)
            if event.kind == "close":
                self.window.request_close()
            elif event.kind == "key" and event.action in (glfw.PRESS, glfw.REPEAT):
                self.keys.press(event.key, event.action == glfw.PRESS, typing=gui_keys)
            elif event.kind == "move":
                if self._right_drag is not None and self.orbit_view:
                    x0, y0 = self._right_drag
                    self.orbit.orbit(-(event.x - x0) * 0.4, (event.y - y0) * 0.3)
                    self._right_drag = (event.x, event.y)
                elif not gui_mouse:
                    self.mouse.point(self.camera(), (event.x, event.y), self.window.window_size, self._shift, event.t)
                    self._moved(event.x, event.y)
            elif event.kind == "button" and event.button == glfw.MOUSE_BUTTON_RIGHT:
                self._right_drag = self.window.cursor() if event.action == glfw.PRESS else None
            elif event.kind == "button" and event.button == glfw.MOUSE_BUTTON_LEFT:
                self._left_button(event.action == glfw.PRESS, gui_mouse, event.t)
            elif event.kind == "scroll" and not gui_mouse:
                self.mouse.push(self.camera(), event.dy, event.t)

    def _note_shift(self, event: Event) -> None:
        """Follow the Shift keys (move events carry no modifiers): from their own key events, and
        from a button's modifiers, which catch a Shift pressed while the window had no focus."""
        if event.kind == "key" and event.key in (glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT):
            self._shift = event.action != glfw.RELEASE
        elif event.kind == "button":
            self._shift = bool(event.mods & glfw.MOD_SHIFT)

    def _left_button(self, press: bool, gui_mouse: bool, at: float | None = None) -> None:
        """Left press: put the hand under the cursor (a touch arrives with no move before it), then
        ask for a grasp; release: let go, a throw when moving, with the velocity of the visitor's
        moves over the last 0.1 s by the events' own times (`at`: this event's; None, untimed:
        measured over the ticks).  Presses on the overlay are its own."""
        if press and not gui_mouse:
            # Where the last move event left the cursor (the window system sends a move before a
            # press, touches too): the cursor may be further on by now, with moves still queued.
            x, y = self._event_xy if self._event_xy is not None else self.window.cursor()
            pick = self.pick_at(x, y)
            if pick is not None:  # what the visitor pressed on: the hand goes to it, at its depth
                _, direction = self.camera().ray((x, y), self.window.window_size)
                self.mouse.aim(pick, direction, self.sim.config.pointer.radius, at)
            else:
                self.mouse.point(self.camera(), (x, y), self.window.window_size, self._shift, at)
            self._moved(x, y)
            self.sim.grab(pick.name if pick is not None else None)
            self._left_down = True
        elif not press and self._left_down:
            self.sim.release(None if at is None else self.mouse.throw_velocity_at(at))
            self._left_down = False

    def pick_at(self, x: float, y: float) -> Pick | None:
        """The apple or body part seen at window pixel (x, y), by a ray from the camera."""
        origin, direction = self.camera().ray((x, y), self.window.window_size)
        return self.sim.pick(origin, direction, PICK_SLACK)

    def _moved(self, x: float, y: float) -> None:
        """Note a visitor's mouse move (the window's first cursor report and jitter do not count)."""
        self._event_xy = (x, y)
        if self._cursor_seen is not None and abs(x - self._cursor_seen[0]) + abs(y - self._cursor_seen[1]) > 4:
            self._last_move = time.perf_counter()
        if self._cursor_seen is None or time.perf_counter() - self._last_move < 1.0:
            self._cursor_seen = (x, y)

    def bind_keys(self) -> None:
        """The exhibit's keys (see the module docstring), as one table."""
        keys = self.keys
        keys.bind(glfw.KEY_F1, self.toggle_overlay, "show or hide the operator overlay", typing=True)
        keys.bind(glfw.KEY_TAB, self.toggle_overlay, "show or hide the operator overlay")
        keys.bind(glfw.KEY_F2, self.toggle_panels, "show or hide the extra panels (a study's)", typing=True)
        keys.bind(glfw.KEY_ESCAPE, self.window.request_close, "quit")
        keys.bind(glfw.KEY_O, self.toggle_orbit, "exhibit or orbit camera")
        keys.bind(glfw.KEY_SPACE, lambda: self.set_paused(not self.paused), "pause or go on")
        keys.bind(glfw.KEY_PERIOD, self.step_tick, "one control tick", repeat=True, when=lambda: self.paused)
        keys.bind(glfw.KEY_V, self.toggle_aids, "show or hide the visual aids")
        keys.bind(glfw.KEY_F12, self.screenshot, "save a screenshot")
        keys.bind(glfw.KEY_R, self.reset_scene, "put the scene back as it started")
        for key, (yaw, pitch) in ORBIT_KEYS.items():
            keys.bind(key, lambda yaw=yaw, pitch=pitch: self.orbit.orbit(yaw, pitch), "turn the orbit camera",
                      repeat=True, when=lambda: self.orbit_view)

    def toggle_overlay(self) -> None:
        """F1 / Tab: the operator overlay."""
        self.overlay_shown = not self.overlay_shown

    def toggle_panels(self) -> None:
        """F2: the extra panels."""
        self.panels_shown = not self.panels_shown

    def toggle_orbit(self) -> None:
        """O: the exhibit camera or the orbit camera."""
        self.orbit_view = not self.orbit_view

    def toggle_aids(self) -> None:
        """V: the visual aids."""
        self.aids_shown = not self.aids_shown

    def step_tick(self) -> None:
        """Period: one control tick at the next frame (while paused)."""
        self.step_once = True

    def reset_scene(self) -> None:
        """R: the apples and the hand glide home and the body relaxes (the kiosk's reset); the
        mouse's hand starts again where the scene's hand starts.  Not in a study."""
        if not isinstance(self.sim, Resettable):
            return
        self.mouse.hold(self.sim.config.pointer.start)
        self._left_down = False
        self.sim.reset()

    def set_paused(self, paused: bool) -> None:
        """Stop or restart simulated time (Space, or a panel's Pause button)."""
        self.paused = paused
        self.sim.set_paused(paused)

    # -- drawing ---------------------------------------------------------------------------------
    def _scene_target(self, size: tuple[int, int]) -> Any:
        """The reduced-size framebuffer the scene is drawn into when render_scale < 1 (or None)."""
        if self.render_scale >= 0.999:
            return None
        inner = (max(int(size[0] * self.render_scale), 16), max(int(size[1] * self.render_scale), 16))
        if self._target is None or self._target[0].size != inner:
            if self._target is not None:
                for obj in self._target:
                    obj.release()
            tex = self.ctx.texture(inner, 4)
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            depth = self.ctx.depth_renderbuffer(inner)
            self._target = (tex, depth, self.ctx.framebuffer(color_attachments=[tex], depth_attachment=depth))
        return self._target

    def draw_scene(self, snapshot: Snapshot) -> None:
        """Draw the 3D scene of `snapshot`: into the window, or into the reduced-size target."""
        size = self.window.framebuffer_size
        aids = aids_for(snapshot) if self.aids_shown else None
        target = self._scene_target(size)
        if target is not None:
            target[2].use()
        else:
            self.window.begin_frame()
        self.renderer.render(snapshot.state, self.camera(), aids, look_of(snapshot.thought),
                             self.hand_cues(snapshot))

    def hand_cues(self, snapshot: Snapshot) -> HandCues:
        """What the visitor's hand shows this frame: closed while the button is down or it holds
        something; the outline on what it holds, else on what a press at the cursor would take."""
        held = snapshot.state.held
        hover = None
        if held is None and not self._left_down and self._cursor_seen is not None:
            pick = self.pick_at(*self._event_xy) if self._event_xy is not None else None
            hover = pick.name if pick is not None else None
        return HandCues(closed=self._left_down or held is not None, hover=hover, held=held)

    def draw_front(self, snapshot: Snapshot, dt: float) -> None:
        """Bring the scene to the window (scaled up if drawn smaller) and draw the overlay over it."""
        from imgui_bundle import imgui

        from app.ui.overlay import Status

        size = self.window.framebuffer_size
        if self._target is not None and self.render_scale < 0.999:
            self.window.begin_frame()
            self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
            self._target[0].use(0)
            self.blit["u_tex"].value = 0
            self.blit_vao.render(moderngl.TRIANGLES, vertices=3)
        lost = self.sim.input_status == LOST
        mouse_drives = lost or self.sim.input_status.startswith("mouse")  # a device's visitor holds it already
        idle = self.options.hint and mouse_drives and time.perf_counter() - self._last_move > HINT_AFTER_S
        panels = self.panels if self.panels_shown else []
        if not self.overlay_shown and not panels and self.paused and self.options.hint:
            # visitors' captions only: a study's participant sees no pause the experimenter made
            self.overlay.build_hint(PAUSED_CAPTION, self.window.window_size, dt, top=True)
            self.gui.render(imgui.get_draw_data(), size)
        elif not self.overlay_shown and not panels and (lost or idle):
            self.overlay.build_hint(LOST if lost else HINT, self.window.window_size, dt)
            self.gui.render(imgui.get_draw_data(), size)
        elif self.overlay_shown or panels:
            fps, rtf, hz = self.meter.figures()
            status = Status(fps, rtf, hz, self.sim.input_status, self.paused, "orbit" if self.orbit_view else "exhibit")
            self.overlay.build(snapshot, self.tunable, status, self.window.window_size, dt, panels,
                               full=self.overlay_shown)
            self.gui.render(imgui.get_draw_data(), size)

    @property
    def tunable(self) -> Any:
        """What the overlay's tuning panel changes: the sim, if it takes tuning (a replay does not)."""
        return self.sim if isinstance(self.sim, Tunable) else None

    def draw(self, dt: float) -> None:
        """Draw the latest snapshot and the overlay into the window's framebuffer."""
        snapshot = self.sim.snapshot
        self.draw_scene(snapshot)
        self.draw_front(snapshot, dt)

    def screenshot(self, path: str | Path | None = None) -> Path:
        """Write the frame now in the framebuffer as a PNG (F12: to $VCREATURE_SCREENSHOT_DIR or '.')."""
        from app.render.offscreen import write_png

        if path is None:
            folder = Path(os.environ.get(SCREENSHOT_DIR_ENV, "."))
            folder.mkdir(parents=True, exist_ok=True)
            self._shots += 1
            path = folder / f"vcreature-{self._shots:03d}.png"
        self.draw(1 / 60)
        t = self.sim.snapshot.state.t
        out = write_png(path, self.window.read_pixels(), {SIM_TIME_NOTE: f"{t:.3f}"})
        print(f"screenshot: {out}", flush=True)
        return out

    # -- the loop --------------------------------------------------------------------------------
    def run(self) -> int:
        """Run until the window closes (Esc, the close button, SIGTERM, or the option limits)."""
        previous = signal.getsignal(signal.SIGTERM)
        try:
            signal.signal(signal.SIGTERM, lambda *_: self.on_sigterm())
        except ValueError:  # not the main thread (tests)
            previous = None
        start = last = time.perf_counter()
        frames = 0
        try:
            while self.running():
                self.handle(self.window.poll())
                now = time.perf_counter()
                dt, last = now - last, now
                # The hand's target goes to the physics first, and the frame draws the newest snapshot
                # that came back: a mouse move reaches the screen a frame sooner than drawing first.
                self.sim.send_pointer()
                if self.step_once:
                    self.sim.step()
                    self.step_once = False
                before = self.sim.snapshot.state.t
                ticks = self.sim.advance(dt)
                self.after_advance()
                snapshot = self.sim.snapshot
                self.draw_scene(snapshot)
                self.window.flush()  # a software rasteriser's threads draw the scene meanwhile
                for snap in self.sim.drain():
                    self.overlay.history.record(snap)
                self.draw_front(snapshot, dt)
                self.window.end_frame()
                # (a kiosk's rebuilt runtime starts its time again: no negative figures)
                self.meter.add(time.perf_counter(), max(snapshot.state.t - before, 0.0), ticks)
                frames += 1
                self.frame_times.append(dt)
                if self.options.max_frames is not None and frames >= self.options.max_frames:
                    break
                if self.options.max_seconds is not None and now - start >= self.options.max_seconds:
                    break
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        return 0

    def running(self) -> bool:
        """Whether the loop goes on: until the window is asked to close."""
        return not self.window.should_close()

    def after_advance(self) -> None:
        """Called each frame once the sim has advanced (the kiosk acts on its controller's frame here)."""

    def on_sigterm(self) -> None:
        """SIGTERM: close the window, ending the loop (a session ends as terminated)."""
        self.end_reason = END_SIGTERM
        self.window.request_close()

    def close(self) -> None:
        """Release GL objects, the overlay and the window (the sim is the caller's)."""
        if self.gui is not None:
            self.gui.release()
        if self.overlay is not None:
            self.overlay.release()
        if self._target is not None:
            for obj in self._target:
                obj.release()
        self.renderer.release()
        self.window.close()


def run_window(profile: str | None = None, size: tuple[int, int] = (1280, 720), fullscreen: bool = False,
               operator: bool = False, backend: str = "glfw", render_scale: float | None = None,
               physics: str = "process", device: DeviceChoice | None = None, study: StudySpec | None = None,
               max_seconds: float | None = None) -> int:
    """`vcreature run` (and the windowed `vcreature study`, with `study`): open the exhibit window
    and run until it closes; returns the exit code."""
    from app.ui.study_panel import StudyPanel
    from app.window.backends import open_window

    if study is not None:
        terminate_on_sigterm()  # a session stopped while it starts still ends with its end row
    sim = start_sim(profile, physics, device, study=study)  # first: the physics process starts meanwhile
    if physics == "process":
        favour_physics(DEVICE_WINDOW_NICENESS if device is not None and device.uses_loop else WINDOW_NICENESS)
    title = "vcreature" if study is None else f"vcreature study {study.participant}"

    def make_app(window: Window) -> ExhibitApp:
        app = ExhibitApp(sim, window, Options(operator=operator, render_scale=render_scale, profile=profile,
                                              max_seconds=max_seconds, hint=study is None,
                                              layout="run" if study is None else "study"))
        if isinstance(sim, Studied):
            app.panels.append(StudyPanel(sim.study, app.set_paused))
        return app

    on_end = sim.study.close if isinstance(sim, Studied) else no_end
    return run_in_window(sim, lambda: open_window(backend, size, fullscreen, title), make_app, on_end)


def no_end(reason: str) -> None:
    """Nothing to tell when the window's loop ends (no session)."""


def run_in_window(sim: Sim, open_it: Callable[[], Window], make_app: Callable[[Window], ExhibitApp],
                  on_end: Callable[[str], None] = no_end) -> int:
    """Open the window, make the app and run it until it ends; returns its exit code.  Whatever
    fails on the way, the app, the window and the sim are released (the sim last); `on_end` hears
    why it ended (the window closed, SIGTERM, SIGINT) before the sim closes."""
    reason = END_WINDOW_CLOSED
    try:
        # Ctrl-C and SIGTERM wait while the window opens and its shaders compile: one arriving in
        # Mesa's shader compiler crashed the process (SIGSEGV) and lost the session's end reason.
        # The software rasteriser's threads, started meanwhile, keep them blocked for good, so
        # later signals reach the main thread only.
        held = hold_signals()
        try:
            window = open_it()
            try:
                app = make_app(window)
            except BaseException:
                window.close()
                raise
        except BaseException:
            release_signals(held)
            raise
        try:
            release_signals(held)  # one that came meanwhile is handled now
            return app.run()
        finally:
            reason = app.end_reason
            app.close()
    except KeyboardInterrupt:
        reason = END_SIGINT
        raise
    except SystemExit:  # SIGTERM before the window's loop took the signal over (see `run_window`)
        reason = END_SIGTERM
        raise
    finally:
        on_end(reason)
        sim.close()
