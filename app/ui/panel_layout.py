"""The overlay's panels docked in two columns at the window's left and right edges, above the table.

An operator drags a panel by its title bar; let go, it docks at the nearer side edge, in the
column's order by height where it was dropped, the column packed from the top so nothing
overlaps and the table below (`band`, the table's far edge on screen) stays clear.  Where
each panel went is kept by Dear ImGui's own settings file (`imgui.ini` format), one per app
(`run`, `study`, `replay`, `kiosk`) in the user's config folder ($XDG_CONFIG_HOME/vcreature,
else ~/.config/vcreature), never in the project; the next start finds the panels where they
were, also at another window size (a panel on the right stays at the right edge).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from imgui_bundle import imgui

#: px between a docked panel and the window's edge, and between panels in a column.
MARGIN, GAP = 10.0, 8.0
#: Layout names become file names: letters, digits, '-' and '_' only.
NAME = re.compile(r"^[A-Za-z0-9_-]+$")


def layout_path(app: str) -> Path:
    """Where app `app` keeps its panel layout: $XDG_CONFIG_HOME/vcreature/<app>-panels.ini."""
    if not NAME.match(app):
        raise ValueError(f"layout name {app!r}: letters, digits, '-' and '_' only")
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "vcreature" / f"{app}-panels.ini"


@dataclass(frozen=True)
class Rect:
    """A panel's place on screen last frame (px, top-left origin)."""

    x: float
    y: float
    w: float
    h: float


class EdgeDock:
    """Where each docked panel goes this frame, from the columns of the frame before.

    The columns' order comes from last frame; the places are packed as the panels are drawn,
    so a panel below another follows its height in the same frame (the attention panel grows
    with what the creature senses, the history panel stays just below it)."""

    def __init__(self, imgui_ctx: Any) -> None:
        self.imgui_ctx = imgui_ctx
        self.rects: dict[str, Rect] = {}   # the panels drawn last frame
        self.order: list[str] = []         # panels in the order they were first drawn (ties in height)
        self.drawn_now: dict[str, Rect] = {}
        self.columns: dict[str, list[str]] = {"left": [], "right": []}
        self.width = 0.0

    def begin_frame(self, size: tuple[int, int]) -> None:
        """Sort last frame's panels into the two columns, for a window of `size` px."""
        if self.drawn_now:
            self.rects, self.drawn_now = self.drawn_now, {}
        self.width = float(size[0])
        moving = self.moving()
        for side in self.columns:
            self.columns[side] = sorted(
                (n for n, r in self.rects.items() if self.side(r) == side and n != moving),
                key=lambda n: (self.rects[n].y, self.order.index(n)))

    def side(self, rect: Rect) -> str:
        """The edge a panel docks at: the one nearer its centre."""
        return "left" if rect.x + rect.w / 2 < self.width / 2 else "right"

    def moving(self) -> str | None:
        """The panel the operator is dragging now, if any."""
        window = self.imgui_ctx.moving_window
        return None if window is None else str(window.name)

    def _column_of(self, name: str) -> tuple[str, int] | None:
        for side, column in self.columns.items():
            if name in column:
                return side, column.index(name)
        return None

    def top_of(self, name: str, default: tuple[float, float]) -> float:
        """Where panel `name` is drawn from, vertically, this frame (px): below the one above it
        in its column (as drawn this frame, else as last frame), or `default`'s y."""
        if name in self.drawn_now:
            return self.drawn_now[name].y
        where = self._column_of(name)
        if where is None:
            return default[1]
        side, index = where
        if index == 0:
            return MARGIN
        above = self.columns[side][index - 1]
        height = (self.drawn_now.get(above) or self.rects[above]).h
        return self.top_of(above, (MARGIN, MARGIN)) + height + GAP

    def place(self, name: str, default: tuple[float, float]) -> None:
        """Before imgui.begin(name): its docked place; the first time `default` (unless ImGui's
        settings file has one); nothing while it is being dragged."""
        where = self._column_of(name)
        if name == self.moving():
            return
        if where is None:
            imgui.set_next_window_pos(imgui.ImVec2(*default), imgui.Cond_.first_use_ever)
            return
        w = self.rects[name].w
        x = MARGIN if where[0] == "left" else self.width - w - MARGIN
        imgui.set_next_window_pos(imgui.ImVec2(x, self.top_of(name, default)), imgui.Cond_.always)

    def drawn(self, name: str) -> None:
        """After imgui.begin(name): note where the panel is."""
        pos, size = imgui.get_window_pos(), imgui.get_window_size()
        self.drawn_now[name] = Rect(float(pos.x), float(pos.y), float(size.x), float(size.y))
        if name not in self.order:
            self.order.append(name)
