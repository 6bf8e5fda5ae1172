"""What the visitor's hand shows in a frame: an outline on the apple under the cursor, a blue one
on the apple it holds, a closed hand while it holds, a shadow straight below it on the table."""

from __future__ import annotations

import glfw
import numpy as np

from app.render.hand_cues import HELD_COLOR, HOVER_COLOR
from app.window.backends import Event

SIZE = (640, 360)


def near(img: np.ndarray, color: tuple[float, float, float], tol: int = 30) -> np.ndarray:
    """Pixels within `tol` levels of an outline colour."""
    target = np.asarray(color) * 255
    return np.all(np.abs(img.astype(int) - target) < tol, axis=-1)


def frame(app) -> np.ndarray:
    app.draw(1 / 30)
    return app.window.read_pixels()


def pixel_of(app, point: np.ndarray) -> tuple[float, float]:
    x, y = app.camera().project(np.asarray(point)[None], SIZE)[0]
    return float(x), float(y)


def test_outlines_shadow_and_a_closing_hand(null_exhibit) -> None:
    app = null_exhibit(SIZE)
    runtime = app.sim.runtime
    for _ in range(3):
        runtime.tick()
    state = runtime.snapshot.state
    apple = state.obj_pos[state.names.index("greenapple")].copy()
    ax, ay = pixel_of(app, apple)
    around = (slice(int(ay) - 30, int(ay) + 30), slice(int(ax) - 30, int(ax) + 30))
    plain = frame(app)
    app.handle([Event("move", x=ax + 200, y=ay), Event("move", x=ax, y=ay)])  # the cursor on the apple
    hover = frame(app)
    assert near(hover[around], HOVER_COLOR).sum() > 3 * near(plain[around], HOVER_COLOR).sum() + 20
    open_hand = app.hand_cues(runtime.snapshot)
    assert open_hand.hover == "greenapple" and not open_hand.closed
    app.handle([Event("button", button=glfw.MOUSE_BUTTON_LEFT, action=glfw.PRESS)])
    for k in range(1, 7):  # lift it 12 cm
        app.handle([Event("move", x=ax, y=ay - 12.0 * k)])
        runtime.tick()
    for _ in range(15):
        runtime.tick()
    cues = app.hand_cues(runtime.snapshot)
    assert cues.held == "greenapple" and cues.closed
    held = frame(app)
    state = runtime.snapshot.state
    apple = state.obj_pos[state.names.index("greenapple")]
    hx, hy = pixel_of(app, apple)
    assert near(held[int(hy) - 35:int(hy) + 35, int(hx) - 35:int(hx) + 35], HELD_COLOR, 60).sum() > 20
    hand = state.obj_pos[state.names.index("pointer")]
    top = app.sim.config.scene.table_top
    sx, sy = pixel_of(app, np.array([hand[0], hand[1], top]))  # straight below the hand, on the table
    spot = (slice(int(sy) - 3, int(sy) + 4), slice(int(sx) - 3, int(sx) + 4))
    assert held[spot].mean() < plain[spot].mean() - 15, "no shadow straight below the hand"
