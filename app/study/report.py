"""`report`: one HTML page (inline SVG, no plotting library) and summary CSVs across sessions.

Per session: each object's attention (a_bot + a_top) over time with the schedule steps
(dashed) and the experimenter's markers (orange) marked, the markers and pauses as a list,
the focus as a timeline, rule activations, touches by body part, and per-minute
summaries (share of time looking at each object, gaze shifts, reaches, touches).  The same
per-minute figures for every session go to `minute_summary.csv` and `focus_share.csv`.
Touches count contacts made by anything but the table (the creature's own arms resting on
it are not interactions); gaze shifts are saccade onsets; reaches are onsets of the reach rule.
"""

from __future__ import annotations

import csv
import html
import json
import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.atomic import whole_folder
from app.bounds import MAX_DURATION
from app.study.store import database_path, is_finished, open_session, read_manifest

PALETTE = ("#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
KNOWN_COLORS = {"redapple": "#d62728", "greenapple": "#2ca02c", "pointer": "#1f77b4", "table": "#8c564b"}
WIDTH, PAD_L, PAD_R, PAD_T, PAD_B = 900, 110, 20, 12, 28
MAX_POINTS = 1200
MARKER_COLOR = "#ff7f0e"
#: The events listed under "Markers and pauses".
NOTED = ("marker", "pause", "resume")
REPORT_FILES = ("index.html", "minute_summary.csv", "focus_share.csv")
#: s: the shortest summary bin (finer says nothing a person could count, and makes millions of rows).
MIN_BIN = 0.1


class ReportError(Exception):
    """A report that cannot be written as asked (output files exist)."""


@dataclass
class SessionData:
    """What the report reads from one session database."""

    name: str
    manifest: dict[str, Any]
    finished: bool
    dt: float
    t: list[float] = field(default_factory=list)
    focus: list[str | None] = field(default_factory=list)
    rules: list[tuple[str, ...]] = field(default_factory=list)
    attention: dict[str, list[float]] = field(default_factory=dict)
    events: list[tuple[float, str, str | None, dict[str, Any]]] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  #: damaged rows left out, one line each

    @property
    def length(self) -> float:
        """Seconds of simulated time logged."""
        return self.t[-1] if self.t else 0.0

    def of_kind(self, kind: str) -> list[tuple[float, str | None, dict[str, Any]]]:
        """Events of one kind as (t, subject, detail)."""
        return [(t, s, d) for t, k, s, d in self.events if k == kind]


def load_session(session: str | Path) -> SessionData:
    """Read ticks, per-object attention and events from a session."""
    conn = open_session(session)
    source = str(database_path(session))
    try:
        skipped: list[str] = []
        manifest = read_manifest(conn, source, skipped)
        dt = manifest.get("control_dt", 0.02)
        data = SessionData(str(manifest.get("session_id", Path(session).name)), manifest, is_finished(conn),
                           float(dt) if isinstance(dt, (int, float)) and dt > 0 else 0.02)
        data.skipped = skipped
        for tick, t, focus, rules, trace in conn.execute("SELECT tick, t, focus, rules, trace FROM ticks "
                                                         "ORDER BY tick"):
            try:
                rule_names = tuple(json.loads(rules))
                items = [(str(item["name"]), float(item["a_bot"]) + float(item["a_top"]))
                         for item in json.loads(trace)["items"]]
            except (TypeError, ValueError, KeyError):
                skipped.append(f"{source}: table ticks, row tick = {tick}: rules or trace is damaged; row skipped")
                continue
            i = len(data.t)
            data.t.append(t)
            data.focus.append(focus)
            data.rules.append(rule_names)
            best: dict[str, float] = {}
            for name, total in items:
                best[name] = max(best.get(name, -math.inf), total)
            for name, value in best.items():
                series = data.attention.setdefault(name, [math.nan] * i)
                series.append(value)
            for series in data.attention.values():
                if len(series) < i + 1:
                    series.append(math.nan)
        for event_id, t, kind, subject, detail in conn.execute("SELECT id, t, kind, subject, detail FROM events "
                                                               "ORDER BY id"):
            try:
                parsed = json.loads(detail)
            except (TypeError, ValueError):
                skipped.append(f"{source}: table events, row id = {event_id}: detail is damaged; row skipped")
                continue
            data.events.append((t, kind, subject, parsed if isinstance(parsed, dict) else {}))
    finally:
        conn.close()
    return data


# -- per-minute summaries ---------------------------------------------------------------------
def minute_rows(data: SessionData, bin_s: float = 60.0) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(summary rows, focus-share rows) per bin of `bin_s` seconds."""
    bins = max(1, math.ceil(data.length / bin_s - 1e-9))
    summary, shares = [], []
    base = {"session": data.name, "participant": data.manifest.get("participant"),
            "protocol": data.manifest.get("protocol", {}).get("name"),
            "conditions": ";".join(data.manifest.get("protocol", {}).get("conditions", []))}
    for b in range(bins):
        lo, hi = b * bin_s, (b + 1) * bin_s

        def inside(t: float, lo: float = lo, hi: float = hi) -> bool:
            return lo < t <= hi + 1e-9 if lo > 0 else 0 <= t <= hi + 1e-9
        looked = Counter(f for t, f in zip(data.t, data.focus, strict=True) if inside(t))
        ticks = sum(looked.values())
        touches = [e for e in data.of_kind("touch_on") if inside(e[0]) and e[2].get("other") != "table"]
        summary.append({**base, "minute": b + 1, "start_s": lo, "end_s": min(hi, data.length),
                        "seconds": round(ticks * data.dt, 6),
                        "gaze_shifts": sum(1 for e in data.of_kind("saccade") if inside(e[0])),
                        "focus_changes": sum(1 for e in data.of_kind("focus") if inside(e[0])),
                        "reaches": sum(1 for e in data.of_kind("rule_on") if e[1] == "reach" and inside(e[0])),
                        "touches": len(touches),
                        "grabs": sum(1 for e in data.of_kind("grab") if inside(e[0])),
                        "markers": sum(1 for e in data.of_kind("marker") if inside(e[0]))})
        for obj, n in sorted(looked.items(), key=lambda kv: (-kv[1], str(kv[0]))):
            shares.append({**base, "minute": b + 1, "object": obj if obj is not None else "",
                           "share": round(n / ticks, 6) if ticks else 0.0})
    return summary, shares


# -- SVG --------------------------------------------------------------------------------------
def _color(name: str, index: int) -> str:
    return KNOWN_COLORS.get(name.split("-")[0], PALETTE[index % len(PALETTE)])


def _axis(length: float, height: int) -> tuple[str, Any]:
    """The time axis along the bottom and the t -> x function."""
    span = max(length, 1e-9)
    plot_w = WIDTH - PAD_L - PAD_R

    def x_of(t: float) -> float:
        return PAD_L + plot_w * t / span
    step = _nice_step(span)
    parts = [f'<line x1="{PAD_L}" y1="{height - PAD_B}" x2="{WIDTH - PAD_R}" y2="{height - PAD_B}" stroke="#444"/>']
    k = 0
    while k * step <= span + 1e-9:
        x = x_of(k * step)
        parts.append(f'<line x1="{x:.1f}" y1="{height - PAD_B}" x2="{x:.1f}" y2="{height - PAD_B + 4}" stroke="#444"/>'
                     f'<text x="{x:.1f}" y="{height - 8}" font-size="11" text-anchor="middle">{_fmt(k * step)}</text>')
        k += 1
    parts.append(f'<text x="{WIDTH - PAD_R}" y="{height - PAD_B - 4}" font-size="11" text-anchor="end">t (s)</text>')
    return "".join(parts), x_of


def _nice_step(span: float) -> float:
    raw = span / 10.0
    mag = 10 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def _fmt(v: float) -> str:
    return f"{v:g}" if abs(v) >= 1 or v == 0 else f"{v:.2g}"


def attention_svg(data: SessionData) -> str:
    """Each object's total attention over time, schedule steps as dashed lines, markers solid."""
    height = 260
    series = {n: s for n, s in data.attention.items() if n != "table"}
    values = [v for s in series.values() for v in s if not math.isnan(v)]
    lo, hi = (min(values + [0.0]), max(values + [1.0])) if values else (0.0, 1.0)
    hi = hi if hi > lo else lo + 1.0
    axis, x_of = _axis(data.length, height)
    plot_h = height - PAD_T - PAD_B

    def y_of(v: float) -> float:
        return PAD_T + plot_h * (1 - (v - lo) / (hi - lo))
    parts = [axis]
    for v in (lo, (lo + hi) / 2, hi):
        parts.append(f'<line x1="{PAD_L}" y1="{y_of(v):.1f}" x2="{WIDTH - PAD_R}" y2="{y_of(v):.1f}" stroke="#ddd"/>'
                     f'<text x="{PAD_L - 6}" y="{y_of(v) + 4:.1f}" font-size="11" text-anchor="end">{v:.2f}</text>')
    for t, label, _ in data.of_kind("schedule"):
        parts.append(f'<line x1="{x_of(t):.1f}" y1="{PAD_T}" x2="{x_of(t):.1f}" y2="{height - PAD_B}" stroke="#888" '
                     f'stroke-dasharray="4 3"><title>{html.escape(str(label))} at t={t:g} s</title></line>')
    for t, note, _ in data.of_kind("marker"):
        parts.append(f'<line x1="{x_of(t):.1f}" y1="{PAD_T}" x2="{x_of(t):.1f}" y2="{height - PAD_B}" '
                     f'stroke="{MARKER_COLOR}" stroke-width="1.5"><title>marker at t={t:g} s: '
                     f'{html.escape(str(note))}</title></line>')
    stride = max(1, len(data.t) // MAX_POINTS)
    for i, (name, s) in enumerate(sorted(series.items())):
        points, path = [], []
        for k in range(0, len(s), stride):
            if math.isnan(s[k]):
                if points:
                    path.append(points)
                points = []
                continue
            points.append(f"{x_of(data.t[k]):.1f},{y_of(s[k]):.1f}")
        if points:
            path.append(points)
        color = _color(name, i)
        for p in path:
            parts.append(f'<polyline fill="none" stroke="{color}" stroke-width="1.4" points="{" ".join(p)}">'
                         f'<title>{html.escape(name)}</title></polyline>')
        parts.append(f'<text x="{PAD_L - 6}" y="{PAD_T + 60 + 14 * i}" font-size="11" fill="{color}" '
                     f'text-anchor="end">{html.escape(name)}</text>')
    parts.append(f'<text x="{PAD_L - 6}" y="{PAD_T + 40}" font-size="11" text-anchor="end">a_bot + a_top</text>')
    return _svg(height, parts)


def _segments(t: list[float], values: list[Any], dt: float) -> list[tuple[float, float, Any]]:
    """Runs of equal values as (start, end, value)."""
    out: list[tuple[float, float, Any]] = []
    for time_, v in zip(t, values, strict=True):
        if out and out[-1][2] == v:
            out[-1] = (out[-1][0], time_, v)
        else:
            out.append((time_ - dt, time_, v))
    return out


def bands_svg(data: SessionData, rows: list[tuple[str, list[bool]]], colors: dict[str, str]) -> str:
    """One horizontal band per row, filled where the row is true."""
    height = PAD_T + PAD_B + 22 * len(rows)
    axis, x_of = _axis(data.length, height)
    parts = [axis]
    for r, (name, on) in enumerate(rows):
        y = PAD_T + 22 * r
        parts.append(f'<text x="{PAD_L - 6}" y="{y + 15}" font-size="11" text-anchor="end">{html.escape(name)}</text>'
                     f'<rect x="{PAD_L}" y="{y + 3}" width="{WIDTH - PAD_L - PAD_R}" height="16" fill="#f3f3f3"/>')
        for start, end, v in _segments(data.t, on, data.dt):
            if v:
                w = max(x_of(end) - x_of(start), 0.5)
                parts.append(f'<rect x="{x_of(start):.1f}" y="{y + 3}" width="{w:.1f}" height="16" '
                             f'fill="{colors.get(name, "#555")}"><title>{html.escape(name)} {start:.2f}-{end:.2f} s'
                             f'</title></rect>')
    return _svg(height, parts)


def focus_svg(data: SessionData) -> str:
    """The focus as a timeline: one row per object it looked at."""
    names = sorted({f for f in data.focus if f is not None})
    colors = {n: _color(n, i) for i, n in enumerate(names)}
    return bands_svg(data, [(n, [f == n for f in data.focus]) for n in names], colors)


def rules_svg(data: SessionData) -> str:
    """Rule activations as a timeline."""
    names = sorted({r for rules in data.rules for r in rules})
    colors = {n: PALETTE[i + 2] for i, n in enumerate(names)}
    return bands_svg(data, [(n, [n in rules for rules in data.rules]) for n in names], colors)


def touches_svg(data: SessionData) -> str:
    """Touch onsets by body part: bars split into the player's side (hand, apples) and the table."""
    counts: dict[str, Counter[str]] = defaultdict(Counter)
    for _, part, detail in data.of_kind("touch_on"):
        counts[str(part)]["table" if detail.get("other") == "table" else "player"] += 1
    parts_sorted = sorted(counts, key=lambda p: -sum(counts[p].values()))
    height = PAD_T + PAD_B + 20 * max(len(parts_sorted), 1)
    top = max([sum(c.values()) for c in counts.values()] + [1])
    plot_w = WIDTH - PAD_L - PAD_R - 80
    out = []
    for r, part in enumerate(parts_sorted):
        y = PAD_T + 20 * r
        x = PAD_L
        out.append(f'<text x="{PAD_L - 6}" y="{y + 14}" font-size="11" text-anchor="end">{html.escape(part)}</text>')
        for who, color in (("player", "#1f77b4"), ("table", "#c7b299")):
            n = counts[part][who]
            w = plot_w * n / top
            if n:
                out.append(f'<rect x="{x:.1f}" y="{y + 3}" width="{w:.1f}" height="14" fill="{color}">'
                           f'<title>{who}: {n}</title></rect>')
            x += w
        out.append(f'<text x="{x + 6:.1f}" y="{y + 14}" font-size="11">{counts[part]["player"]} + '
                   f'{counts[part]["table"]}</text>')
    if not parts_sorted:
        out.append(f'<text x="{PAD_L}" y="{PAD_T + 14}" font-size="11">no touches</text>')
    out.append(f'<text x="{WIDTH - PAD_R}" y="{height - 8}" font-size="11" text-anchor="end">'
               'touch onsets: player (hand, apples) + table</text>')
    return _svg(height, out)


def _svg(height: int, parts: list[str]) -> str:
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" '
            f'viewBox="0 0 {WIDTH} {height}" font-family="sans-serif">{"".join(parts)}</svg>')


def _table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(r.get(c, '')))}</td>" for c in columns) + "</tr>"
                   for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def noted_html(data: SessionData) -> str:
    """The experimenter's markers and pauses as a table (nothing when there are none)."""
    rows = [{"t (s)": f"{t:.2f}", "event": kind, "note": subject or ""} for t, kind, subject, _ in data.events
            if kind in NOTED]
    return f"<h3>Markers and pauses</h3>{_table(rows, ['t (s)', 'event', 'note'])}" if rows else ""


def session_html(data: SessionData, bin_s: float) -> str:
    """One session's section of the page."""
    m = data.manifest
    summary, shares = minute_rows(data, bin_s)
    objects = sorted({s["object"] for s in shares})
    wide = []
    for row in summary:
        share = {s["object"]: s["share"] for s in shares if s["minute"] == row["minute"]}
        wide.append({**row, **{f"look {o or 'nothing'}": f"{100 * share.get(o, 0.0):.0f}%" for o in objects}})
    columns = ["minute", "seconds", "gaze_shifts", "focus_changes", "reaches", "touches", "grabs", "markers"] + [
        f"look {o or 'nothing'}" for o in objects]
    state = "finished" if data.finished else "UNFINISHED (cut off; no end row)"
    proto = m.get("protocol", {})
    return (f"<section><h2>{html.escape(data.name)}</h2>"
            f"<p>participant <b>{html.escape(str(m.get('participant')))}</b>, protocol "
            f"<b>{html.escape(str(proto.get('name')))}</b> {html.escape(' → '.join(proto.get('conditions', [])))}, "
            f"profile {html.escape(str(m.get('profile')))}, device {html.escape(str(m.get('device')))}, "
            f"seed {m.get('seed')}, started {html.escape(str(m.get('start_wall')))}, "
            f"{data.length:.1f} s logged, {state}; config sha256 <code>{str(m.get('config_sha256'))[:16]}…</code>, "
            f"app {html.escape(str(m.get('app_version')))}</p>"
            f"<h3>Attention of each object</h3>{attention_svg(data)}{noted_html(data)}"
            f"<h3>Focus</h3>{focus_svg(data)}<h3>Rule activations</h3>{rules_svg(data)}"
            f"<h3>Touches by body part</h3>{touches_svg(data)}"
            f"<h3>Per {bin_s:g} s</h3>{_table(wide, columns)}</section>")


def skipped_html(data: SessionData) -> str:
    """What a damaged session's report left out (nothing for an intact session)."""
    if not data.skipped:
        return ""
    items = "".join(f"<li>{html.escape(note)}</li>" for note in data.skipped[:50])
    more = f"<li>... and {len(data.skipped) - 50} more</li>" if len(data.skipped) > 50 else ""
    return f"<p><b>{len(data.skipped)} damaged row(s) left out of this report:</b></p><ul>{items}{more}</ul>"


STYLE = ("body{font-family:sans-serif;margin:24px;max-width:960px} table{border-collapse:collapse;font-size:12px}"
         "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right} h2{border-top:2px solid #333;padding-top:8px}")


def write_report(sessions: list[str | Path], out: Path, bin_s: float = 60.0, force: bool = False) -> list[Path]:
    """Write index.html, minute_summary.csv and focus_share.csv into `out`; returns the files."""
    if out.exists() and not out.is_dir():
        raise ReportError(f"{out}: exists and is not a folder")
    existing = [out / f for f in REPORT_FILES if (out / f).exists()]
    if existing and not force:
        raise ReportError(f"{existing[0]}: already exists; use --force to overwrite")
    if not (math.isfinite(bin_s) and MIN_BIN <= bin_s <= MAX_DURATION):
        raise ReportError(f"--bin {bin_s}: expected seconds in [{MIN_BIN:g}, {MAX_DURATION:g}]")
    seen: dict[Path, str | Path] = {}
    for s in sessions:
        db = database_path(s).resolve()
        if db in seen:
            raise ReportError(f"{s}: the same session as {seen[db]}; give each session once")
        seen[db] = s
    loaded = [load_session(s) for s in sessions]
    summary_all, shares_all = [], []
    for data in loaded:
        summary, shares = minute_rows(data, bin_s)
        summary_all += summary
        shares_all += shares
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>vcreature study report</title>"
            f"<style>{STYLE}</style></head><body><h1>Study report: {len(loaded)} session(s)</h1>"
            + "".join(session_html(d, bin_s) + skipped_html(d) for d in loaded) + "</body></html>\n")
    with whole_folder(out) as staging:  # a report that fails part-way leaves nothing
        paths = [staging / f for f in REPORT_FILES]
        paths[0].write_text(page, encoding="utf-8")
        for path, data_rows in ((paths[1], summary_all), (paths[2], shares_all)):
            with path.open("w", newline="", encoding="utf-8") as handle:
                if data_rows:
                    writer = csv.DictWriter(handle, fieldnames=list(data_rows[0]))
                    writer.writeheader()
                    writer.writerows(data_rows)
    return [out / f for f in REPORT_FILES]
