"""Kiosk settings: the shipped file loads; bad values name the file and the key; the CLI exits 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.entry import cli
from app.kiosk.kiosk_config import KIOSK_PROFILE, load_kiosk_config, parse_chord
from app.kiosk.pin import hash_pin
from app.settings import SettingsError


def test_shipped_file_loads_and_documents_every_key() -> None:
    config = load_kiosk_config()
    assert config.idle.reset_after > config.idle.behaviour_after
    assert parse_chord(config.operator.chord) == (frozenset({"ctrl", "shift"}), "o")
    for line in KIOSK_PROFILE.read_text().splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            assert "#" in line, f"undocumented: {line}"


@pytest.mark.parametrize(("text", "key"), [
    ("[idle]\nreset_after = -3\n", "idle.reset_after"),
    ("[idle]\nreset_after = 2.0\nbehaviour_after = 5.0\n", "idle.reset_after"),
    ("[display]\nmonitor = 'left'\n", "display.monitor"),
    ("[operator]\nchord = 'shift+o'\n", "operator.chord"),
    ("[operator]\nchord = 'ctrl+hyper+o'\n", "operator.chord"),
    ("[operator]\npin_hash = '1234'\n", "operator.pin_hash"),
    ("[stability]\nmax_joint_speed = 0\n", "stability.max_joint_speed"),
    ("[logs]\nbackups = 1.5\n", "logs.backups"),
    ("[watchdog]\nintervall = 1.0\n", "watchdog.intervall"),
    ("[nonsense]\nx = 1\n", "nonsense"),
])
def test_bad_values_name_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    site = tmp_path / "site.toml"
    site.write_text(text)
    with pytest.raises(SettingsError) as caught:
        load_kiosk_config(site)
    assert caught.value.source == str(site)
    assert caught.value.key == key
    assert str(site) in str(caught.value) and key in str(caught.value)


def test_site_file_overrides_and_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    site = tmp_path / "site.toml"
    stored = hash_pin("2468", iterations=10_000)
    site.write_text(f'[idle]\nreset_after = 30.0\n[operator]\npin_hash = "{stored}"\n')
    monkeypatch.setenv("VCREATURE_KIOSK_CONFIG", str(site))
    config = load_kiosk_config()
    assert config.idle.reset_after == 30.0 and config.operator.pin_hash == stored
    assert config.source == str(site)


def test_syntax_error_and_missing_file(tmp_path: Path) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text("[idle\n")
    with pytest.raises(SettingsError, match="not valid TOML"):
        load_kiosk_config(broken)
    with pytest.raises(SettingsError, match="no such file"):
        load_kiosk_config(tmp_path / "missing.toml")


def test_cli_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    site = tmp_path / "site.toml"
    site.write_text("[counters]\nretention_days = 0\n")
    assert cli.main(["kiosk-stats", "--kiosk-config", str(site)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(site) in err and "counters.retention_days" in err
