"""`vcreature screenshot`: a scenario played headless to time T, one frame written through EGL.

The frame is drawn by the same renderer as the window and, when asked, the same overlay
(Dear ImGui drawn with moderngl on the EGL context), so screenshots, golden images and the
exhibit agree.  The overlay's history is filled from every tick played, as a live window's
would be.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.render.camera import Camera, exhibit_camera
from app.render.common import Aids, RenderUnavailable
from app.render.face import look_of
from app.runtime import Runtime, Snapshot
from app.window.backends import HEADLESS_HINT, NullWindow, WindowUnavailable


def play_to(scenario_path: Path | None, at: float, profile: str | None = None,
            seed: int | None = None) -> tuple[Runtime, list[Snapshot]]:
    """A runtime advanced to `at` seconds (a scenario's events, or nobody at the exhibit) and the
    snapshots of the last 10 s.  The caller closes the runtime."""
    from app.config import load_config
    from app.headless import configure, scenario_runtime
    from app.scenario import load_scenario

    if scenario_path is not None:
        scenario = load_scenario(scenario_path)
        config = configure(scenario, profile, seed)
        runtime = scenario_runtime(scenario, config)
    else:
        config = load_config(profile)
        runtime = Runtime(config)
    ticks = round(max(at, 0.0) / config.physics.control_dt)
    keep = int(10.0 / config.physics.control_dt)
    snapshots = [runtime.snapshot]
    for _ in range(ticks):
        snapshots.append(runtime.tick())
        if len(snapshots) > keep:
            snapshots.pop(0)
    return runtime, snapshots


def render_frame(runtime: Runtime, snapshots: list[Snapshot], size: tuple[int, int], overlay: bool = False,
                 aids: Aids | None = None, camera: Camera | None = None) -> np.ndarray:
    """One frame (height, width, 3) uint8 of the runtime's latest snapshot, with the overlay if asked."""
    from app.render.renderer import Renderer

    window = NullWindow(size)
    try:
        try:
            renderer = Renderer(window.ctx, runtime.world.creature, runtime.config)
        except RenderUnavailable as exc:
            raise WindowUnavailable(f"{exc}") from exc
        window.begin_frame()
        cam = camera if camera is not None else exhibit_camera(size[0] / size[1])
        renderer.render(runtime.snapshot.state, cam, aids, look_of(runtime.snapshot.thought))
        if overlay:
            draw_overlay(window, runtime, snapshots, size)
        image = window.read_pixels()
        renderer.release()
        return image
    finally:
        window.close()


def draw_overlay(window: NullWindow, runtime: Runtime, snapshots: list[Snapshot], size: tuple[int, int]) -> None:
    """Draw the overlay over what is in the window's framebuffer (status figures of a real-time run)."""
    from imgui_bundle import imgui

    from app.ui.imgui_gl import ImGuiRenderer
    from app.ui.overlay import Overlay, Status

    ui = Overlay()
    gui = ImGuiRenderer(window.ctx)
    try:
        for snap in snapshots:
            ui.history.record(snap)
        hz = 1.0 / runtime.config.physics.control_dt
        status = Status(None, 1.0, hz, "scenario (headless)")
        # ImGui settles its layout (auto-sized windows) over a frame or two before the one kept.
        for _ in range(3):
            window.begin_frame()
            ui.build(runtime.snapshot, runtime, status, size, 1 / 60)
        gui.render(imgui.get_draw_data(), size)
    finally:
        gui.release()
        ui.release()


def screenshot(out: Path, scenario: Path | None = None, at: float = 0.0, profile: str | None = None,
               size: tuple[int, int] = (1280, 720), overlay: bool = False, aids: bool = False,
               seed: int | None = None) -> Path:
    """Play, render and write `out`; returns the path.  Raises WindowUnavailable without EGL."""
    from app.render.offscreen import write_png
    from app.settings import SettingsError
    from app.window.app import aids_for

    if out.is_dir():
        raise SettingsError(str(out), "", "is a directory; give the PNG file to write")
    if not out.parent.exists():
        raise SettingsError(str(out), "", f"its folder {out.parent} does not exist")
    runtime, snapshots = play_to(scenario, at, profile, seed)
    try:
        image = render_frame(runtime, snapshots, size, overlay, aids_for(runtime.snapshot) if aids else None)
    except RenderUnavailable as exc:
        raise WindowUnavailable(f"cannot render the screenshot: {exc} {HEADLESS_HINT}") from exc
    finally:
        runtime.close()
    return write_png(out, image)
