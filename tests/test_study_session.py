"""Recorded sessions: crash safety, export round trip, replay identity, video, report, bad paths."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numba
import numpy as np
import pytest

from app.study.export import TABLES, export
from app.study.replay import check
from app.study.session import run_session
from app.study.store import close_session, find_sessions

ROOT = Path(__file__).resolve().parents[1]

PROTOCOL = """name = "short"
description = "3 s, the red apple's interest raised every second"
profile = "paper"
duration = {duration}
seed = 7
[[ramp]]
key = "attention.top_down.redapple"
start = 0.2
step = 0.4
every = 1.0
"""

# A hand that waits, takes an apple that appears beside it, carries it, lets go, and leaves.
INPUT = """name = "visit"
duration = 3.0
[[events]]
t = 0.0
pointer = [0.60, -0.35, 0.15]
[[events]]
t = 0.5
spawn = { label = "greenapple", position = [0.60, -0.35, 0.075], name = "given" }
[[events]]
t = 0.5
grab = "given"
[[events]]
t = 0.6
pointer = [0.60, -0.35, 0.15]
[[events]]
t = 0.6
marker = "apple in hand"
[[events]]
t = 1.0
pointer = [0.40, 0.00, 0.00]
[[events]]
t = 1.8
release = true
[[events]]
t = 2.0
set = { "mind.t_look" = 0.06 }
[[events]]
t = 2.2
pointer = [0.60, -0.40, -0.15]
[[events]]
t = 2.6
remove = "given"
"""


def study(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """The study commands on the real command line."""
    return subprocess.run([sys.executable, "-m", "app.study", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120, **kwargs)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    """The short protocol and the input scenario, in a folder."""
    folder = tmp_path_factory.mktemp("study")
    (folder / "short.toml").write_text(PROTOCOL.format(duration=3.0), encoding="utf-8")
    (folder / "long.toml").write_text(PROTOCOL.format(duration=30.0), encoding="utf-8")
    (folder / "visit.toml").write_text(INPUT, encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def session(files) -> Path:
    """One recorded 3 s session driven by the input scenario."""
    return run_session("P01", files / "short.toml", files / "sessions", files / "visit.toml")


def query(path: Path, sql: str) -> list[tuple]:
    conn = sqlite3.connect(path / "session.sqlite")
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def test_session_records_manifest_inputs_and_events(session, files):
    manifest = {k: json.loads(v) for k, v in query(session, "SELECT key, value FROM manifest")}
    assert manifest["participant"] == "P01" and manifest["protocol"]["name"] == "short"
    assert manifest["seed"] == 7 and manifest["config"]["seed"] == 7 and len(manifest["config_sha256"]) == 64
    assert manifest["app_version"] and manifest["device"] == "scenario" and manifest["profile"].endswith("paper")
    assert manifest["start_mono"] > 0 and manifest["start_wall"].startswith("20")
    assert manifest["input"]["sha256"] and manifest["end_reason"] == "completed"
    assert query(session, "PRAGMA journal_mode") == [("wal",)]
    assert query(session, "SELECT COUNT(*), MIN(tick), MAX(tick) FROM ticks") == [(150, 1, 150)]
    actions = [a for (a,) in query(session, "SELECT DISTINCT action FROM inputs")]
    assert set(actions) == {"pointer", "spawn", "grab", "release", "remove", "set"}
    kinds = {k for (k,) in query(session, "SELECT DISTINCT kind FROM events")}
    assert {"start", "schedule", "focus", "rule_on", "grab", "release", "spawn", "remove", "marker", "set",
            "end"} <= kinds
    assert query(session, "SELECT tick, subject FROM events WHERE kind = 'marker'") == [(31, "apple in hand")]
    items = query(session, "SELECT COUNT(*) FROM tick_items WHERE tick = 40 AND name = 'given'")
    assert items[0][0] >= 1


def test_replay_reproduces_the_logged_trace_exactly(session):
    ticks, mismatch = check(session)
    assert ticks == 150 and mismatch is None
    result = study("replay", str(session), "--check")
    assert result.returncode == 0, result.stderr
    assert "matches" in result.stdout


def test_replay_check_exits_1_on_a_difference(session, tmp_path):
    copy = tmp_path / "copy"
    copy.mkdir()
    src = sqlite3.connect(session / "session.sqlite")
    dst = sqlite3.connect(copy / "session.sqlite")
    src.backup(dst)
    src.close()
    trace = json.loads(dst.execute("SELECT trace FROM ticks WHERE tick = 77").fetchone()[0])
    trace["gaze"][0] += 1e-5
    with dst:
        dst.execute("UPDATE ticks SET trace = ? WHERE tick = 77", (json.dumps(trace, separators=(",", ":")),))
    dst.close()
    result = study("replay", str(copy), "--check")
    assert result.returncode == 1
    assert "tick 77" in result.stderr and "gaze[0]" in result.stderr
    assert "numpy computed" not in result.stderr  # recorded with this machine's arithmetic


def test_a_session_records_numpys_kernels_and_a_replay_that_parts_elsewhere_says_why(session, tmp_path):
    """The manifest names the kernels numpy computed with (the baseline ones: app/arithmetic.py);
    a session recorded where they differed, replayed here, fails its check with the reason."""
    conn = sqlite3.connect(session / "session.sqlite")
    kernels = json.loads(conn.execute("SELECT value FROM manifest WHERE key = 'numpy_kernels'").fetchone()[0])
    numba_version = json.loads(conn.execute("SELECT value FROM manifest WHERE key = 'numba'").fetchone()[0])
    conn.close()
    assert kernels["dispatched"] == [] and kernels["baseline"]
    assert numba_version == numba.__version__  # the compiled part of the tick's arithmetic (app/compiled.py)
    copy = tmp_path / "elsewhere"
    copy.mkdir()
    src, dst = sqlite3.connect(session / "session.sqlite"), sqlite3.connect(copy / "session.sqlite")
    src.backup(dst)
    src.close()
    elsewhere = {**kernels, "dispatched": ["X86_V3", "X86_V4", "AVX512_ICL"]}
    trace = json.loads(dst.execute("SELECT trace FROM ticks WHERE tick = 40").fetchone()[0])
    trace["gaze"][1] += 1e-5  # where the other machine's last bits took the run
    with dst:
        dst.execute("UPDATE manifest SET value = ? WHERE key = 'numpy_kernels'", (json.dumps(elsewhere),))
        dst.execute("UPDATE ticks SET trace = ? WHERE tick = 40", (json.dumps(trace, separators=(",", ":")),))
    dst.close()
    result = study("replay", str(copy), "--check")
    assert result.returncode == 1 and "tick 40" in result.stderr
    assert "X86_V3 X86_V4 AVX512_ICL" in result.stderr and "NPY_DISABLE_CPU_FEATURES" in result.stderr


def test_export_csv_round_trip_equals_the_database(session, tmp_path):
    out = tmp_path / "export"
    written = export(session, out, "csv")
    assert {p.name for p in written} == {f"{stem}.csv" for stem, _ in TABLES} | {"manifest.json"}
    conn = sqlite3.connect(session / "session.sqlite")
    try:
        for stem, sql in TABLES:
            cursor = conn.execute(sql)
            names = [d[0] for d in cursor.description]
            db_rows = cursor.fetchall()
            with (out / f"{stem}.csv").open(newline="", encoding="utf-8") as handle:
                reader = csv.reader(handle)
                assert next(reader) == names
                csv_rows = list(reader)
            assert len(csv_rows) == len(db_rows) > 0, stem
            for db_row, csv_row in zip(db_rows, csv_rows, strict=True):
                back = [None if text == "" else type(value)(text) if value is not None else text
                        for value, text in zip(db_row, csv_row, strict=True)]
                assert tuple(back) == db_row, stem
    finally:
        conn.close()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["finished"] is True and manifest["participant"] == "P01"
    result = study("export", str(session), str(out), "--format", "csv")
    assert result.returncode == 2 and "already exists" in result.stderr and "--force" in result.stderr
    assert study("export", str(session), str(out), "--format", "csv", "--force").returncode == 0


def test_crash_mid_session_keeps_rows_and_can_be_closed_and_exported(files, tmp_path):
    sessions = tmp_path / "sessions"
    child = subprocess.Popen([sys.executable, "-m", "app.study", "study", "--participant", "P02", "--protocol",
                              str(files / "long.toml"), "--headless", "--input", str(files / "visit.toml"),
                              "--realtime", "--sessions", str(sessions)], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        db = None
        while time.monotonic() < deadline:
            found = list(sessions.glob("*/session.sqlite"))
            if found:
                db = found[0]
                try:
                    conn = sqlite3.connect(db)
                    n = conn.execute("SELECT COUNT(*) FROM ticks").fetchone()[0]
                    conn.close()
                except sqlite3.OperationalError:
                    n = 0
                if n >= 75:  # 1.5 s of the session on the wall clock
                    break
            time.sleep(0.05)
        assert db is not None, "the child never created its session"
        time.sleep(0.3)
        killed_at = time.monotonic()
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    ticks = [r[0] for r in conn.execute("SELECT tick FROM ticks ORDER BY tick")]
    assert ticks == list(range(1, len(ticks) + 1))
    last_mono = conn.execute("SELECT MAX(mono) FROM ticks").fetchone()[0]
    assert killed_at - last_mono <= 1.0, f"lost {killed_at - last_mono:.2f} s of rows"
    inputs = {r[0] for r in conn.execute("SELECT DISTINCT tick FROM inputs")}
    assert inputs >= set(ticks[:-1])
    assert conn.execute("SELECT COUNT(*) FROM events WHERE kind = 'end'").fetchone()[0] == 0
    conn.close()
    listed = study("sessions", "--sessions", str(sessions))
    assert listed.returncode == 0 and "UNFINISHED" in listed.stdout and "P02" in listed.stdout
    started = study("study", "--participant", "P03", "--protocol", str(files / "short.toml"), "--headless",
                    "--sessions", str(sessions))
    assert started.returncode == 0 and "unfinished session" in started.stderr
    assert study("export", str(db.parent), str(tmp_path / "cut")).returncode == 0
    assert json.loads((tmp_path / "cut" / "manifest.json").read_text())["finished"] is False
    closed = study("sessions", "--sessions", str(sessions), "--close")
    assert "now closed" in closed.stdout
    assert [s.finished for s in find_sessions(sessions)] == [True, True]
    assert close_session(db.parent) is False
    assert study("replay", str(db.parent), "--check").returncode == 0


def test_rendered_video_has_the_frames_and_size_asked_for(session, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from app.entry.video import count_frames, render_video
    from app.render.common import RenderUnavailable

    out = tmp_path / "clip.mp4"
    try:
        path, frames = render_video(session, out, 0.5, 1.5, (64, 48), 10.0, overlay=True, progress=False)
    except RenderUnavailable as exc:
        pytest.skip(str(exc))
    assert frames == 10
    assert count_frames(path) == (10, (64, 48))
    result = study("render-video", str(session), str(out), "--size", "64x48", "--fps", "10", "--to", "1")
    assert result.returncode == 2 and "already exists" in result.stderr
    result = study("render-video", str(session), str(tmp_path / "b.mp4"), "--from", "2", "--to", "9")
    assert result.returncode == 2 and "--to" in result.stderr


def test_report_has_figures_and_summaries(session, tmp_path):
    out = tmp_path / "report"
    copy = tmp_path / "copy"
    shutil.copytree(session, copy)  # a second session (the same one twice is refused)
    result = study("report", str(session), str(copy), str(out), "--bin", "1")
    assert result.returncode == 0, result.stderr
    page = (out / "index.html").read_text()
    assert page.count("<svg") == 2 * 4
    for start in range(len(page)):
        start = page.find("<svg", start)
        if start < 0:
            break
        ET.fromstring(page[start:page.find("</svg>", start) + 6])  # each figure is well-formed SVG
    with (out / "minute_summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["minute"] for r in rows] == ["1", "2", "3"] * 2
    assert {"gaze_shifts", "reaches", "touches", "focus_changes", "grabs"} <= set(rows[0])
    assert sum(int(r["grabs"]) for r in rows) == 2
    assert [int(r["markers"]) for r in rows] == [1, 0, 0] * 2  # "apple in hand" at 0.6 s
    assert page.count("<h3>Markers and pauses</h3>") == 2 and "<td>apple in hand</td>" in page
    assert "marker at t=0.6" in page  # drawn on the attention figure
    with (out / "focus_share.csv").open() as handle:
        shares = list(csv.DictReader(handle))
    for minute in ("1", "2", "3"):
        total = sum(float(s["share"]) for s in shares if s["minute"] == minute)
        assert total == pytest.approx(2.0, abs=1e-5)  # two sessions (a copy): its shares, twice
    again = study("report", str(session), str(out))
    assert again.returncode == 2 and "already exists" in again.stderr


@pytest.mark.parametrize("command", [["export", "{bad}", "{out}"], ["replay", "{bad}", "--check"],
                                     ["render-video", "{bad}", "{out}/v.mp4"], ["report", "{bad}", "{out}"]])
def test_bad_session_paths_exit_2_naming_the_path(tmp_path, command):
    not_db = tmp_path / "notes.sqlite"
    not_db.write_text("not a database")
    for bad in (tmp_path / "missing", not_db, tmp_path):
        args = [a.format(bad=bad, out=tmp_path / "out") for a in command]
        result = study(*args)
        assert result.returncode == 2, result.stderr
        assert str(bad) in result.stderr
        assert not (tmp_path / "out").exists()


def test_parquet_without_pyarrow_is_a_clear_error(session, tmp_path):
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        result = study("export", str(session), str(tmp_path / "pq"), "--format", "parquet")
        assert result.returncode == 2 and "pyarrow" in result.stderr and "--format csv" in result.stderr
        return
    written = export(session, tmp_path / "pq", "parquet")
    assert (tmp_path / "pq" / "ticks.parquet") in written


def test_sigterm_ends_the_session_with_its_end_row(files, tmp_path):
    sessions = tmp_path / "sessions"
    child = subprocess.Popen([sys.executable, "-m", "app.study", "study", "--participant", "P04", "--protocol",
                              str(files / "long.toml"), "--headless", "--realtime", "--sessions", str(sessions)],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(sessions.glob("*/session.sqlite")):
        time.sleep(0.05)
    time.sleep(1.0)
    child.send_signal(signal.SIGTERM)
    assert child.wait(timeout=20) != 0
    (info,) = find_sessions(sessions)
    assert info.finished and info.end_reason == "terminated (SIGTERM)" and info.ticks > 0


def svg_texts(figure: ET.Element, group: str) -> list[list[str]]:
    """The texts under each group whose id ends in `group` followed by a number (e.g. xtick_3)."""
    found = []
    for g in figure.iter("{http://www.w3.org/2000/svg}g"):
        if re.search(rf"{group}_\d+$", g.get("id", "")):
            found.append([t.text or "" for t in g.iter("{http://www.w3.org/2000/svg}text")])
    return found


def test_report_figures_have_round_ticks_units_and_a_legend(session, tmp_path):
    """The attention figure reads in round seconds and round attention values (0, 0.5, 1.0 s; not
    0 / 1.59 / 3.18), names its units, and has a legend naming the objects, steps and markers."""
    out = tmp_path / "report"
    result = study("report", str(session), str(out), "--pdf")
    assert result.returncode == 0, result.stderr
    page = (out / "index.html").read_text()
    figures = [ET.fromstring(page[s:page.find("</svg>", s) + 6]) for s in
               [m.start() for m in re.finditer("<svg", page)]]
    attention = figures[0]
    for axis in ("xtick", "ytick"):
        labels = [t for texts in svg_texts(attention, axis) for t in texts]
        values = [float(t.replace("\u2212", "-")) for t in labels]
        assert len(values) >= 3, labels
        steps = np.diff(values)
        assert np.allclose(steps, steps[0]), labels  # evenly spaced
        mantissa = steps[0] / 10 ** np.floor(np.log10(steps[0]))
        assert any(np.isclose(mantissa, m) for m in (1, 2, 2.5, 5)), labels  # a round step
        assert all(np.isclose(v / steps[0], round(v / steps[0])) for v in values), labels  # multiples of it
    x_labels = [t for texts in svg_texts(attention, "xtick") for t in texts]
    assert x_labels[:3] == ["0.0", "0.5", "1.0"] and x_labels[-1] == "3.0"  # the 3 s session in half seconds
    words = " ".join(t.text or "" for t in attention.iter("{http://www.w3.org/2000/svg}text"))
    assert "(s)" in words and "attention" in words
    legend = [t for texts in svg_texts(attention, "legend") for t in texts]
    assert {"redapple", "greenapple", "given", "pointer", "schedule step", "marker"} <= set(legend), legend
    touches = [t for texts in svg_texts(figures[3], "xtick") for t in texts]
    assert all(t.isdigit() for t in touches), touches  # counts are whole numbers
    assert (out / "figures.pdf").read_bytes().startswith(b"%PDF")
