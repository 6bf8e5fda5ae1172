"""The study report's figures, drawn with matplotlib (Agg, no display needed).

Each figure is drawn on an axes given to it, so the HTML page can embed each one as its own
inline SVG, while `--pdf` and `--png` put one session's four on one page.  matplotlib chooses
the ticks (round numbers of seconds), legends sit inside the plot area, and every axis names
its unit.  Artists given a gid get an SVG `<title>` (a tooltip in a browser) naming what they
mark, e.g. "marker at t=0.6 s: apple in hand".
"""

from __future__ import annotations

import html
import io
import re
from collections import Counter, defaultdict
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")  # files only: never a window, works without a display
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from app.study.report import SessionData

PALETTE = ("#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
#: The objects' own colours, as the window and its overlay draw them.
KNOWN_COLORS = {"redapple": "#d62728", "greenapple": "#2ca02c", "pointer": "#1f77b4", "table": "#8c564b"}
MARKER_COLOR = "#ff7f0e"
SCHEDULE_COLOR = "#666666"
PLAYER_COLOR, TABLE_COLOR = "#1f77b4", "#c7b299"
#: At most this many points per attention curve (a 10 min session has 30 000 ticks; a page of
#: that many points per object is slow to open and shows nothing more at 900 px).
MAX_POINTS = 1200
#: in: the page is about 960 px wide; 9 in at 100 px per inch leaves the margins.
WIDTH_IN = 9.0
#: Text stays text in the SVG (searchable, sharp at any zoom); fixed hash salt and no date, so
#: the same session gives the same page byte for byte.
RC = {"svg.fonttype": "none", "svg.hashsalt": "vcreature-report", "font.size": 9.0, "axes.titlesize": 9.0,
      "legend.fontsize": 8.0, "legend.framealpha": 0.85, "axes.spines.top": False, "axes.spines.right": False,
      "pdf.fonttype": 42}
METADATA = {"svg": {"Date": None, "Creator": "vcreature"}, "pdf": {"CreationDate": None, "Creator": "vcreature"},
            "png": {"Software": "vcreature"}}


#: For objects of no known kind: the palette less the known objects' colours (no second "red apple").
OTHER_COLORS = tuple(c for c in PALETTE if c not in KNOWN_COLORS.values())


def kinds_of(data: SessionData) -> dict[str, str]:
    """Object name -> its kind's label, for objects spawned under names of their own."""
    return {str(name): str(detail["label"]) for _, name, detail in data.of_kind("spawn") if "label" in detail}


def color_of(name: str, index: int, kinds: dict[str, str] | None = None) -> str:
    """An object's colour: its kind's own when known (the red apple red, also one spawned as
    "given"), else one of the other colours."""
    label = (kinds or {}).get(name, name).split("-")[0]
    return KNOWN_COLORS.get(label, OTHER_COLORS[index % len(OTHER_COLORS)])


def _time_axis(ax: Axes, length: float) -> None:
    ax.set_xlim(0.0, max(length, 1e-3))
    ax.xaxis.set_major_locator(MaxNLocator(nbins=10, steps=[1, 2, 2.5, 5, 10]))
    ax.set_xlabel("time t (s)")


def draw_attention(ax: Axes, data: SessionData) -> dict[str, str]:
    """Each object's total attention (a_bot + a_top) over time, schedule steps dashed grey and
    the experimenter's markers solid orange; returns tooltips by gid."""
    tips: dict[str, str] = {}
    series = {n: s for n, s in data.attention.items() if n != "table"}
    stride = max(1, len(data.t) // MAX_POINTS)
    t = data.t[::stride]
    kinds, used = kinds_of(data), Counter[str]()
    for i, (name, values) in enumerate(sorted(series.items())):
        color = color_of(name, i, kinds)
        used[color] += 1  # a second object of one colour (a spawned apple) is drawn dash-dotted
        line, = ax.plot(t, values[::stride], color=color, linewidth=1.4, label=name,
                        linestyle="-" if used[color] == 1 else "-.")
        line.set_gid(f"curve-{i}")
        tips[f"curve-{i}"] = name
    for k, (at, label, _) in enumerate(data.of_kind("schedule")):
        line = ax.axvline(at, color=SCHEDULE_COLOR, linestyle=(0, (4, 3)), linewidth=0.9,
                          label="schedule step" if k == 0 else None)
        line.set_gid(f"step-{k}")
        tips[f"step-{k}"] = f"{label} at t={at:g} s"
    for k, (at, note, _) in enumerate(data.of_kind("marker")):
        line = ax.axvline(at, color=MARKER_COLOR, linewidth=1.5, label="marker" if k == 0 else None)
        line.set_gid(f"marker-{k}")
        tips[f"marker-{k}"] = f"marker at t={at:g} s: {note}"
    _time_axis(ax, data.length)
    ax.yaxis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.set_ylabel("attention a_bot + a_top (1)")
    ax.grid(True, color="#e4e4e4", linewidth=0.6)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", ncols=2)
    return tips


def _segments(t: list[float], on: list[bool], dt: float) -> list[tuple[float, float]]:
    """Runs where `on` holds, as (start, width) in seconds."""
    out: list[tuple[float, float]] = []
    for at, v in zip(t, on, strict=True):
        if not v:
            continue
        if out and abs(out[-1][0] + out[-1][1] - (at - dt)) < dt * 0.5:
            out[-1] = (out[-1][0], at - out[-1][0])
        else:
            out.append((at - dt, dt))
    return out


def draw_bands(ax: Axes, data: SessionData, rows: list[tuple[str, list[bool]]], colors: dict[str, str],
               what: str) -> dict[str, str]:
    """One band per row, filled where the row holds (the focus on an object, a rule active)."""
    tips: dict[str, str] = {}
    for r, (name, on) in enumerate(rows):
        segments = _segments(data.t, on, data.dt)
        bars = ax.broken_barh(segments, (r - 0.4, 0.8), facecolors=colors.get(name, "#555555"))
        bars.set_gid(f"band-{r}")
        total = sum(w for _, w in segments)
        tips[f"band-{r}"] = f"{name}: {what} {total:.1f} s in {len(segments)} spell(s)"
    _time_axis(ax, data.length)
    ax.set_yticks(range(len(rows)), [name for name, _ in rows])
    ax.set_ylim(len(rows) - 0.5, -0.5)
    ax.tick_params(axis="y", length=0)
    ax.spines["left"].set_visible(False)
    ax.grid(True, axis="x", color="#e4e4e4", linewidth=0.6)
    ax.set_axisbelow(True)
    if not rows:
        ax.text(0.01, 0.5, "none", transform=ax.transAxes, va="center")
    return tips


def draw_focus(ax: Axes, data: SessionData) -> dict[str, str]:
    """The focus as a timeline: one row per object it looked at."""
    names = sorted({f for f in data.focus if f is not None})
    colors = {n: color_of(n, i, kinds_of(data)) for i, n in enumerate(names)}
    return draw_bands(ax, data, [(n, [f == n for f in data.focus]) for n in names], colors, "looked at")


def draw_rules(ax: Axes, data: SessionData) -> dict[str, str]:
    """Rule activations as a timeline."""
    names = sorted({r for rules in data.rules for r in rules})
    colors = {n: PALETTE[(i + 2) % len(PALETTE)] for i, n in enumerate(names)}
    return draw_bands(ax, data, [(n, [n in rules for rules in data.rules]) for n in names], colors, "active")


def touch_counts(data: SessionData) -> dict[str, Counter[str]]:
    """Touch onsets by body part, split into the visitor's side (hand, apples) and the table."""
    counts: dict[str, Counter[str]] = defaultdict(Counter)
    for _, part, detail in data.of_kind("touch_on"):
        counts[str(part)]["table" if detail.get("other") == "table" else "player"] += 1
    return counts


def draw_touches(ax: Axes, data: SessionData) -> dict[str, str]:
    """Touch onsets by body part as stacked horizontal bars (visitor, then table)."""
    tips: dict[str, str] = {}
    counts = touch_counts(data)
    parts = sorted(counts, key=lambda p: (-sum(counts[p].values()), p))
    rows = range(len(parts))
    player = [counts[p]["player"] for p in parts]
    table = [counts[p]["table"] for p in parts]
    for key, values, left, color, label in (("player", player, None, PLAYER_COLOR, "visitor (hand, apples)"),
                                             ("table", table, player, TABLE_COLOR, "table")):
        bars = ax.barh(list(rows), values, left=left, color=color, height=0.7, label=label)
        for r, (bar, n) in enumerate(zip(bars, values, strict=True)):
            bar.set_gid(f"touch-{key}-{r}")
            tips[f"touch-{key}-{r}"] = f"{parts[r]}: {n} {label}"
    ax.set_yticks(list(rows), parts)
    ax.set_ylim(len(parts) - 0.5 if parts else 0.5, -0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=8))
    ax.set_xlim(0, max([p + t for p, t in zip(player, table, strict=True)] + [1]) * 1.08)
    ax.set_xlabel("touch onsets (count)")
    ax.tick_params(axis="y", length=0)
    ax.grid(True, axis="x", color="#e4e4e4", linewidth=0.6)
    ax.set_axisbelow(True)
    if parts:
        ax.legend(loc="lower right")
    else:
        ax.text(0.01, 0.5, "no touches", transform=ax.transAxes, va="center")
    return tips


def _band_height(n: int) -> float:
    return 0.75 + 0.26 * max(n, 1)


def _sizes(data: SessionData) -> list[float]:
    """Heights (in) of the attention, focus, rules and touches figures."""
    return [2.7, _band_height(len({f for f in data.focus if f is not None})),
            _band_height(len({r for rules in data.rules for r in rules})), _band_height(len(touch_counts(data)))]


DRAW = (draw_attention, draw_focus, draw_rules, draw_touches)
TITLES = ("Attention of each object", "Focus", "Rule activations", "Touches by body part")


def _with_titles(svg: str, tips: dict[str, str]) -> str:
    """Give each artist group with a gid a <title> child (a tooltip in a browser)."""
    def add(match: re.Match[str]) -> str:
        gid = match.group(1)
        return f"{match.group(0)}<title>{html.escape(tips[gid])}</title>" if gid in tips else match.group(0)
    return re.sub(r'<g id="([^"]+)">', add, svg)


def figure_svgs(data: SessionData, index: int) -> list[str]:
    """Session `index`'s four figures as inline SVG (no XML prolog), in page order."""
    out = []
    with plt.rc_context(RC):
        for k, (draw, height) in enumerate(zip(DRAW, _sizes(data), strict=True)):
            fig = Figure(figsize=(WIDTH_IN, height), layout="constrained")
            tips = draw(fig.add_subplot(), data)
            buffer = io.StringIO()
            fig.savefig(buffer, format="svg", metadata=METADATA["svg"])
            text = buffer.getvalue()
            text = text[text.index("<svg"):]
            # unique ids across the page: every figure's ids get the session's and figure's prefix
            prefix = f"s{index}f{k}"
            text = _with_titles(text, tips)
            text = re.sub(r'id="([^"]+)"', rf'id="{prefix}-\1"', text)
            text = re.sub(r'(href|clip-path)="(url\()?#([^")]+)', rf'\1="\2#{prefix}-\3', text)
            out.append(text)
    return out


def session_figure(data: SessionData) -> Figure:
    """One session's four figures on one page (for PDF and PNG)."""
    with plt.rc_context(RC):
        sizes = _sizes(data)
        fig = Figure(figsize=(WIDTH_IN, sum(sizes) + 0.5), layout="constrained")
        fig.suptitle(f"{data.name}: participant {data.manifest.get('participant')}, protocol "
                     f"{data.manifest.get('protocol', {}).get('name')}, {data.length:.1f} s", fontsize=10)
        axes = fig.subplots(4, 1, height_ratios=sizes)
        for ax, draw, title in zip(axes, DRAW, TITLES, strict=True):
            draw(ax, data)
            ax.set_title(title, loc="left", fontweight="bold")
    return fig


def save_pdf(sessions: list[SessionData], path: Path) -> None:
    """All sessions' figures, one page per session, as a PDF."""
    with plt.rc_context(RC), PdfPages(path, metadata=METADATA["pdf"]) as pdf:
        for data in sessions:
            pdf.savefig(session_figure(data))


def save_png(data: SessionData, path: Path, dpi: float = 100.0) -> None:
    """One session's figures as a PNG (for slides and READMEs)."""
    with plt.rc_context(RC):
        session_figure(data).savefig(path, format="png", dpi=dpi, metadata=METADATA["png"])
