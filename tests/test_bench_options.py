"""The bench's options: a profile laid over default.toml for the loop figures, checked first."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def bench(*args: str) -> subprocess.CompletedProcess:
    """Run `python -m app.entry.bench` with these options."""
    return subprocess.run([sys.executable, "-m", "app.entry.bench", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_a_missing_profile_is_one_line_and_exit_2_before_any_figure(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.toml"
    result = bench("--only", "loop", "--profile", str(missing))
    assert result.returncode == 2
    assert str(missing) in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert result.stdout == ""


def test_a_profile_with_an_unknown_key_names_the_key(tmp_path: Path) -> None:
    profile = tmp_path / "fast.toml"
    profile.write_text("[physics]\ndt = 0.001\nsteps = 20\n")
    result = bench("--only", "loop", "--profile", str(profile))
    assert result.returncode == 2
    assert "physics.steps" in result.stderr and str(profile) in result.stderr
    assert result.stdout == ""
