"""A simulated minute of exhibit life with random visitors, as fast as it runs (`make soak` runs hours)."""

from __future__ import annotations

from pathlib import Path

from app.config import load_config
from app.kiosk.counters import Counters
from app.kiosk.headless import resident_bytes, soak
from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
from app.kiosk.soak import failures
from app.kiosk.visitor import RandomVisitor

WARMUP = 10.0


def test_one_simulated_minute(tmp_path: Path) -> None:
    kiosk = with_kiosk_overrides(load_kiosk_config(), idle={"behaviour_after": 3.0, "reset_after": 8.0,
                                                             "session_gap": 6.0})
    counters = Counters(tmp_path / "counters.sqlite3")
    visitor = RandomVisitor(away_mean=12.0, stay=(4.0, 15.0))
    report = soak(load_config(), kiosk, 60.0, counters=counters, visitor=visitor, sample_every=2.0)
    assert report.sim_seconds >= 60.0 and report.ticks >= 3000
    assert report.non_finite_frames == 0
    assert report.visits >= 2 and sum(report.gestures.values()) >= 5
    assert report.idle_resets >= 1
    assert report.failed_restores == []
    for moved, bent in report.restores:  # every reset restored the start-up scene
        assert moved < kiosk.idle.object_tolerance and bent < kiosk.idle.joint_tolerance_deg
    assert report.rss_growth(WARMUP) < 0.05, report.lines(WARMUP)
    assert failures(report, WARMUP) == []
    stored = Counters(tmp_path / "counters.sqlite3").totals()
    assert stored["idle_resets"] == report.idle_resets and stored["sessions"] >= 1
    assert stored["restarts"] == 1 and stored["uptime_s"] > 0


def test_resident_memory_is_read() -> None:
    assert resident_bytes() > 10 * 2**20
