"""The exhibit's packaging: the user unit restarts and watches the app; the installer's dry run changes nothing."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from app.entry import cli
from app.kiosk.kiosk_config import load_kiosk_config

ROOT = Path(__file__).resolve().parents[1]
UNIT = ROOT / "packaging" / "systemd" / "vcreature-kiosk.service"
INSTALL = ROOT / "packaging" / "install-exhibit.sh"
GDM = ROOT / "packaging" / "gdm-autologin.sh"
#: /etc/gdm3/custom.conf as Debian and Ubuntu ship it (the autologin lines commented out).
UBUNTU_CUSTOM_CONF = """# GDM configuration storage
#
# See /usr/share/gdm/gdm.schemas for a list of available options.

[daemon]
# Uncomment the line below to force the login screen to use Xorg
#WaylandEnable=false

# Enabling automatic login
#  AutomaticLoginEnable = true
#  AutomaticLogin = user1

# Enabling timed login
#  TimedLoginEnable = true
#  TimedLogin = user1
#  TimedLoginDelay = 10

[security]

[xdmcp]

[chooser]

[debug]
# Uncomment the line below to turn on debugging
#Enable=true
"""


def daemon_section(text: str) -> list[str]:
    """The lines of [daemon], comments and blanks left out."""
    lines, inside = [], False
    for line in text.splitlines():
        if line.startswith("["):
            inside = line.strip() == "[daemon]"
        elif inside and line.strip() and not line.lstrip().startswith("#"):
            lines.append(line.strip())
    return lines


def gdm(path: Path, user: str = "kiosk", *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(GDM), str(path), user, *extra], capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize("before, kept", [
    (UBUNTU_CUSTOM_CONF, ["[security]", "#WaylandEnable=false", "#  TimedLogin = user1"]),
    ("[daemon]\nAutomaticLoginEnable=false\nAutomaticLogin=visitor\nWaylandEnable=false\n", ["WaylandEnable=false"]),
    ("[security]\nDisallowTCP=true\n", ["[security]", "DisallowTCP=true"]),
])
def test_gdm_autologin_edit_is_right_and_idempotent(tmp_path: Path, before: str, kept: list[str]) -> None:
    conf = tmp_path / "custom.conf"
    conf.write_text(before)
    dry = gdm(conf, "kiosk", "--dry-run")
    assert dry.returncode == 0 and "AutomaticLogin=kiosk" in dry.stdout and conf.read_text() == before
    assert gdm(conf).returncode == 0
    after = conf.read_text()
    section = daemon_section(after)
    assert "AutomaticLoginEnable=true" in section and "AutomaticLogin=kiosk" in section
    assert not any(line.startswith("AutomaticLogin=") and line != "AutomaticLogin=kiosk" for line in section)
    for line in kept:
        assert line in after.splitlines(), f"{line!r} was lost"
    again = gdm(conf)
    assert "already" in again.stdout and conf.read_text() == after


def test_gdm_autologin_refuses_bad_input(tmp_path: Path) -> None:
    assert gdm(tmp_path / "missing.conf").returncode == 2
    conf = tmp_path / "custom.conf"
    conf.write_text(UBUNTU_CUSTOM_CONF)
    assert gdm(conf, "Bad User").returncode == 2 and conf.read_text() == UBUNTU_CUSTOM_CONF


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
    assert cli.main(["kiosk", "--headless", "--seconds", "0.5", "--scratch"]) == 0
    assert "simulated" in capsys.readouterr().out
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["kiosk"]) == 2  # the window kiosk without a display: a clear error, exit code 2
    assert "display" in capsys.readouterr().err
