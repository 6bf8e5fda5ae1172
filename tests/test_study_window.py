"""The windowed study: the exhibit window with the experimenter panel, its session logged where
the runtime runs (this process or the physics process), and what the panel does to the log."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import glfw
import numpy as np
import pytest

from app.render.offscreen import read_png
from app.study.live import COMPLETE, STOPPED, StudySpec
from app.study.replay import check
from app.window.backends import Event, WindowUnavailable
from tests.test_window import wait_for_file, wait_for_window, xdo

ROOT = Path(__file__).resolve().parents[1]
SIZE = (640, 360)
PROTOCOL = """name = "windowed"
description = "a short windowed session: the red apple's interest raised every half second"
profile = "paper"
duration = {duration}
seed = 11
[[ramp]]
key = "attention.top_down.redapple"
start = 0.2
step = 0.2
every = 0.5
"""


def query(path: Path, sql: str) -> list[tuple]:
    conn = sqlite3.connect(path / "session.sqlite")
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def panel_pixels(img) -> int:
    """Dark blue-grey panel pixels in the bottom-right quarter, where the experimenter panel sits."""
    h, w = img.shape[:2]
    part = img[h // 2:, w // 2:].astype(int)
    r, g, b = part[..., 0], part[..., 1], part[..., 2]
    return int(((r < 70) & (g < 80) & (b < 110) & (b >= r)).sum())


def open_app(spec: StudySpec, physics: str) -> tuple[object, object]:
    """A study's ExhibitApp on the null backend with the experimenter panel (skips without EGL)."""
    from app.host.start import start_sim
    from app.ui.study_panel import StudyPanel
    from app.window.app import ExhibitApp, Options
    from app.window.backends import open_window

    try:
        window = open_window("null", SIZE)
    except WindowUnavailable as exc:
        pytest.skip(str(exc))
    sim = start_sim(None, physics, study=spec)
    app = ExhibitApp(sim, window, Options(max_seconds=0.5, hint=False))
    panel = StudyPanel(sim.study, app.set_paused)
    app.panels.append(panel)
    return app, panel


def participant_view(app) -> np.ndarray:
    """The frame a participant sees (no overlay, no panel) at full resolution."""
    scale, shown = app.render_scale, app.panels_shown
    app.render_scale, app.panels_shown = 1.0, False
    try:
        app.draw(1 / 30)
        return app.window.read_pixels().astype(int)
    finally:
        app.render_scale, app.panels_shown = scale, shown


def video_frame(session: Path, t: float, out: Path) -> np.ndarray:
    """The one frame `render-video` makes of the tick at `t` (50 fps: one frame per tick)."""
    import imageio_ffmpeg

    from app.entry.video import render_video

    render_video(session, out, t, t + 0.02, SIZE, 50.0, progress=False)
    reader = imageio_ffmpeg.read_frames(str(out))
    next(reader)
    return np.frombuffer(next(reader), np.uint8).reshape(SIZE[1], SIZE[0], 3)


def run_for(app, seconds: float) -> None:
    app.options.max_seconds = seconds
    app.run()


def wait_for_event(sessions: Path, kind: str, timeout: float = 60.0) -> None:
    """Wait until the one session under `sessions` has logged an event of `kind` (the window
    acts on a click or key at its next frame, which on a busy machine may be a while)."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for db in sessions.glob("*/session.sqlite"):
            try:
                conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
                try:
                    if conn.execute("SELECT 1 FROM events WHERE kind = ?", (kind,)).fetchone():
                        return
                finally:
                    conn.close()
            except sqlite3.Error:
                pass
        time.sleep(0.2)
    raise AssertionError(f"no {kind} event logged within {timeout} s")


def session_state(app) -> str | None:
    """The session's state as the window last heard it (None before the first word from it)."""
    status = app.sim.study.status()
    return None if status is None else status.state


def run_until(app, t: float, wall_limit: float = 120.0) -> None:
    """Run the window until the simulation reaches `t` s (however slow the machine is today)."""
    waited = 0.0
    while app.sim.snapshot.state.t < t and waited < wall_limit and session_state(app) != STOPPED:
        run_for(app, 0.2)
        waited += 0.2


@pytest.fixture()
def protocols(tmp_path) -> Iterator[Path]:
    (tmp_path / "long.toml").write_text(PROTOCOL.format(duration=60.0), encoding="utf-8")
    (tmp_path / "short.toml").write_text(PROTOCOL.format(duration=1.5), encoding="utf-8")
    yield tmp_path


def test_panel_markers_pause_stop_and_tuning_are_logged_and_replay_exactly(protocols):
    spec = StudySpec("P07", str(protocols / "long.toml"), str(protocols / "sessions"))
    app, panel = open_app(spec, "inline")
    try:
        run_until(app, 1.0)
        app.draw(1 / 30)
        shown = app.window.read_pixels()
        assert panel_pixels(shown) > 0.05 * SIZE[0] * SIZE[1] / 4, "the experimenter panel is not drawn"
        status = app.sim.study.status()
        assert status.participant == "P07" and status.protocol == "windowed" and status.elapsed > 0
        assert status.fired >= 1 and status.step_label.startswith("ramp attention.top_down.redapple")

        panel.note = "participant laughed"
        panel.mark()
        panel.set_paused(True)  # the panel's Pause button
        t_paused = app.sim.snapshot.state.t
        run_for(app, 0.4)
        assert app.sim.snapshot.state.t == t_paused, "time ran on while paused"
        live = participant_view(app)
        panel.mark()  # no note, while paused: written at once
        panel.set_paused(False)
        app.sim.reconfigure({"mind.t_look": 0.07}, "overlay")  # a slider moved during the session
        run_until(app, t_paused + 0.6)
        assert app.sim.snapshot.state.t > t_paused
        app.sim.study.stop()  # the panel's Stop, confirmed
        t_stopped = app.sim.snapshot.state.t
        run_for(app, 0.3)
        assert app.sim.snapshot.state.t == t_stopped, "the runtime ran on after the session was stopped"
        assert app.sim.study.status().state == STOPPED

        app.handle([Event("key", key=glfw.KEY_F2, action=glfw.PRESS)])  # F2: the participant's clean view
        app.draw(1 / 30)
        assert panel_pixels(app.window.read_pixels()) < 0.1 * panel_pixels(shown)
        path = Path(app.sim.study.status().path)
    finally:
        app.close()
        app.sim.close()
    events = query(path, "SELECT kind, subject, detail FROM events ORDER BY id")
    kinds = [e[0] for e in events]
    assert ("marker", "participant laughed") in [(k, s) for k, s, _ in events]
    assert ("marker", "marker 2") in [(k, s) for k, s, _ in events]
    assert kinds.index("pause") < kinds.index("resume")
    end = [json.loads(d) for k, _, d in events if k == "end"]
    assert end and end[0]["reason"] == "stopped by the experimenter" and end[0]["complete"] is False
    sets = [json.loads(a) for (a,) in query(path, "SELECT args FROM inputs WHERE action = 'set'")]
    assert any(s.get("mind.t_look") == 0.07 for s in sets), "the overlay's tuning change is not a recorded input"
    ticks, mismatch = check(path)
    assert mismatch is None and ticks > 50
    # The video of the paused moment shows what the participant saw then; a moment later differs.
    same = video_frame(path, t_paused, protocols / "at-pause.mp4")
    later = video_frame(path, t_paused - 0.5, protocols / "earlier.mp4")
    assert np.abs(same.astype(int) - live).mean() < 3.0
    assert np.abs(later.astype(int) - live).mean() > 2 * np.abs(same.astype(int) - live).mean()


def test_session_in_the_physics_process_completes_at_the_protocol_duration(protocols):
    """A session in the physics process ends exactly at the protocol's 1.5 s (75 ticks logged,
    "completed"), the marker made during it logged, and nothing moves after the end.  The window
    runs until the session says complete, however slow the machine; whether the process keeps
    real time meanwhile is window_bench's figure, not this test's."""
    spec = StudySpec("P08", str(protocols / "short.toml"), str(protocols / "sessions"))
    app, panel = open_app(spec, "process")
    try:
        run_until(app, 0.2)
        assert session_state(app) != COMPLETE, "the session ended before the window's first frames"
        panel.note = "warm-up over"
        panel.mark()
        waited = 0.0
        while session_state(app) != COMPLETE and waited < 120.0:
            run_for(app, 0.2)
            waited += 0.2
        status = app.sim.study.status()
        assert status is not None and status.state == COMPLETE and status.markers == 1
        assert abs(app.sim.snapshot.state.t - 1.5) < 1e-9, "the runtime did not stop at the protocol's end"
        run_for(app, 0.5)  # the window goes on drawing: the creature must stay where it ended
        assert abs(app.sim.snapshot.state.t - 1.5) < 1e-9, "the runtime ran on after the protocol's end"
        path = Path(status.path)
    finally:
        app.close()
        app.sim.close()
    manifest = dict(query(path, "SELECT key, value FROM manifest"))
    assert json.loads(manifest["input"])["kind"] == "live"
    assert json.loads(manifest["participant"]) == "P08"
    assert query(path, "SELECT COUNT(*) FROM ticks")[0][0] == 75
    assert ("marker", "warm-up over") in query(path, "SELECT kind, subject FROM events")
    end = [json.loads(d) for (d,) in query(path, "SELECT detail FROM events WHERE kind = 'end'")]
    assert end == [{"reason": "completed", "ticks": 75, "complete": True}]
    assert check(path)[1] is None


def study(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app", "study", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)


def test_windowed_study_command_runs_and_bad_options_exit_2(protocols):
    sessions = protocols / "sessions"
    done = study("--participant", "P09", "--protocol", str(protocols / "short.toml"), "--backend", "null",
                 "--physics", "inline", "--max-seconds", "2", "--sessions", str(sessions))
    if done.returncode != 0 and "EGL" in done.stderr:
        pytest.skip(done.stderr)
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.strip().splitlines()[-1])
    assert folder.parent == sessions and folder.name.startswith("P09_")
    assert query(folder, "SELECT COUNT(*) FROM ticks")[0][0] > 0
    bad_device = study("--participant", "P09", "--protocol", str(protocols / "short.toml"), "--device", "nosuch",
                       "--backend", "null", "--sessions", str(sessions))
    assert bad_device.returncode == 2 and "--device" in bad_device.stderr
    input_without_headless = study("--participant", "P09", "--protocol", str(protocols / "short.toml"),
                                   "--input", "x.toml", "--sessions", str(sessions))
    assert input_without_headless.returncode == 2 and "--input" in input_without_headless.stderr
    assert len(list(sessions.iterdir())) == 1, "a refused session left a folder behind"


def test_replay_window_seeks_pauses_and_changes_speed(protocols):
    """The replay window plays a recorded 6 s session, pauses (the play head holds), steps one
    tick, seeks to the recorded frame, plays 4x (the head moves four times the frame's time) and
    jumps to the start and 5 s on.  Speeds are checked through the play head in simulated time
    (the window's frame time handed in); how fast the replay process re-simulates on this machine
    is study_bench's "replay" figure, not this test's."""
    import time

    from app.host.remote_replay import ReplaySim
    from app.study.session import run_session, state_digest
    from app.window.app import Options
    from app.window.backends import open_window
    from app.window.replay_app import ReplayApp

    (protocols / "six.toml").write_text(PROTOCOL.format(duration=6.0), encoding="utf-8")
    path = run_session("P10", protocols / "six.toml", protocols / "sessions")
    try:
        window = open_window("null", SIZE)
    except WindowUnavailable as exc:
        pytest.skip(str(exc))
    sim = ReplaySim(path)
    app = ReplayApp(sim, window, Options(max_seconds=0.2, hint=False))
    digests = dict(query(path, "SELECT tick, digest FROM ticks"))
    try:
        assert sim.duration == pytest.approx(6.0)
        started, waited = time.monotonic(), 0.0
        while sim.head < 0.3 and waited < 120.0:  # the window plays at 1x, however slowly today
            run_for(app, 0.2)
            waited += 0.2
        played = time.monotonic() - started
        assert 0.3 <= sim.head <= played + 0.1, "1x played faster than the wall clock"
        assert sim.snapshot.state.t == pytest.approx(sim.tick_at(sim.head) * sim.dt)
        app.handle([Event("key", key=glfw.KEY_SPACE, action=glfw.PRESS)])
        held = sim.head
        run_for(app, 0.3)
        assert sim.paused and sim.head == held, "the play head moved while paused"
        deadline = time.monotonic() + 120.0
        while not sim.done and time.monotonic() < deadline:  # the whole session re-simulated
            sim.receive()
            time.sleep(0.01)
        assert sim.done and sim.simulated == pytest.approx(6.0)
        sim.advance(0.5)
        assert sim.head == held, "the play head moved while paused"
        app.handle([Event("key", key=glfw.KEY_PERIOD, action=glfw.PRESS)])  # one tick forward
        assert sim.head == pytest.approx(held + sim.dt)
        sim.seek(0.4)
        assert sim.snapshot.state.t == pytest.approx(0.4)
        assert state_digest(sim.snapshot) == digests[20], "the frame at 0.4 s is not the recorded tick 20"
        app.handle([Event("key", key=glfw.KEY_RIGHT_BRACKET, action=glfw.PRESS)])
        app.handle([Event("key", key=glfw.KEY_RIGHT_BRACKET, action=glfw.PRESS)])
        assert sim.speed == 4.0
        app.handle([Event("key", key=glfw.KEY_SPACE, action=glfw.PRESS)])
        sim.advance(0.25)  # a quarter second frame at 4x: one simulated second on
        assert sim.head == pytest.approx(1.4) and sim.snapshot.state.t == pytest.approx(1.4)
        assert state_digest(sim.snapshot) == digests[70]
        run_for(app, 0.2)
        assert sim.head > 1.4, "the window did not play on at 4x"
        app.handle([Event("key", key=glfw.KEY_HOME, action=glfw.PRESS)])
        assert sim.head == 0.0 and sim.snapshot.state.t == 0.0
        app.handle([Event("key", key=glfw.KEY_RIGHT, action=glfw.PRESS)])
        assert sim.head == pytest.approx(5.0)
        assert state_digest(sim.snapshot) == digests[250]
        marks = [e.kind for e in sim.events]
        assert "schedule" in marks and "end" in marks
    finally:
        app.close()
        sim.close()


def button_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of ImGui's blue buttons over the dark panel."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b > 110) & (b - r > 60) & (g > 60) & (g < b) & (r < 110)


def test_real_study_window_under_xvfb_marks_with_a_typed_note_and_pauses(xvfb, tmp_path):
    """`vcreature study` in a real glfw window: clicking the panel's note field, typing and
    pressing Enter logs the marker; clicking Pause pauses; Esc closes and the session ends."""
    import os
    import signal
    import time

    display = xvfb
    (tmp_path / "long.toml").write_text(PROTOCOL.format(duration=120.0), encoding="utf-8")
    shots = tmp_path / "shots"
    env = {**os.environ, "DISPLAY": display, "PYTHONPATH": str(ROOT), "VCREATURE_SCREENSHOT_DIR": str(shots)}
    proc = None
    try:
        proc = subprocess.Popen([sys.executable, "-m", "app", "study", "--participant", "P13", "--protocol",
                                 str(tmp_path / "long.toml"), "--size", "960x540", "--sessions",
                                 str(tmp_path / "sessions")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env, cwd=ROOT)
        wid = wait_for_window(display, "vcreature study P13", proc)
        deadline = time.monotonic() + 60.0  # a loaded machine draws its first frames slowly:
        for n in range(1, 1000):            # screenshots until the panel is drawn
            xdo(display, "key", "--window", wid, "F12")
            frame = read_png(wait_for_file(shots, n)[-1])
            ys, xs = np.nonzero(button_mask(frame[:, 600:]))
            if len(xs) > 100 or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert len(xs) > 100, "no experimenter panel buttons on the screen"
        right = xs > xs.max() - 20   # the Mark button: the rightmost one
        mark_y = int(ys[right].mean())
        left = xs < xs.min() + 20    # Pause: the leftmost one, in the row above
        pause = (600 + int(xs[left].mean()), int(ys[left].mean()))
        assert pause[1] < mark_y
        xdo(display, "mousemove", "--window", wid, str(600 + int(xs[right].min()) - 60), str(mark_y))
        time.sleep(0.3)
        xdo(display, "click", "--window", wid, "1")
        time.sleep(0.3)
        xdo(display, "type", "--window", wid, "--delay", "40", "reached twice")
        xdo(display, "key", "--window", wid, "Return")
        wait_for_event(tmp_path / "sessions", "marker")
        xdo(display, "mousemove", "--window", wid, str(pause[0]), str(pause[1]))
        time.sleep(0.3)
        xdo(display, "click", "--window", wid, "1")
        wait_for_event(tmp_path / "sessions", "pause")
        xdo(display, "key", "--window", wid, "Escape")
        out, err = proc.communicate(timeout=30)
    finally:
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    folder = Path(out.strip().splitlines()[-1])
    events = query(folder, "SELECT kind, subject FROM events ORDER BY id")
    assert ("marker", "reached twice") in events, events
    assert ("pause", None) in events
    assert events[-1] == ("end", "window closed")


def test_killed_physics_process_leaves_a_readable_session_and_one_clear_message(protocols):
    """SIGKILL of the physics process mid-session: the window says so in one line and exits 1;
    the database keeps the ticks to within a second of the kill and shows as unfinished."""
    import os
    import signal
    import time

    sessions = protocols / "sessions"
    proc = subprocess.Popen([sys.executable, "-m", "app", "study", "--participant", "P14", "--protocol",
                             str(protocols / "long.toml"), "--backend", "null", "--max-seconds", "60",
                             "--sessions", str(sessions)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        ticks = 0
        while ticks < 100 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.3)
            found = list(sessions.glob("P14_*/session.sqlite"))
            if found:
                try:
                    ticks = query(found[0].parent, "SELECT COUNT(*) FROM ticks")[0][0]
                except sqlite3.OperationalError:
                    ticks = 0
        assert ticks >= 100, proc.stderr.read() if proc.poll() is not None else "no ticks logged"
        children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
        physics = [int(c) for c in children
                   if "resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes().decode(errors="replace")]
        assert len(physics) == 1, children
        time.sleep(1.0)
        os.kill(physics[0], signal.SIGKILL)
        killed = time.monotonic()
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1, err
    assert "Traceback" not in err and "ended unexpectedly" in err and "sessions --close" in err
    folder = next(sessions.glob("P14_*"))
    rows = query(folder, "SELECT tick, t, mono FROM ticks ORDER BY tick")
    assert [r[0] for r in rows] == list(range(1, len(rows) + 1)), "ticks are missing in the middle"
    assert killed - rows[-1][2] < 1.0, f"the last {killed - rows[-1][2]:.2f} s before the kill were lost"
    assert not query(folder, "SELECT * FROM events WHERE kind = 'end'"), "a killed session has no end row"
    listed = subprocess.run([sys.executable, "-m", "app", "sessions", "--sessions", str(sessions)],
                            capture_output=True, text=True, cwd=ROOT, timeout=60).stdout
    assert "P14" in listed and "UNFINISHED" in listed
