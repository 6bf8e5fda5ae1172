"""The exhibit's packaging: the user unit restarts and watches the app; the installer's dry run changes nothing."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from app.kiosk import commands
from app.kiosk.kiosk_config import load_kiosk_config

ROOT = Path(__file__).resolve().parents[1]
UNIT = ROOT / "packaging" / "systemd" / "vcreature-kiosk.service"
INSTALL = ROOT / "packaging" / "install-exhibit.sh"


def test_unit_restarts_and_is_watched() -> None:
    text = UNIT.read_text()
    for line in ("Type=notify", "Restart=always", "WantedBy=graphical-session.target"):
        assert re.search(rf"^{re.escape(line)}$", text, re.M), line
    watchdog = float(re.search(r"^WatchdogSec=(\d+)$", text, re.M).group(1))
    assert load_kiosk_config().watchdog.interval <= watchdog / 4  # several pings per period


def test_install_dry_run(tmp_path: Path) -> None:
    out = subprocess.run(["bash", str(INSTALL), "--dry-run", "--user", "vcreature-test-nobody"], capture_output=True,
                         text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "70-vcreature-hid.rules" in out.stdout and "vcreature-kiosk.service" in out.stdout
    assert "requirements.lock" in out.stdout and "nothing was changed" in out.stdout
    assert not Path("/home/vcreature-test-nobody").exists()


def test_install_refuses_bad_options(tmp_path: Path) -> None:
    out = subprocess.run(["bash", str(INSTALL), "--dry-run", "--pin-hash", "1234"], capture_output=True, text=True,
                         timeout=60, cwd=tmp_path)
    assert out.returncode == 2 and "kiosk-pin" in out.stderr


def test_headless_kiosk_command(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                monkeypatch: pytest.MonkeyPatch) -> None:
    assert commands.main(["kiosk", "--headless", "--seconds", "0.5", "--scratch"]) == 0
    assert "simulated" in capsys.readouterr().out
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert commands.main(["kiosk"]) == 2  # the window kiosk without a display: a clear error, exit code 2
    assert "display" in capsys.readouterr().err
