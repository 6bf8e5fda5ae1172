"""Markers and the focus on Lab Streaming Layer streams, received by a real LSL inlet."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.runtime import NoInput
from app.study.live import StudySpec

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = """name = "lsl"
profile = "paper"
duration = 30.0
seed = 3
[[ramp]]
key = "attention.top_down.redapple"
start = 0.2
step = 0.2
every = 0.2
"""


def pull_all(inlet, seconds: float = 2.0) -> list[str]:
    out: list[str] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sample, _ = inlet.pull_sample(timeout=0.2)
        if sample is not None:
            out.append(sample[0])
    return out


def test_markers_and_focus_reach_an_lsl_inlet(tmp_path):
    pylsl = pytest.importorskip("pylsl")
    from app.study.live import LiveStudy

    (tmp_path / "lsl.toml").write_text(PROTOCOL, encoding="utf-8")
    study = LiveStudy(StudySpec("P11", str(tmp_path / "lsl.toml"), str(tmp_path / "sessions"), lsl=True))
    try:
        session_id = study.session.path.name
        inlets = {}
        for name in ("vcreature-markers", "vcreature-focus"):
            found = [s for s in pylsl.resolve_byprop("name", name, timeout=10)
                     if s.source_id().startswith(session_id)]
            assert found, f"no {name} stream of this session on the network"
            inlets[name] = pylsl.StreamInlet(found[0])
            inlets[name].open_stream(timeout=10)
        time.sleep(0.5)
        runtime = study.build_runtime(NoInput())
        for _ in range(30):
            runtime.tick()
        study.mark("probe")
        study.stop()
        markers = pull_all(inlets["vcreature-markers"])
        focus = pull_all(inlets["vcreature-focus"])
        runtime.close()
    finally:
        study.close()
    assert "marker: probe" in markers
    assert any(m.startswith("schedule: ramp attention.top_down.redapple") for m in markers)
    assert markers[-1] == "end: stopped by the experimenter"
    import sqlite3

    conn = sqlite3.connect(study.session.path / "session.sqlite")
    logged = [s or "" for (s,) in conn.execute("SELECT subject FROM events WHERE kind = 'focus' ORDER BY id")]
    conn.close()
    assert focus == logged and focus, "the focus stream does not carry the logged focus changes"


def test_lsl_without_pylsl_is_a_clear_error(tmp_path):
    (tmp_path / "lsl.toml").write_text(PROTOCOL, encoding="utf-8")
    code = ("import sys; sys.modules['pylsl'] = None; from app.entry.cli import main; "
            f"sys.exit(main(['study', '--participant', 'P12', '--protocol', {str(tmp_path / 'lsl.toml')!r}, "
            f"'--headless', '--lsl', '--sessions', {str(tmp_path / 'sessions')!r}]))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert done.returncode == 2 and "pip install pylsl" in done.stderr
    assert not (tmp_path / "sessions").exists(), "a refused session left a folder behind"
