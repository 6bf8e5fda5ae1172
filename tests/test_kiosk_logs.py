"""Logs rotate: however long the exhibit runs, they take at most max_bytes * (backups + 1)."""

from __future__ import annotations

from pathlib import Path

from app.kiosk.logs import close_logging, setup_logging


def test_logs_rotate_and_stay_bounded(tmp_path: Path) -> None:
    logger = setup_logging(tmp_path / "logs", 2048, 2)
    try:
        for i in range(2000):
            logger.info("scene reset %d done", i)
    finally:
        close_logging()
    files = sorted((tmp_path / "logs").iterdir())
    assert [f.name for f in files] == ["kiosk.log", "kiosk.log.1", "kiosk.log.2"]
    assert sum(f.stat().st_size for f in files) <= 3 * 2048
    assert "scene reset 1999 done" in files[0].read_text()
