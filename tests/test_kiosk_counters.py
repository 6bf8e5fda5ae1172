"""Anonymous counters: counted, aggregated per hour, persisted, pruned, printed."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from app.entry import cli
from app.kiosk.counters import NAMES, Counters, hour_key

HOUR = 3600.0
T0 = 1_800_000_000.0  # 2027-01-15T08:00Z


class Clock:
    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_count_flush_reopen(tmp_path: Path) -> None:
    path = tmp_path / "state" / "counters.sqlite3"
    clock = Clock(T0)
    counters = Counters(path, clock=clock)
    counters.add("touches", 3)
    counters.add("grabs")
    clock.t += 600
    counters.flush()
    counters.add("touches")
    clock.t += 600
    counters.close()
    again = Counters(path, clock=clock)
    totals = again.totals()
    assert totals["touches"] == 4 and totals["grabs"] == 1
    assert totals["uptime_s"] == 1200
    assert len(again.hours()) == 1  # one row per hour, however often it flushes
    again.close()


def test_hourly_rows_and_pruning(tmp_path: Path) -> None:
    clock = Clock(T0)
    counters = Counters(tmp_path / "c.sqlite3", retention_days=2, clock=clock)
    for _ in range(5 * 24):
        counters.add("sessions")
        clock.t += HOUR
        counters.flush()
    hours = counters.hours()
    assert 48 <= len(hours) <= 49  # only the retention window is kept
    assert hours[-1][0] == hour_key(clock.t)
    assert counters.totals()["sessions"] == len(hours)
    counters.close()


def test_nothing_personal_is_stored(tmp_path: Path) -> None:
    counters = Counters(tmp_path / "c.sqlite3", clock=Clock(T0))
    counters.add("throws")
    counters.close()
    db = sqlite3.connect(tmp_path / "c.sqlite3")
    columns = [row[1] for row in db.execute("PRAGMA table_info(hourly)")]
    assert columns == ["hour", *NAMES]
    assert [t for (t,) in db.execute("SELECT name FROM sqlite_master WHERE type='table'")] == ["hourly"]
    db.close()


def test_kiosk_stats_prints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "c.sqlite3"
    counters = Counters(path, clock=Clock(T0))
    counters.add("touches", 7)
    counters.add("idle_resets", 2)
    counters.close()
    assert cli.main(["kiosk-stats", "--db", str(path), "--hours", "5"]) == 0
    out = capsys.readouterr().out
    assert "touches" in out and " 7 " in out and "idle_resets" in out
    assert cli.main(["kiosk-stats", "--db", str(tmp_path / "none.sqlite3")]) == 2
