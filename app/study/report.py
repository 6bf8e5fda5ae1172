"""`report`: one HTML page (matplotlib figures as inline SVG) and summary CSVs across sessions.

Per session: each object's attention (a_bot + a_top) over time with the schedule steps
(dashed) and the experimenter's markers (orange) marked, the markers and pauses as a list,
the focus as a timeline, rule activations, touches by body part, and per-minute
summaries (share of time looking at each object, gaze shifts, reaches, touches); the figures
come from `app.study.report_figures` (also as a PDF, one page per session, or a PNG per session,
on request).  The same per-minute figures for every session go to `minute_summary.csv` and `focus_share.csv`.
Touches count contacts made by anything but the table (the creature's own arms resting on
it are not interactions); gaze shifts are saccade onsets; reaches are onsets of the reach rule.
"""

from __future__ import annotations

import csv
import html
import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.atomic import whole_folder
from app.bounds import MAX_DURATION
from app.study.store import database_path, is_finished, open_session, read_manifest

#: The events listed under "Markers and pauses".
NOTED = ("marker", "pause", "resume")
REPORT_FILES = ("index.html", "minute_summary.csv", "focus_share.csv")
#: Written on request: every session's figures, one page each.
PDF_FILE = "figures.pdf"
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


def session_html(data: SessionData, bin_s: float, index: int = 0) -> str:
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
    from app.study.report_figures import figure_svgs  # matplotlib: only when a report is written

    attention, focus, rules, touches = figure_svgs(data, index)
    return (f"<section><h2>{html.escape(data.name)}</h2>"
            f"<p>participant <b>{html.escape(str(m.get('participant')))}</b>, protocol "
            f"<b>{html.escape(str(proto.get('name')))}</b> {html.escape(' → '.join(proto.get('conditions', [])))}, "
            f"profile {html.escape(str(m.get('profile')))}, device {html.escape(str(m.get('device')))}, "
            f"seed {m.get('seed')}, started {html.escape(str(m.get('start_wall')))}, "
            f"{data.length:.1f} s logged, {state}; config sha256 <code>{str(m.get('config_sha256'))[:16]}…</code>, "
            f"app {html.escape(str(m.get('app_version')))}</p>"
            f"<h3>Attention of each object</h3>{attention}{noted_html(data)}"
            f"<h3>Focus</h3>{focus}<h3>Rule activations</h3>{rules}"
            f"<h3>Touches by body part</h3>{touches}"
            f"<h3>Per {bin_s:g} s</h3>{_table(wide, columns)}</section>")


def skipped_html(data: SessionData) -> str:
    """What a damaged session's report left out (nothing for an intact session)."""
    if not data.skipped:
        return ""
    items = "".join(f"<li>{html.escape(note)}</li>" for note in data.skipped[:50])
    more = f"<li>... and {len(data.skipped) - 50} more</li>" if len(data.skipped) > 50 else ""
    return f"<p><b>{len(data.skipped)} damaged row(s) left out of this report:</b></p><ul>{items}{more}</ul>"


STYLE = ("body{font-family:sans-serif;margin:24px;max-width:960px} table{border-collapse:collapse;font-size:12px}"
         "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right} h2{border-top:2px solid #333;padding-top:8px}"
         "svg{max-width:100%;height:auto}")


def write_report(sessions: list[str | Path], out: Path, bin_s: float = 60.0, force: bool = False,
                 pdf: bool = False, png: bool = False) -> list[Path]:
    """Write index.html, minute_summary.csv and focus_share.csv into `out` (with `pdf` also
    figures.pdf, with `png` one `<session>.png` of figures per session); returns the files."""
    if out.exists() and not out.is_dir():
        raise ReportError(f"{out}: exists and is not a folder")
    existing = [out / f for f in REPORT_FILES + ((PDF_FILE,) if pdf else ()) if (out / f).exists()]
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
    pngs = [f"{_file_name(d.name)}-{i + 1}.png" if len(loaded) > 1 else f"{_file_name(d.name)}.png"
            for i, d in enumerate(loaded)] if png else []
    existing = [out / f for f in pngs if (out / f).exists()]
    if existing and not force:
        raise ReportError(f"{existing[0]}: already exists; use --force to overwrite")
    summary_all, shares_all = [], []
    for data in loaded:
        summary, shares = minute_rows(data, bin_s)
        summary_all += summary
        shares_all += shares
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>vcreature study report</title>"
            f"<style>{STYLE}</style></head><body><h1>Study report: {len(loaded)} session(s)</h1>"
            + "".join(session_html(d, bin_s, i) + skipped_html(d) for i, d in enumerate(loaded)) + "</body></html>\n")

    with whole_folder(out) as staging:  # a report that fails part-way leaves nothing
        paths = [staging / f for f in REPORT_FILES]
        paths[0].write_text(page, encoding="utf-8")
        for path, data_rows in ((paths[1], summary_all), (paths[2], shares_all)):
            with path.open("w", newline="", encoding="utf-8") as handle:
                if data_rows:
                    writer = csv.DictWriter(handle, fieldnames=list(data_rows[0]))
                    writer.writeheader()
                    writer.writerows(data_rows)
        from app.study.report_figures import save_pdf, save_png

        if pdf:
            save_pdf(loaded, staging / PDF_FILE)
        for data, name in zip(loaded, pngs, strict=False):
            save_png(data, staging / name)
    return [out / f for f in REPORT_FILES + ((PDF_FILE,) if pdf else ()) + tuple(pngs)]


def _file_name(name: str) -> str:
    """A session name made safe as a file name."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "session"
