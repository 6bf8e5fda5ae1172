"""The operator's overlay: what the creature attends to, its tuning, and how the loop runs.

Panels (Dear ImGui + ImPlot, drawn over the exhibit frame):
- Attention: every sensed item (visual, touch and, with memory, remembered) as a stacked bar
  of its top-down part (from zero, so Rule 2 compares its end with the t_touch line) and
  bottom-up part (so the bar's end is the total Rule 1 compares with t_look), with memory on
  the bottom-up part's surprise at its end and a ghost past the bar for the pull familiarity
  took away; the focus marked, the rules firing;
- History: each item's total attention over the last 10 s, and the focus as a timeline;
- Tuning: top-down weight per label, the gains and thresholds and (under a header) the
  memory and habituation keys, applied live through
  `Runtime.reconfigure`; save the values as a profile TOML, or reload one;
- a status line: frame rate, physics real-time factor, control rate, input device;
- any extra `Panel`s the window adds (a study's experimenter panel, a replay's controls),
  also drawn on their own when the rest is hidden.
The overlay only reads snapshots; it changes the creature only through `reconfigure`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from imgui_bundle import imgui, implot

from app.attention import AttentionState, habituation_gain
from app.config import CONFIG_DIR, Config, load_config
from app.runtime import Snapshot
from app.settings import SettingsError, get_dotted
from app.ui.colors import T_LOOK_COL, T_TOUCH_COL, item_color
from app.ui.panel_layout import GAP, MARGIN, EdgeDock, layout_path

HISTORY_S = 10.0
#: The docked panels' names (their keys in the layout file too).
ATTENTION, HISTORY, TUNING = "Attention", "History (last 10 s)", "Tuning (live)"
#: Panels move by their title bars (and dock at an edge when let go); sizes are the overlay's.
PANEL_FLAGS = imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
#: (dotted key, slider low, slider high, printf format) of the gains and thresholds.
GAINS = (
    ("attention.k_T", 0.0, 2.0, "%.3f"),
    ("attention.k_S", 0.0, 2.0, "%.3f"),
    ("attention.k_R", 0.0, 0.5, "%.3f"),
    ("attention.k_P", 0.0, 1.0e-4, "%.2e"),
    ("mind.t_look", 0.0, 1.0, "%.3f"),
    ("mind.t_touch", 0.0, 2.0, "%.3f"),
)
#: The memory, prediction and habituation keys ([memory] and k_U), under their own header.
MEMORY_GAINS = (
    ("attention.k_U", 0.0, 2.0, "%.3f"),
    ("memory.give_up", 0.1, 10.0, "%.2f s"),
    ("memory.weight", 0.0, 1.0, "%.2f"),
    ("memory.still_speed", 0.0, 0.5, "%.3f"),
    ("memory.table_deceleration", 0.0, 5.0, "%.2f"),
    ("memory.contact_gap", 0.0, 0.1, "%.3f"),
    ("memory.hand_coast", 0.0, 2.0, "%.2f s"),
    ("memory.expect_time", 0.01, 5.0, "%.2f s"),
    ("memory.surprise_decay", 0.01, 3.0, "%.2f s"),
    ("memory.surprise_cap", 0.0, 3.0, "%.2f"),
    ("memory.novelty", 0.0, 1.0, "%.2f"),
    ("memory.novelty_time", 0.01, 10.0, "%.2f s"),
    ("memory.bore_time", 0.1, 120.0, "%.1f s"),
    ("memory.recover_time", 0.1, 120.0, "%.1f s"),
    ("memory.habituation_depth", 0.0, 1.0, "%.2f"),
    ("memory.habituation_onset", 0.5, 6.0, "%.2f"),
    ("memory.change_surprise", 0.0, 3.0, "%.2f"),
    ("memory.min_dwell", 0.0, 1.0, "%.2f s"),
    ("memory.interrupt_surprise", 0.0, 3.0, "%.2f"),
    ("memory.retouch", 0.0, 5.0, "%.2f s"),
    ("memory.own_reach", 0.0, 5.0, "%.2f s"),
    ("memory.flow_hold", 0.0, 2.0, "%.2f s"),
    ("memory.touch_adapt", 0.01, 10.0, "%.2f s"),
    ("memory.ior", 0.0, 2.0, "%.2f"),
    ("memory.ior_time", 0.01, 5.0, "%.2f s"),
    ("memory.curiosity", 0.0, 2.0, "%.2f"),
    ("memory.patience", 0.0, 60.0, "%.1f s"),
    ("memory.glance", 0.0, 5.0, "%.2f s"),
    ("memory.quiet", 0.0, 1.0, "%.3f"),
    ("memory.boredom", 0.0, 5.0, "%.2f"),
    ("memory.glance_pull", 0.0, 1.0, "%.3f"),
)
TOP_DOWN_RANGE = (-10.0, 3.0)
DEFAULT_SAVE = str(CONFIG_DIR / "profiles" / "tuned.toml")

# Colours (r, g, b, a), chosen to read on the warm exhibit scene and on the dark panels.
TOP_DOWN_COL = (0.98, 0.62, 0.20, 1.0)
BOTTOM_UP_COL = (0.32, 0.66, 0.98, 1.0)
NEGATIVE_COL = (0.62, 0.40, 0.40, 1.0)
SURPRISE_COL = (0.93, 0.25, 0.55, 1.0)     # the part of bottom-up that surprise and novelty add
FAMILIAR_COL = (0.80, 0.80, 0.84, 0.30)    # the pull that familiarity took away, as a ghost past the bar
FOCUS_ROW_COL = (1.00, 0.86, 0.20, 0.16)
RULE_ON_COL = (0.25, 0.72, 0.40, 1.0)
RULE_OFF_COL = (0.30, 0.30, 0.33, 1.0)


class Tunable(Protocol):
    """What the overlay reads and tunes: a Runtime, or the window's sim standing in for one."""

    config: Config
    snapshot: Snapshot

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys live."""
        ...


class Panel(Protocol):
    """An extra panel drawn in the overlay's frame."""

    def draw(self, size: tuple[int, int]) -> None:
        """Lay the panel out (inside an ImGui frame)."""
        ...


@dataclass(frozen=True)
class Status:
    """The loop's figures for the status line (fps None: a single offscreen frame, no loop)."""

    fps: float | None
    realtime_factor: float
    control_hz: float
    device: str
    paused: bool = False
    view: str = "exhibit"


def item_label(kind: str, name: str, part: str) -> str:
    """How an attention item is named: a seen body by its name, a touch as `toucher@part`."""
    return f"{name}@{part}" if kind == "touch" else name


def attention_parts(att: AttentionState, config: Config | None) -> tuple[np.ndarray, np.ndarray]:
    """(surprise (K,), lost (K,)): the part of each item's a_bot that surprise and novelty add, and
    the pull familiarity took away (what a_bot and positive a_top would be unhabituated, less what
    they are); zeros where memory is off."""
    n = len(att.names)
    surprise = np.clip(att.column("surprise"), 0.0, np.maximum(np.asarray(att.a_bot, float), 0.0))
    if config is None or not config.memory.enabled or not n:
        return np.zeros(n), np.zeros(n)
    h = att.column("familiarity")
    gain = np.maximum(habituation_gain(h, config.memory), 1e-3)
    pull = np.maximum(np.asarray(att.a_top, float), 0.0) + np.maximum(np.asarray(att.a_bot, float), 0.0)
    return surprise, pull * (1.0 / gain - 1.0)


def col32(rgba: tuple[float, float, float, float]) -> int:
    """An ImGui packed colour from floats."""
    return imgui.color_convert_float4_to_u32(imgui.ImVec4(*rgba))


def tuning_values(config: Config) -> dict[str, float]:
    """The overlay's keys (gains, thresholds, every top-down label) and their values."""
    plain = config.to_dict()
    values = {key: float(get_dotted(plain, key)) for key, *_ in GAINS + MEMORY_GAINS}
    for label, weight in config.attention.top_down.items():
        values[f"attention.top_down.{label}"] = float(weight)
    return values


def profile_text(values: Mapping[str, float], base: Mapping[str, float], note: str = "") -> str:
    """A profile TOML of the tuning keys in `values` that differ from `base` (default.toml)."""
    tables: dict[str, dict[str, float]] = {}
    for key, value in values.items():
        if key in base and math.isclose(value, base[key], rel_tol=1e-9, abs_tol=1e-15):
            continue
        table, name = key.rsplit(".", 1)
        tables.setdefault(table, {})[name] = value
    lines = [f"# {note}" if note else "# Tuning saved from the vcreature overlay.",
             "# Only the keys that differ from config/default.toml."]
    for table in sorted(tables):
        lines += ["", f"[{table}]"]
        lines += [f"{name} = {value!r}" for name, value in sorted(tables[table].items())]
    return "\n".join(lines) + "\n"


class History:
    """The last `seconds` of every item's total attention and of the focus, per frame."""

    def __init__(self, seconds: float = HISTORY_S, every: float = 0.1) -> None:
        self.seconds = seconds
        self.every = every
        self.frames: deque[tuple[float, dict[str, float], str | None]] = deque()
        self._cache: tuple[float, Any] | None = None

    def record(self, snapshot: Snapshot) -> None:
        """Add the snapshot (once per simulated time; a paused loop adds nothing)."""
        t = snapshot.state.t
        if self.frames and t <= self.frames[-1][0]:
            if t == self.frames[-1][0]:
                return  # already recorded
            self.frames.clear()  # time went back: a new runtime, or a replay's play head moved back
        att = snapshot.thought.attention
        totals = {item_label(*att.key(i)): float(v) for i, v in enumerate(att.total)}
        focus = item_label(*att.key(att.focus)) if att.focus >= 0 else None
        self.frames.append((t, totals, focus))
        while self.frames and self.frames[0][0] < t - self.seconds:
            self.frames.popleft()

    def series(self) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Times (N,), per item its totals (N,) with NaN where it was not sensed, and per item
        its row in the focus timeline where it was the focus (NaN elsewhere).  Rebuilt at most
        every `every` simulated seconds: the plots need no more, and the frame rate gains."""
        now = self.frames[-1][0] if self.frames else 0.0
        if self._cache is not None and abs(now - self._cache[0]) < self.every:
            return self._cache[1]
        times = np.array([f[0] for f in self.frames], dtype=np.float64)
        keys: dict[str, None] = {}
        for _, totals, _ in self.frames:
            keys.update(dict.fromkeys(totals))
        series = {k: np.array([f[1].get(k, np.nan) for f in self.frames], dtype=np.float64) for k in keys}
        focus = np.array([f[2] or "" for f in self.frames], dtype=object)
        rows = {k: np.where(focus == k, float(row), np.nan) for row, k in enumerate(keys)}
        self._cache = (now, (times, series, rows))
        return times, series, rows


#: Where the exhibit camera shows the table's far edge, as a share of the window's height from the
#: top: the panels stay above it, over the room, so that the table and the apples stay in view.
TABLE_EDGE_SHARE = 0.60
#: The visitors' caption font: DejaVu Sans Bold from Debian's fonts-dejavu-core (a proportional
#: face with clear, open letters), else imgui's built-in one.
CAPTION_FONTS = ("/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
                 "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                 "/usr/share/fonts/dejavu/DejaVuSans-Bold.ttf")
#: Caption height: 1/24 of the screen (45 px on 1080 lines: about 2 cm on a 24" screen, the size
#: signage guides give for reading from 2 m), never under 22 px.
CAPTION_SHARE = 1.0 / 24.0
CAPTION_MIN_PX = 22.0
#: Near-white on a near-black pill at 85 %: contrast above 12:1 over any part of the scene.
CAPTION_FG = (1.0, 1.0, 0.98, 1.0)
CAPTION_BG = (0.03, 0.04, 0.06, 0.85)


def load_caption_font(io: Any) -> Any:
    """Add the caption font to ImGui's atlas (the panels keep the default font); None if none is installed."""
    for path in CAPTION_FONTS:
        if Path(path).is_file():
            io.fonts.add_font_default()  # first: the panels' font stays the default
            return io.fonts.add_font_from_file_ttf(path, 32.0)
    return None


def layout_file(layout: str | None) -> Path | None:
    """The panel layout file of app `layout`, its folder made; None for none (or a folder that
    cannot be made: the panels start from the built-in layout)."""
    if layout is None:
        return None
    path = layout_path(layout)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return path


class Overlay:
    """Builds the overlay's panels each frame; owns the ImGui and ImPlot contexts."""

    def __init__(self, profile: str | None = None, layout: str | None = None) -> None:
        """`layout`: the app's name under which the panels' places are kept between runs
        (None: the built-in layout, nothing read or written: screenshots, videos, benches)."""
        self.imgui_ctx = imgui.create_context()
        self.implot_ctx = implot.create_context()
        io = imgui.get_io()
        self.layout_file = layout_file(layout)
        io.set_ini_filename(str(self.layout_file) if self.layout_file is not None else "")
        self.dock = EdgeDock(self.imgui_ctx)
        io.config_flags &= ~imgui.ConfigFlags_.nav_enable_keyboard
        self._style()
        self.caption_font = load_caption_font(io)
        self.history = History()
        self.save_path = DEFAULT_SAVE
        self.load_path = profile or "default"
        self.message = ""
        self._default = tuning_values(load_config())
        # The tuning panel's values for the config they were read from: flattening the whole config
        # every frame cost the window about as much as drawing the panel.
        self._tuned: tuple[Config, dict[str, float]] | None = None

    @staticmethod
    def _style() -> None:
        """A dark, slightly translucent look with rounded corners that sits well over the scene."""
        imgui.style_colors_dark()
        style = imgui.get_style()
        style.window_rounding = 6.0
        style.frame_rounding = 3.0
        style.grab_rounding = 3.0
        style.window_border_size = 0.0
        style.item_spacing = imgui.ImVec2(6, 4)
        style.set_color_(imgui.Col_.window_bg, imgui.ImVec4(0.07, 0.08, 0.11, 0.82))
        style.set_color_(imgui.Col_.title_bg_active, imgui.ImVec4(0.16, 0.22, 0.34, 0.95))
        style.set_color_(imgui.Col_.title_bg, imgui.ImVec4(0.12, 0.15, 0.22, 0.90))
        style.set_color_(imgui.Col_.slider_grab, imgui.ImVec4(*TOP_DOWN_COL))
        style.set_color_(imgui.Col_.slider_grab_active, imgui.ImVec4(1.0, 0.78, 0.40, 1.0))

    def release(self) -> None:
        """Keep the panels' layout (when the app has one), destroy the ImPlot and ImGui contexts."""
        imgui.set_current_context(self.imgui_ctx)  # (another overlay may have been made since)
        implot.set_current_context(self.implot_ctx)
        if self.layout_file is not None:
            try:
                imgui.save_ini_settings_to_disk(str(self.layout_file))
            except OSError:  # a read-only home: the layout is not kept, the exhibit runs on
                pass
        implot.destroy_context(self.implot_ctx)
        imgui.destroy_context(self.imgui_ctx)

    # -- the frame -----------------------------------------------------------------------------
    def build(self, snapshot: Snapshot, runtime: Tunable | None, status: Status, size: tuple[int, int],
              dt: float, panels: Sequence[Panel] = (), full: bool = True) -> None:
        """Lay out every panel for this frame (between imgui.new_frame and imgui.render); with
        `full` False only the extra `panels`."""
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(float(size[0]), float(size[1]))
        io.delta_time = max(dt, 1e-4)
        imgui.new_frame()
        for panel in panels:
            panel.draw(size)
        if not full:
            imgui.render()
            return
        width, height = size
        left_w = min(430.0, 0.36 * width)
        right_w = min(340.0, 0.30 * width)
        config = runtime.config if runtime is not None else None
        self.dock.begin_frame(size)
        bottom = self._attention(snapshot, config, (MARGIN, MARGIN), left_w)
        band = TABLE_EDGE_SHARE * height - 6.0  # above the table's far edge: the table stays clear
        default = (MARGIN, bottom + GAP)
        if band - default[1] >= 110.0:  # small windows show the history only when it fits below the bars
            room = band - self.dock.top_of(HISTORY, default)
            self._history(default, (left_w, min(270.0, max(110.0, room))), config)
        if runtime is not None:
            self._tuning(runtime, (width - right_w - MARGIN, MARGIN), right_w)
        self._status(status, snapshot, size)
        if status.paused:
            self.caption(imgui.get_foreground_draw_list(), "Paused", size, top=True)
        imgui.render()

    def build_hint(self, text: str, size: tuple[int, int], dt: float, top: bool = False) -> None:
        """A frame with only a line of text for visitors over the exhibit view: bottom centre (or
        `top` centre, e.g. 'Paused'), in the caption font, light on a dark pill, readable from 2 m."""
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(float(size[0]), float(size[1]))
        io.delta_time = max(dt, 1e-4)
        imgui.new_frame()
        self.caption(imgui.get_foreground_draw_list(), text, size, top)
        imgui.render()

    def caption(self, dl: Any, text: str, size: tuple[int, int], top: bool = False) -> None:
        """Draw one caption line into the draw list `dl` (see build_hint)."""
        font = self.caption_font or imgui.get_font()
        font_size = max(CAPTION_MIN_PX, size[1] * CAPTION_SHARE)
        imgui.push_font(font, font_size)
        extent = imgui.calc_text_size(text)
        imgui.pop_font()
        width = min(extent.x, size[0] - 2.0 * font_size)
        x = (size[0] - width) / 2
        y = 0.9 * font_size if top else size[1] - 2.2 * font_size
        pad = 0.55 * font_size
        dl.add_rect_filled(imgui.ImVec2(x - pad, y - pad * 0.5),
                           imgui.ImVec2(x + width + pad, y + extent.y + pad * 0.5), col32(CAPTION_BG), font_size * 0.7)
        dl.add_text(font, font_size, imgui.ImVec2(x, y), col32(CAPTION_FG), text)

    # -- panels --------------------------------------------------------------------------------
    def _attention(self, snapshot: Snapshot, config: Config | None, pos: tuple[float, float], width: float) -> float:
        """The bars panel; returns its bottom edge (pixels)."""
        att, decision = snapshot.thought.attention, snapshot.thought.decision
        t_look = config.mind.t_look if config else 0.0
        t_touch = config.mind.t_touch if config else 0.0
        self.dock.place(ATTENTION, pos)
        imgui.set_next_window_size(imgui.ImVec2(width, 0.0), imgui.Cond_.always)
        imgui.begin(ATTENTION, None, PANEL_FLAGS)
        self.dock.drawn(ATTENTION)
        imgui.text_colored(imgui.ImVec4(*TOP_DOWN_COL), "top-down")
        imgui.same_line(0, 4)
        imgui.text_colored(imgui.ImVec4(*BOTTOM_UP_COL), "+ bottom-up")
        imgui.same_line(0, 14)
        imgui.text_colored(imgui.ImVec4(*T_LOOK_COL), "| t_look")
        imgui.same_line(0, 8)
        imgui.text_colored(imgui.ImVec4(*T_TOUCH_COL), "| t_touch")
        imgui.same_line(0, 14)
        imgui.text_colored(imgui.ImVec4(0.95, 0.70, 0.85, 1.0), "touch: who@part")
        if config is not None and config.memory.enabled:
            imgui.text_colored(imgui.ImVec4(*SURPRISE_COL), "surprise")
            imgui.same_line(0, 14)
            imgui.text_colored(imgui.ImVec4(*FAMILIAR_COL[:3], 0.9), "[familiar: pull lost]")
        n = len(att.names)
        a_top, a_bot = np.asarray(att.a_top, float), np.asarray(att.a_bot, float)
        surprise, lost = attention_parts(att, config)
        hi = max(0.1, 1.15 * t_look, 1.15 * t_touch,
                 1.1 * float(np.max(np.maximum(a_top, 0) + a_bot + lost)) if n else 0.0)
        lo = -0.22 * hi
        dl = imgui.get_window_draw_list()
        origin = imgui.get_cursor_screen_pos()
        avail = imgui.get_content_region_avail().x
        name_w, value_w, row_h = 158.0, 52.0, 19.0
        x0, x1 = origin.x + name_w, origin.x + avail - value_w

        def x_of(v: float) -> float:
            return x0 + (min(max(v, lo), hi) - lo) / (hi - lo) * (x1 - x0)

        top = origin.y
        rows_h = max(n, 1) * row_h
        dl.add_rect_filled(imgui.ImVec2(x0, top), imgui.ImVec2(x1, top + rows_h), col32((1, 1, 1, 0.05)), 3.0)
        order = sorted(range(n), key=lambda i: (att.kinds[i] != "visual", -float(att.total[i])))
        for row, i in enumerate(order):
            y = top + row * row_h
            if i == att.focus:
                dl.add_rect_filled(imgui.ImVec2(origin.x - 4, y), imgui.ImVec2(origin.x + avail, y + row_h),
                                   col32(FOCUS_ROW_COL), 3.0)
            label = item_label(*att.key(i))
            mark = "> " if i == att.focus else "  "
            touch = att.kinds[i] == "touch"
            color = (1.0, 0.9, 0.45, 1.0) if i == att.focus else ((0.95, 0.70, 0.85, 1.0) if touch
                                                                  else (0.86, 0.88, 0.92, 1.0))
            dl.add_text(imgui.ImVec2(origin.x, y + 2), col32(color), f"{mark}{label}"[:22])
            b0, b1 = y + 3, y + row_h - 3
            top_end = float(a_top[i])
            dl.add_rect_filled(imgui.ImVec2(min(x_of(0), x_of(top_end)), b0),
                               imgui.ImVec2(max(x_of(0), x_of(top_end)), b1),
                               col32(TOP_DOWN_COL if top_end >= 0 else NEGATIVE_COL), 2.0)
            total = float(a_top[i] + a_bot[i])
            dl.add_rect_filled(imgui.ImVec2(min(x_of(top_end), x_of(total)), b0 + 2),
                               imgui.ImVec2(max(x_of(top_end), x_of(total)), b1 - 2), col32(BOTTOM_UP_COL), 2.0)
            if surprise[i] > 0.0:  # the end of the bottom-up part: what surprise and novelty add
                dl.add_rect_filled(imgui.ImVec2(x_of(total - float(surprise[i])), b0 + 2),
                                   imgui.ImVec2(x_of(total), b1 - 2), col32(SURPRISE_COL), 2.0)
            if lost[i] > 0.0:  # a ghost past the bar: the pull familiarity took away
                dl.add_rect_filled(imgui.ImVec2(x_of(total), b0), imgui.ImVec2(x_of(total + float(lost[i])), b1),
                                   col32(FAMILIAR_COL), 2.0)
            if total < lo:
                dl.add_text(imgui.ImVec2(x0 + 2, y + 2), col32((1, 1, 1, 0.9)), "<<")
            dl.add_text(imgui.ImVec2(x1 + 6, y + 2), col32((0.86, 0.88, 0.92, 1.0)), f"{total:+.2f}")
        for value, color in ((0.0, (1, 1, 1, 0.35)), (t_look, T_LOOK_COL), (t_touch, T_TOUCH_COL)):
            x = x_of(value)
            dl.add_line(imgui.ImVec2(x, top - 2), imgui.ImVec2(x, top + rows_h + 2), col32(color), 1.5)
        if not n:
            dl.add_text(imgui.ImVec2(x0 + 8, top + 2), col32((0.7, 0.7, 0.7, 1)), "nothing sensed")
        imgui.dummy(imgui.ImVec2(avail, rows_h + 4))
        imgui.text("Rules:")
        for rule in ("look", "reach"):
            imgui.same_line()
            on = rule in decision.rules
            imgui.push_style_color(imgui.Col_.button, imgui.ImVec4(*(RULE_ON_COL if on else RULE_OFF_COL)))
            imgui.small_button(f"{rule}{' ON' if on else ''}##rule")
            imgui.pop_style_color()
        error = snapshot.thought.gaze_error_deg
        focus = item_label(*att.key(att.focus)) if att.focus >= 0 else "nothing"
        where = f"   (gaze {error:.1f} deg off)" if error is not None else ""
        mood = snapshot.thought.mood
        imgui.text(f"Focus: {focus}{where}   Mood: {mood.name}")
        bottom = imgui.get_window_pos().y + imgui.get_window_size().y
        imgui.end()
        return float(bottom)

    def _history(self, pos: tuple[float, float], size: tuple[float, float], config: Config | None) -> None:
        self.dock.place(HISTORY, pos)
        imgui.set_next_window_size(imgui.ImVec2(*size), imgui.Cond_.always)
        imgui.begin(HISTORY, None, PANEL_FLAGS | imgui.WindowFlags_.no_scrollbar)
        self.dock.drawn(HISTORY)
        times, series, focus_rows = self.history.series()
        now = float(times[-1]) if len(times) else 0.0
        plot_h = max(60.0, 0.55 * (size[1] - 40.0))
        if implot.begin_plot("##attention", imgui.ImVec2(-1, plot_h), implot.Flags_.no_mouse_text):
            implot.setup_axes("", "attention", 0, 0)
            implot.setup_axis_limits(implot.ImAxis_.x1, now - HISTORY_S, now, imgui.Cond_.always)
            finite = [v[np.isfinite(v)] for v in series.values()]
            values = np.concatenate(finite) if finite else np.zeros(1)
            lo = max(float(values.min()) if values.size else 0.0, -0.3)
            hi = max(float(values.max()) if values.size else 1.0, config.mind.t_touch if config else 0.0)
            implot.setup_axis_limits(implot.ImAxis_.y1, min(lo, 0.0) - 0.05, hi * 1.1 + 0.05, imgui.Cond_.always)
            implot.setup_legend(implot.Location_.east, implot.LegendFlags_.outside)
            for k, (key, ys) in enumerate(series.items()):
                color = imgui.ImVec4(*item_color(key, config, k))
                implot.plot_line(f"{key[:16]}##{key}", times, ys, implot.Spec(line_color=color, line_weight=2.0))
            if config is not None:
                flat = implot.InfLinesFlags_.horizontal | implot.ItemFlags_.no_legend
                for name, value, color in (("t_look", config.mind.t_look, T_LOOK_COL),
                                           ("t_touch", config.mind.t_touch, T_TOUCH_COL)):
                    implot.plot_inf_lines(name, np.array([value]), implot.Spec(line_color=imgui.ImVec4(*color),
                                                                               flags=flat))
            implot.end_plot()
        # The focus timeline: one row per item that held the focus in the window, in the plot's colours.
        colors = {key: k for k, key in enumerate(series)}
        focused = [key for key in series if np.isfinite(focus_rows[key]).any()]
        height = max(imgui.get_content_region_avail().y - 2.0, 40.0)
        plain = implot.Flags_.no_mouse_text | implot.Flags_.no_legend
        if implot.begin_plot("##focus", imgui.ImVec2(-1, height), plain):
            implot.setup_axes("", "focus", implot.AxisFlags_.no_tick_labels, 0)
            implot.setup_axis_limits(implot.ImAxis_.x1, now - HISTORY_S, now, imgui.Cond_.always)
            implot.setup_axis_limits(implot.ImAxis_.y1, -0.6, max(len(focused), 1) - 0.4, imgui.Cond_.always)
            if focused:
                implot.setup_axis_ticks(implot.ImAxis_.y1, [float(k) for k in range(len(focused))],
                                        [n[:14] for n in focused], False)
            for row, key in enumerate(focused):
                ys = np.where(np.isfinite(focus_rows[key]), float(row), np.nan)
                line = imgui.ImVec4(*item_color(key, config, colors[key]))
                implot.plot_line(key, times, ys, implot.Spec(line_color=line, line_weight=8.0))
            implot.end_plot()
        imgui.end()

    def _tuning(self, runtime: Tunable, pos: tuple[float, float], width: float) -> None:
        self.dock.place(TUNING, pos)
        imgui.set_next_window_size(imgui.ImVec2(width, 0.0), imgui.Cond_.always)
        imgui.begin(TUNING, None, PANEL_FLAGS)
        self.dock.drawn(TUNING)
        config = runtime.config
        if self._tuned is None or self._tuned[0] is not config:  # a frozen Config: new values, new object
            self._tuned = (config, tuning_values(config))
        values = self._tuned[1]
        labels = dict.fromkeys(runtime.config.attention.top_down)
        labels.update(dict.fromkeys(runtime.snapshot.thought.attention.labels))
        changes: dict[str, float] = {}
        imgui.push_item_width(width * 0.55)
        imgui.separator_text("Top-down weight per label")
        for label in labels:
            key = f"attention.top_down.{label}"
            value = values.get(key, 0.0)
            changed, new = imgui.slider_float(label, value, *TOP_DOWN_RANGE, "%.2f")
            if changed:
                changes[key] = float(new)
        imgui.separator_text("Bottom-up gains and thresholds")
        for key, low, high, fmt in GAINS:
            changed, new = imgui.slider_float(key.split(".")[-1], values[key], low, high, fmt)
            if changed:
                changes[key] = float(max(new, 0.0) if key.startswith("attention.") else new)
        if imgui.collapsing_header("Memory and habituation"):
            for key, low, high, fmt in MEMORY_GAINS:
                changed, new = imgui.slider_float(key.split(".")[-1], values[key], low, high, fmt)
                if changed:
                    changes[key] = float(max(new, low))
        imgui.pop_item_width()
        if changes:
            try:
                runtime.reconfigure(changes, "overlay")
            except SettingsError as error:
                self.message = str(error)
        imgui.separator_text("Profiles")
        imgui.push_item_width(width - 70)
        _, self.save_path = imgui.input_text("##save", self.save_path)
        imgui.pop_item_width()
        imgui.same_line()
        if imgui.button("Save"):
            self.message = self.save(runtime.config, self.save_path)
        imgui.push_item_width(width - 70)
        _, self.load_path = imgui.input_text("##load", self.load_path)
        imgui.pop_item_width()
        imgui.same_line()
        if imgui.button("Reload"):
            self.message = self.reload(runtime, self.load_path)
        if self.message:
            imgui.push_text_wrap_pos(width - 10)
            imgui.text_disabled(self.message)
            imgui.pop_text_wrap_pos()
        imgui.end()

    def _status(self, status: Status, snapshot: Snapshot, size: tuple[int, int]) -> None:
        fps = f"{status.fps:5.1f} fps" if status.fps is not None else "offscreen frame"
        text = (f"{fps}   physics {status.realtime_factor:4.2f}x real time   "
                f"control {status.control_hz:4.1f} Hz   input: {status.device}   t={snapshot.state.t:7.2f} s   "
                f"view: {status.view}{'   PAUSED (. steps)' if status.paused else ''}")
        imgui.set_next_window_pos(imgui.ImVec2(size[0] / 2, size[1] - 8.0), imgui.Cond_.always, imgui.ImVec2(0.5, 1.0))
        imgui.set_next_window_bg_alpha(0.7)
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.always_auto_resize
                 | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_saved_settings
                 | imgui.WindowFlags_.no_focus_on_appearing | imgui.WindowFlags_.no_nav)
        imgui.begin("##status", None, flags)
        imgui.text(text)
        imgui.end()

    # -- profiles ------------------------------------------------------------------------------
    def save(self, config: Config, path: str) -> str:
        """Write the tuning keys that differ from default.toml to `path`; returns what happened."""
        out = Path(path).expanduser()
        if out.suffix != ".toml":
            out = CONFIG_DIR / "profiles" / f"{path}.toml"
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(profile_text(tuning_values(config), self._default), encoding="utf-8")
        except OSError as error:
            return f"could not save: {error}"
        return f"saved {out}"

    def reload(self, runtime: Tunable, profile: str) -> str:
        """Load a profile (name or path) and apply its tuning keys live; returns what happened."""
        try:
            config = load_config(profile.strip() or "default")
            switches = {"memory.enabled": config.memory.enabled, "vision.line_of_sight": config.vision.line_of_sight}
            runtime.reconfigure({**tuning_values(config), **switches}, f"profile {profile}")
        except SettingsError as error:
            return str(error)
        return f"reloaded {profile}"
