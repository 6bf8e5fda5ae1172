"""`make test` on a fresh machine: the system packages the suite needs are installed (as root)
or named in the apt-get line to run; never a test skipped for want of one."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def fake_bin(folder: Path, uid: int) -> Path:
    """A PATH with no Xvfb or xdotool, a dpkg that knows no package and an id that says `uid`."""
    folder.mkdir()
    for name, body in (("dpkg", "exit 1"), ("id", f"echo {uid}")):
        path = folder / name
        path.write_text(f"#!/bin/sh\n{body}\n")
        path.chmod(0o755)
    return folder


def test_missing_packages_stop_with_the_apt_get_line(tmp_path):
    path = fake_bin(tmp_path / "bin", 1000)
    result = subprocess.run(["/bin/bash", str(ROOT / ".ci" / "system-deps")], capture_output=True, text=True,
                            env={"PATH": str(path)}, timeout=60)
    assert result.returncode == 1
    assert "sudo apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri xvfb xdotool" in result.stderr


def test_make_test_runs_the_package_check_first():
    makefile = (ROOT / "Makefile").read_text()
    recipe = makefile.split("\ntest:", 1)[1].split("\n\n", 1)[0]
    lines = [line.strip() for line in recipe.splitlines()[1:]]
    assert lines[0] == "@.ci/system-deps" and "pytest" in lines[1] and "-rs" in lines[1]
    assert "make test" in (ROOT / ".ci" / "run").read_text()
