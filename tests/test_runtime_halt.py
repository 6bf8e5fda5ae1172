"""Stopping is the runtime's own state: after a halt nothing moves, however the runtime is driven;
and every way a windowed session ends leaves the end row the README promises."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.config import load_config
from app.runtime import Runtime
from app.study.live import COMPLETE, LiveStudy, StudySpec
from tests.test_study_window import PROTOCOL

ROOT = Path(__file__).resolve().parents[1]


def halting_at(runtime: Runtime, t_halt: float) -> None:
    """An observer that halts the runtime at the tick that reaches `t_halt`, as a protocol's end does."""
    def observe(snapshot: object) -> None:
        if runtime.snapshot.state.t >= t_halt - 1e-9:
            runtime.halt("enough")
    runtime.on_tick.append(observe)


def test_no_step_after_a_halt_whichever_way_the_runtime_is_driven():
    runtime = Runtime(load_config("paper"))
    try:
        halting_at(runtime, 0.1)
        # One call owing many ticks (a loaded machine's catch-up) must still stop at the halt.
        runtime.advance(10.0)
        assert runtime.halted == "enough"
        steps, t = runtime.clock.step, runtime.snapshot.state.t
        assert abs(t - 0.1) < 1e-9
        runtime.advance(10.0)
        runtime.advance_steps(1.0)
        runtime.tick()
        assert runtime.step() is False
        assert (runtime.clock.step, runtime.snapshot.state.t) == (steps, t)
    finally:
        runtime.close()


def test_the_headless_loop_asks_before_every_tick_and_stops_at_a_halt():
    from app.headless import for_ticks, run_headless

    runtime = Runtime(load_config("paper"))
    try:
        seen: list[float] = []
        assert run_headless(lambda: seen.append(runtime.tick().state.t), for_ticks(runtime, 5)) == 5
        assert seen == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.1])
        halting_at(runtime, 0.16)  # a protocol's end three ticks on
        assert run_headless(lambda: seen.append(runtime.tick().state.t), for_ticks(runtime, 50)) == 3
        assert runtime.halted == "enough" and runtime.snapshot.state.t == pytest.approx(0.16)
    finally:
        runtime.close()


def test_an_error_inside_a_tick_halts_the_runtime():
    class Failing:
        def before_tick(self, t, world, rng):
            if t > 0.05:
                raise RuntimeError("the hand fell off")
            return {}

    runtime = Runtime(load_config("paper"), driver=Failing())
    try:
        with pytest.raises(RuntimeError):
            runtime.advance(1.0)
        assert runtime.halted is not None and "the hand fell off" in runtime.halted
        steps = runtime.clock.step
        assert runtime.advance(1.0) == 0 and runtime.clock.step == steps
    finally:
        runtime.close()


def test_a_live_session_stops_the_runtime_at_the_protocols_end(tmp_path):
    (tmp_path / "short.toml").write_text(PROTOCOL.format(duration=1.5), encoding="utf-8")
    study = LiveStudy(StudySpec("P21", str(tmp_path / "short.toml"), str(tmp_path / "sessions")))
    runtime = study.build_runtime(_NoInput())
    try:
        for _ in range(30):  # each call owes far more ticks than are left (up to the catch-up cap)
            runtime.advance(1.0)
        assert study.state == COMPLETE and runtime.halted == "protocol complete"
        assert abs(runtime.snapshot.state.t - 1.5) < 1e-9
    finally:
        study.close()
        runtime.close()
    conn = sqlite3.connect(Path(study.session.path) / "session.sqlite")
    try:
        assert conn.execute("SELECT COUNT(*), MAX(t) FROM ticks").fetchone() == (75, pytest.approx(1.5))
    finally:
        conn.close()


class _NoInput:
    def before_tick(self, t, world, rng):
        return {}


def _session_end(sessions: Path) -> dict:
    (folder,) = list(sessions.iterdir())
    conn = sqlite3.connect(folder / "session.sqlite")
    try:
        (detail,) = conn.execute("SELECT detail FROM events WHERE kind = 'end'").fetchone()
    finally:
        conn.close()
    return json.loads(detail)


def _ticks(sessions: Path) -> int:
    try:
        (folder,) = list(sessions.iterdir())
        # read-only: a plain connect made an empty session.sqlite before the session did, which
        # then refused to start ("already exists")
        conn = sqlite3.connect(f"file:{folder / 'session.sqlite'}?mode=ro", uri=True)
        try:
            return int(conn.execute("SELECT COUNT(*) FROM ticks").fetchone()[0])
        finally:
            conn.close()
    except (ValueError, sqlite3.Error, FileNotFoundError):
        return 0


@pytest.mark.parametrize(("sig", "reason"), [(signal.SIGTERM, "terminated (SIGTERM)"),
                                             (signal.SIGINT, "interrupted (SIGINT)")])
def test_a_signal_ends_a_windowed_session_as_incomplete_with_its_name(tmp_path, sig, reason):
    (tmp_path / "long.toml").write_text(PROTOCOL.format(duration=60.0), encoding="utf-8")
    sessions = tmp_path / "sessions"
    proc = subprocess.Popen([sys.executable, "-m", "app", "study", "--participant", "P22", "--protocol",
                             str(tmp_path / "long.toml"), "--backend", "null", "--max-seconds", "120",
                             "--sessions", str(sessions)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        while _ticks(sessions) < 5 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        if proc.poll() is not None and "EGL" in proc.stderr.read():
            pytest.skip("no EGL")
        assert _ticks(sessions) >= 5, "the session never logged"
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    end = _session_end(sessions)
    assert end["reason"] == reason and end["complete"] is False
    listed = subprocess.run([sys.executable, "-m", "app", "sessions", "--sessions", str(sessions)],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert "finished, incomplete" in listed.stdout and reason in listed.stdout
