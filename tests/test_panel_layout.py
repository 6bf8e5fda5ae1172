"""The overlay's panels dock at the window's side edges above the table, and an app finds them
where the operator left them the next time it starts (the null EGL window, real ImGui frames)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import glfw
import pytest

from app.config import load_config
from app.host.start import local_sim
from app.ui.overlay import ATTENTION, HISTORY, TABLE_EDGE_SHARE, TUNING
from app.ui.panel_layout import MARGIN, layout_path
from app.window.app import ExhibitApp, Options
from app.window.backends import Event, WindowUnavailable, open_window

SIZE = (1280, 1000)


@pytest.fixture()
def opened(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator:
    """Opens ExhibitApps with the overlay shown, their layouts kept under `tmp_path`; opening one
    closes the one before (an app has one overlay, and its ImGui keeps its layout when it closes)."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    made: list = []

    def open_app(layout: str | None = "run", size: tuple[int, int] = SIZE) -> ExhibitApp:
        for app, sim in made:
            close(app, sim)
        try:
            window = open_window("null", size)
        except WindowUnavailable as exc:
            pytest.skip(str(exc))
        sim = local_sim(load_config())
        app = ExhibitApp(sim, window, Options(operator=True, render_scale=0.25, layout=layout))
        made.append((app, sim))
        frames(app, 3)  # ImGui fits the panels on the first frame
        return app

    yield open_app
    for app, sim in made:
        close(app, sim)


def close(app: ExhibitApp, sim: object) -> None:
    if app.window is not None and app.overlay is not None:
        app.close()
        sim.close()
        app.overlay = None


def frames(app: ExhibitApp, n: int, events: list[Event] | None = None) -> None:
    for k in range(n):
        if k == 0 and events:
            app.handle(events)
        app.draw(1 / 60)


def rects(app: ExhibitApp) -> dict:
    return dict(app.overlay.dock.drawn_now)


def drag(app: ExhibitApp, start: tuple[float, float], end: tuple[float, float], steps: int = 6) -> None:
    """Press at `start`, move to `end` in steps, let go: one event per frame, as ImGui takes them."""
    frames(app, 1, [Event("move", x=start[0], y=start[1])])
    frames(app, 1, [Event("button", button=glfw.MOUSE_BUTTON_LEFT, action=glfw.PRESS)])
    for k in range(1, steps + 1):
        x, y = start[0] + (end[0] - start[0]) * k / steps, start[1] + (end[1] - start[1]) * k / steps
        frames(app, 1, [Event("move", x=x, y=y)])
    frames(app, 1, [Event("button", button=glfw.MOUSE_BUTTON_LEFT, action=glfw.RELEASE)])
    frames(app, 3)


def test_built_in_layout_keeps_the_table_clear(opened) -> None:
    app = opened(layout=None)
    shown = rects(app)
    band = TABLE_EDGE_SHARE * SIZE[1]
    assert shown[ATTENTION].x == MARGIN and shown[HISTORY].x == MARGIN
    assert shown[HISTORY].y >= shown[ATTENTION].y + shown[ATTENTION].h  # stacked, no overlap
    assert shown[TUNING].x + shown[TUNING].w == pytest.approx(SIZE[0] - MARGIN)
    assert all(r.y + r.h <= band for r in shown.values())  # above the table's far edge


def test_a_moved_panel_docks_at_an_edge_and_is_there_after_a_restart(opened, tmp_path: Path) -> None:
    app = opened()
    before = rects(app)
    history, tuning = before[HISTORY], before[TUNING]
    # The history panel dragged by its title bar across the table, let go right of the centre,
    # low over the table: it docks at the right edge under the tuning panel, above the table.
    drag(app, (history.x + 60, history.y + 8), (0.62 * SIZE[0], 0.85 * SIZE[1]))
    after = rects(app)
    moved = after[HISTORY]
    assert moved.x + moved.w == pytest.approx(SIZE[0] - MARGIN, abs=1.0)
    assert moved.y >= after[TUNING].y + after[TUNING].h  # below the tuning panel, not over it
    assert moved.y + moved.h <= TABLE_EDGE_SHARE * SIZE[1]
    assert after[TUNING].y == pytest.approx(tuning.y)  # the panel already there stays
    assert after[ATTENTION].x == MARGIN
    close(app, app.sim)
    saved = layout_path("run")
    assert saved.parent == tmp_path / "vcreature" and "History (last 10 s)" in saved.read_text()
    # Another start of the same app finds it where it was; another app keeps its own layout.
    again = rects(opened())
    assert (again[HISTORY].x, again[HISTORY].y) == pytest.approx((moved.x, moved.y), abs=1.0)
    other = rects(opened(layout="study"))
    assert other[HISTORY].x == MARGIN
    # At another window size the panel keeps to the right edge.
    wide = rects(opened(size=(1600, 1000)))
    assert wide[HISTORY].x + wide[HISTORY].w == pytest.approx(1600 - MARGIN, abs=1.0)
