"""Session data is never lost or touched: folders made atomically, read-only reads, damaged
sessions diagnosed and exported row by row, counters files checked before they are read."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from app.entry.cli import main
from app.study.session import new_session_dir, run_session

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = 'name = "tiny"\nprofile = "paper"\nduration = 0.6\nseed = 3\n' \
           '[[schedule]]\nt = 0.2\nset = { "attention.top_down.greenapple" = 0.5 }\n'
VISIT = 'name = "visit"\nduration = 0.6\n[[events]]\nt = 0.0\npointer = [0.5, -0.2, -0.2]\n' \
        '[[events]]\nt = 0.3\nmarker = "here"\n[[events]]\nt = 0.4\npointer = [0.45, 0.1, -0.18]\n'


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    """One short recorded session (0.6 s, inputs, a schedule step, a marker)."""
    folder = tmp_path_factory.mktemp("safety")
    (folder / "tiny.toml").write_text(PROTOCOL)
    (folder / "visit.toml").write_text(VISIT)
    return run_session("P01", folder / "tiny.toml", folder / "sessions", folder / "visit.toml")


def tree(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): ("dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*"))}


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _make(root: str, barrier: multiprocessing.synchronize.Barrier, out: multiprocessing.Queue) -> None:
    barrier.wait()
    out.put(str(new_session_dir(Path(root), "P01")))


def test_eight_sessions_started_at_once_get_eight_folders(tmp_path):
    context = multiprocessing.get_context("fork")
    barrier, out = context.Barrier(8), context.Queue()
    workers = [context.Process(target=_make, args=(str(tmp_path / "sessions"), barrier, out)) for _ in range(8)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(60)
    assert [w.exitcode for w in workers] == [0] * 8
    made = {out.get(timeout=5) for _ in range(8)}
    assert len(made) == 8 and all(Path(p).is_dir() for p in made)
    assert len(list((tmp_path / "sessions").iterdir())) == 8


def test_manifest_names_files_relative_to_the_config_root(session):
    conn = sqlite3.connect(session / "session.sqlite")
    manifest = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM manifest")}
    conn.close()
    assert manifest["protocol"]["file"] == "tiny.toml"  # outside config/: the name only
    assert manifest["input"]["file"] == "visit.toml"
    assert "/" not in json.dumps([manifest["protocol"]["file"], manifest["input"]["file"]])
    assert manifest["profile"].endswith("paper")


def test_kiosk_stats_on_a_session_database_adds_nothing(session, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(session, copy)
    before = tree(copy)
    code, _, err = run(capsys, "kiosk-stats", "--db", str(copy / "session.sqlite"))
    assert code == 2 and str(copy / "session.sqlite") in err and "not a counters database" in err
    assert tree(copy) == before


@pytest.mark.parametrize("kind", ["text", "truncated", "corrupt", "wrong schema", "empty"])
def test_kiosk_stats_on_a_bad_file_names_it(tmp_path, capsys, kind):
    from app.kiosk.counters import Counters

    good = tmp_path / "good.sqlite3"
    counters = Counters(good)
    counters.add("touches", 3)
    counters.close()
    path = tmp_path / "counters.sqlite3"
    data = good.read_bytes()
    if kind == "text":
        path.write_text("touches = 3\n")
    elif kind == "truncated":
        path.write_bytes(data[:60])
    elif kind == "corrupt":
        path.write_bytes(data[:100] + bytes(range(256)) * ((len(data) - 100) // 256 + 1))
    elif kind == "wrong schema":
        conn = sqlite3.connect(path)
        conn.execute("CREATE TABLE hourly (hour TEXT, visitors INTEGER)")
        conn.commit()
        conn.close()
    else:
        path.write_bytes(b"")
    before = tree(tmp_path)
    code, _, err = run(capsys, "kiosk-stats", "--db", str(path))
    assert code == 2, err
    assert str(path) in err and len(err.strip().splitlines()) == 1
    assert tree(tmp_path) == before


def damage(session: Path, folder: Path) -> Path:
    """A copy of the session with its manifest's config, one tick's trace and one input's args not JSON."""
    copy = folder / "damaged"
    shutil.copytree(session, copy)
    conn = sqlite3.connect(copy / "session.sqlite")
    with conn:
        conn.execute("UPDATE manifest SET value = '{\"oops' WHERE key = 'config'")
        conn.execute("UPDATE ticks SET trace = '{\"t\": 0.1, NaN' WHERE tick = 5")
        conn.execute("UPDATE inputs SET args = 'not json' WHERE tick = 7 AND seq = 0")
    conn.close()
    return copy


def test_a_damaged_session_is_diagnosed_and_its_intact_rows_exported(session, tmp_path, capsys):
    copy = damage(session, tmp_path)
    code, _, err = run(capsys, "replay", str(copy), "--check")
    assert code == 2 and "session.sqlite" in err and "table manifest" in err and "'config'" in err
    code, out, err = run(capsys, "export", str(copy), str(tmp_path / "out"))
    assert code == 0, err
    assert "damaged" in err and "skipped.txt" in err
    notes = (tmp_path / "out" / "skipped.txt").read_text()
    assert "table ticks, row tick = 5: trace" in notes
    assert "table inputs, row tick, seq = 7, 0: args" in notes
    assert "table manifest, key 'config'" in notes
    ticks = (tmp_path / "out" / "ticks.csv").read_text().splitlines()
    assert len(ticks) == 1 + 30 - 1 and not any(line.startswith("5,") for line in ticks)
    items = [line.split(",")[0] for line in (tmp_path / "out" / "items.csv").read_text().splitlines()[1:]]
    assert "5" not in items and "6" in items
    exported = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert "config" not in exported and exported["participant"] == "P01" and len(exported["skipped"]) == 3
    code, _, err = run(capsys, "report", str(copy), str(tmp_path / "report"))
    assert code == 0, err
    assert "damaged row(s) left out" in (tmp_path / "report" / "index.html").read_text()
    code, out, err = run(capsys, "sessions", "--sessions", str(tmp_path))
    assert code == 0 and "P01" in out and "finished" in out, err


def test_a_damaged_input_row_stops_replay_naming_it(session, tmp_path, capsys):
    copy = tmp_path / "inputs"
    shutil.copytree(session, copy)
    conn = sqlite3.connect(copy / "session.sqlite")
    with conn:
        conn.execute("UPDATE inputs SET args = '{' WHERE tick = 3 AND seq = 0")
    conn.close()
    code, _, err = run(capsys, "replay", str(copy))
    assert code == 2 and "table inputs, row tick 3, seq 0" in err


def test_a_failed_export_leaves_nothing(session, tmp_path, monkeypatch):
    import app.study.export as export_module

    calls = []
    real = export_module.rows

    def failing(conn, sql):  # noqa: ANN001, ANN202
        calls.append(sql)
        if len(calls) == 4:
            raise OSError(28, "No space left on device")
        return real(conn, sql)
    monkeypatch.setattr(export_module, "rows", failing)
    out = tmp_path / "deep" / "out"
    with pytest.raises(OSError):
        export_module.export(session, out)
    assert list(tmp_path.iterdir()) == []  # not even the parent folder, no staging folder


def test_replay_and_export_open_the_database_read_only(session, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(session, copy)
    before = tree(copy)
    assert run(capsys, "replay", str(copy), "--check")[0] == 0
    assert run(capsys, "export", str(copy), str(tmp_path / "out"))[0] == 0
    assert run(capsys, "report", str(copy), str(tmp_path / "report"))[0] == 0
    assert run(capsys, "sessions", "--sessions", str(tmp_path))[0] == 0
    assert tree(copy) == before


def test_a_read_only_session_can_be_listed_replayed_exported_and_reported(session, tmp_path):
    """In a folder nobody may write (as an unprivileged user, so permissions hold when tests run as root)."""
    import tempfile

    base = Path(tempfile.mkdtemp(prefix="vcreature-ro-"))
    try:
        os.chmod(base, 0o755)
        sessions, out = base / "sessions", base / "out"
        shutil.copytree(session.parent, sessions)
        out.mkdir()
        os.chmod(out, 0o777)
        for path in [sessions, *sessions.rglob("*")]:
            os.chmod(path, 0o555 if path.is_dir() else 0o444)
        target = sessions / session.name
        before = tree(sessions)
        as_user = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--inh-caps=-all",
                   "--bounding-set=-all"] if os.geteuid() == 0 else []

        def cli(*args: str) -> subprocess.CompletedProcess:
            return subprocess.run([*as_user, sys.executable, "-m", "app", *args], capture_output=True, text=True,
                                  cwd=ROOT, timeout=300, env={**os.environ, "HOME": str(out)})
        listed = cli("sessions", "--sessions", str(sessions))
        assert listed.returncode == 0, listed.stderr
        assert "UNREADABLE" not in listed.stdout and "finished" in listed.stdout
        assert cli("replay", str(target), "--check").returncode == 0
        exported = cli("export", str(target), str(out / "csv"))
        assert exported.returncode == 0, exported.stderr
        assert (out / "csv" / "ticks.csv").read_text().count("\n") == 31
        reported = cli("report", str(target), str(out / "report"))
        assert reported.returncode == 0, reported.stderr
        refused = cli("study", "--participant", "P02", "--protocol", "paper", "--headless",
                      "--sessions", str(sessions))
        assert refused.returncode == 2 and str(sessions) in refused.stderr and "Traceback" not in refused.stderr
        assert tree(sessions) == before
    finally:
        for path in [base, *base.rglob("*")]:
            if path.is_dir():
                os.chmod(path, 0o755)
        shutil.rmtree(base)


def test_objects_that_leave_the_world_are_removed_and_counted():
    """An apple pushed off the 3 m floor falls; a metre below the floor it is taken out, counted,
    and no longer in the state (nor the trace); nothing non-finite is left in the world."""
    import numpy as np

    from app.config import ObjectSpec, load_config
    from app.runtime import Runtime

    config = load_config()
    runtime = Runtime(config, (ObjectSpec("redapple", (0.4, 0.15, -0.26)),
                               ObjectSpec("greenapple", (4.5, 0.0, -0.6), "far", (0.0, 0.0, -5.0))))
    try:
        seen = []
        for _ in range(40):
            snapshot = runtime.tick()
            seen.append("far" in snapshot.state.names)
        assert seen[0] and not seen[-1]
        assert runtime.world.strays_removed == 1 and "redapple" in runtime.world.object_names
        assert np.isfinite(snapshot.state.obj_pos).all()
    finally:
        runtime.close()


def test_load_session_gives_the_documented_tables_as_data_frames(session, tmp_path):
    """One line in a notebook: the same tables from the session, its CSV export and its Parquet export."""
    import pandas as pd

    from app.study import load_session
    from app.study.export import TABLES, export

    tables = load_session(session)
    assert set(tables) == {stem for stem, _ in TABLES}
    ticks = tables["ticks"]
    assert len(ticks) == 30 and ticks["t"].iloc[-1] == pytest.approx(0.6)
    assert list(ticks.columns[:4]) == ["tick", "t", "step", "mono"] and "trace" not in ticks.columns
    assert ticks.attrs["manifest"]["participant"] == "P01" and ticks.attrs["skipped"] == []
    assert set(tables["items"]["name"]) >= {"redapple", "greenapple", "pointer"}
    assert (tables["events"]["kind"] == "marker").sum() == 1
    for fmt in ("csv", "parquet"):
        export(session, tmp_path / fmt, fmt)
        again = load_session(tmp_path / fmt)
        for stem, frame in tables.items():
            pd.testing.assert_frame_equal(frame.reset_index(drop=True), again[stem].reset_index(drop=True),
                                          check_dtype=False, obj=f"{fmt} {stem}")


def test_load_session_of_a_damaged_session_names_what_it_left_out(session, tmp_path):
    from app.study import load_session

    tables = load_session(damage(session, tmp_path))
    assert len(tables["ticks"]) == 29 and 5 not in set(tables["ticks"]["tick"])
    assert any("row tick = 5" in note for note in tables["ticks"].attrs["skipped"])


@pytest.mark.parametrize("content", [b"just text\n", b"SQLite format 3\x00" + bytes(200)])
def test_the_kiosk_refuses_a_counters_file_that_is_not_one(tmp_path, capsys, content):
    bad = tmp_path / "counters.sqlite3"
    bad.write_bytes(content)
    site = tmp_path / "kiosk.toml"
    site.write_text(f'[counters]\ndb = "{bad}"\n[logs]\ndir = "{tmp_path / "logs"}"\n')
    code, _, err = run(capsys, "kiosk", "--headless", "--seconds", "1", "--kiosk-config", str(site))
    assert code == 2 and str(bad) in err and "counters" in err
    assert bad.read_bytes() == content


def test_manifest_paths_inside_the_config_root_are_relative_to_it(tmp_path):
    from app.config import CONFIG_DIR
    from app.study.session import manifest_path

    assert manifest_path(CONFIG_DIR / "studies" / "paper.toml") == "studies/paper.toml"
    assert manifest_path(CONFIG_DIR / "scenarios" / ".." / "scenarios" / "demo.toml") == "scenarios/demo.toml"
    assert manifest_path(tmp_path / "home" / "someone" / "mine.toml") == "mine.toml"


def test_one_session_given_twice_to_report_is_refused(session, tmp_path, capsys):
    code, _, err = run(capsys, "report", str(session), str(session / "session.sqlite"), str(tmp_path / "out"))
    assert code == 2 and "the same session" in err and str(session) in err
    assert not (tmp_path / "out").exists()
