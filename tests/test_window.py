"""The exhibit window: the null (EGL) backend driven by injected events, clear errors, and the
real `vcreature run` window under Xvfb driven by xdotool."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import glfw
import numpy as np
import pytest

from app.config import load_config
from app.render.common import RenderUnavailable
from app.render.offscreen import read_png
from app.window.backends import Event

ROOT = Path(__file__).resolve().parents[1]
SIZE = (480, 270)


def creature_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the creature's warm skin (as in test_render)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 150) & (r >= g) & (g > b) & (r - b > 70) & (g > 90)


def panel_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the overlay's dark blue-grey panels."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r < 70) & (g < 80) & (b < 110) & (b >= r)


def hand_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the player's light blue hand."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (b > 200) & (g > 150) & (r < 190) & (b - r > 50)


@pytest.fixture()
def app(null_exhibit) -> object:
    """An ExhibitApp on the null backend, two frames a run."""
    return null_exhibit(SIZE, max_frames=2)


def key(k: int) -> list[Event]:
    """A press and a release of key k."""
    return [Event("key", key=k, action=glfw.PRESS), Event("key", key=k, action=glfw.RELEASE)]


def test_keys_toggle_views_and_pause(app) -> None:
    """F1/Tab overlay, V aids, O orbit, Space pause, period one tick while paused, Esc quits."""
    assert not app.overlay_shown and not app.aids_shown and not app.orbit_view
    app.handle(key(glfw.KEY_F1) + key(glfw.KEY_V) + key(glfw.KEY_O))
    assert app.overlay_shown and app.aids_shown and app.orbit_view
    app.handle(key(glfw.KEY_TAB))
    assert not app.overlay_shown
    app.handle(key(glfw.KEY_SPACE))
    assert app.paused
    t0 = app.runtime.snapshot.state.t
    app.run()
    assert app.runtime.snapshot.state.t == t0  # paused: no time passes
    app.handle(key(glfw.KEY_PERIOD))
    app.options.max_frames = 1
    app.run()
    assert app.runtime.snapshot.state.t == pytest.approx(t0 + app.runtime.config.physics.control_dt)
    yaw = app.orbit.yaw
    app.handle(key(glfw.KEY_LEFT))
    assert app.orbit.yaw != yaw
    app.handle(key(glfw.KEY_ESCAPE))
    assert app.window.should_close()


def test_frames_show_creature_and_overlay(app) -> None:
    """The drawn frame has the creature; with the overlay its panels cover the top left."""
    app.run()
    plain = app.window.read_pixels()
    assert creature_mask(plain)[: SIZE[1] // 2, SIZE[0] // 3: 2 * SIZE[0] // 3].mean() > 0.1
    app.handle(key(glfw.KEY_F1))
    app.draw(1 / 60)  # ImGui sizes auto-fitting panels on their first frame and shows them on the next
    app.draw(1 / 60)
    shown = app.window.read_pixels()
    assert panel_mask(shown[10:60, 15:120]).mean() > 0.4
    assert panel_mask(plain[10:60, 15:120]).mean() < 0.05


def test_a_screenshot_notes_the_simulated_time_it_shows(app, tmp_path: Path) -> None:
    """An F12 screenshot's PNG says which simulated moment it shows (a test of a loaded window
    waits on that, not on the wall clock), and the frame reads back whole."""
    from app.render.offscreen import png_notes
    from app.window.app import SIM_TIME_NOTE

    for _ in range(30):
        app.runtime.tick()
    path = app.screenshot(tmp_path / "frame.png")
    assert float(png_notes(path)[SIM_TIME_NOTE]) == pytest.approx(app.runtime.snapshot.state.t, abs=1e-3)
    assert app.runtime.snapshot.state.t == pytest.approx(0.6)
    img = read_png(path)
    assert img.shape == (SIZE[1], SIZE[0], 3) and creature_mask(img).mean() > 0.02


def test_mouse_moves_the_hand_under_the_cursor(app) -> None:
    """Moving the mouse puts the hand's target on the ray through the cursor; the wheel pushes it
    away from the viewer; ticks pass it to the world."""
    before = app.mouse.target.copy()
    camera = app.camera()
    target = np.array([0.45, 0.10, -0.10])
    app.mouse.target = target.copy()  # the plane through the hand
    pixel = camera.project(target[None] + np.array([[0.0, 0.08, 0.05]]), SIZE)[0]
    app.handle([Event("move", x=float(pixel[0]), y=float(pixel[1]))])
    moved = app.mouse.target
    assert moved[1] > target[1] + 0.05 and moved[2] > target[2] + 0.03
    assert np.linalg.norm(moved - before) > 0.05
    start = moved.copy()
    app.handle([Event("scroll", dy=2.0)])
    assert app.mouse.target[0] < start[0] - 0.02  # away from the viewer: towards the creature (-x)
    for _ in range(25):
        app.runtime.tick()
    assert np.allclose(app.runtime.snapshot.state.pointer_target, app.mouse.target)


def test_overlay_saves_and_reloads_a_profile(app, tmp_path: Path) -> None:
    """Save writes only the keys that differ from default.toml; reload applies a profile live."""
    app.runtime.reconfigure({"attention.top_down.redapple": 0.25, "mind.t_look": 0.07}, "test")
    path = tmp_path / "tuned.toml"
    message = app.overlay.save(app.sim.config, str(path))
    assert "saved" in message
    text = path.read_text()
    assert "redapple = 0.25" in text and "t_look = 0.07" in text and "k_T" not in text
    assert load_config(str(path)).attention.top_down["redapple"] == 0.25
    app.runtime.reconfigure({"attention.top_down.redapple": 0.9}, "test")
    assert "reloaded" in app.overlay.reload(app.sim, str(path))
    assert app.runtime.config.attention.top_down["redapple"] == 0.25
    assert "no such file" in app.overlay.reload(app.sim, str(tmp_path / "nope.toml"))


def snapshots_until(sim, done: Callable[[list], bool], timeout: float = 60.0) -> list:
    """Every snapshot the physics process sends until `done(snapshots so far)` (AssertionError
    after `timeout` wall seconds: generous, for a busy machine)."""
    got: list = []
    deadline = time.monotonic() + timeout
    while not done(got):
        assert time.monotonic() < deadline, f"timed out after {len(got)} snapshots"
        sim.advance(0.0)
        got += sim.drain()
        time.sleep(0.01)
    return got


def test_physics_process_keeps_time_and_takes_input() -> None:
    """The physics process advances by itself, following the hand and tuning; paused, it runs
    one control tick per single step and nothing in between; unpaused, it goes on.  Asserted in
    simulated time and by the order of the process's messages (the hand's target as a marker),
    not in wall seconds: whether it keeps real time is window_bench's "physics real-time factor"."""
    from app.devices.mouse import MouseDriver
    from app.host.remote import RemoteSim

    config = load_config()
    dt = config.physics.control_dt
    sim = RemoteSim(None, config, MouseDriver(config.pointer.start))
    try:
        t0 = sim.snapshot.state.t
        sim.drain()
        sim.mouse.target = np.array([0.5, 0.1, -0.1])
        sim.send_pointer()
        sim.reconfigure({"mind.t_look": 0.09}, "test")
        ran = snapshots_until(sim, lambda got: bool(got) and got[-1].state.t >= t0 + 0.5)
        times = [snap.state.t for snap in ran]
        assert np.all(np.diff(times) > 0), "time went backwards"
        assert np.allclose(sim.snapshot.state.pointer_target, (0.5, 0.1, -0.1))
        assert sim.config.mind.t_look == 0.09

        def step_to(target: tuple[float, float, float]) -> list:
            """Move the hand while paused, then one single step: the snapshots up to the step's."""
            sim.mouse.target = np.array(target)
            sim.send_pointer()
            sim.step()
            return snapshots_until(sim, lambda got: bool(got) and np.allclose(got[-1].state.pointer_target, target))

        sim.set_paused(True)
        first = step_to((0.45, 0.0, -0.1))  # the paced ticks before the pause, then the step
        stepped = first[-1].state.t
        assert len(first) == 1 or stepped == pytest.approx(first[-2].state.t + dt)
        time.sleep(0.3)  # give a paused process the chance to tick by itself (it must not)
        second = step_to((0.4, -0.1, -0.1))
        assert len(second) == 1, "the paused process sent ticks of its own"
        assert second[0].state.t == pytest.approx(stepped + dt)
        sim.set_paused(False)
        snapshots_until(sim, lambda got: bool(got) and got[-1].state.t >= stepped + dt + 0.2)
    finally:
        sim.close()
    assert not sim.proc.is_alive()


def test_no_display_is_one_clear_message(tmp_path: Path) -> None:
    """`vcreature run` without a display: one message naming what is missing and the headless
    command, exit code 2, no traceback."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT)
    result = subprocess.run([sys.executable, "-m", "app", "run"], capture_output=True, text=True, env=env,
                            cwd=ROOT, timeout=60)
    assert result.returncode == 2, result.stderr
    assert "display" in result.stderr and "vcreature scenario" in result.stderr
    assert "Traceback" not in result.stderr


def test_failing_shader_is_one_clear_message(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """A shader the driver refuses: exit code 2 and a message, not a moderngl traceback."""
    from app.entry import cli
    from app.render import renderer

    monkeypatch.setattr(renderer, "SCENE_FS", "#version 330\nvoid main() { not glsl }\n")
    try:
        from app.render.offscreen import create_context

        create_context().release()
    except RenderUnavailable as exc:
        pytest.skip(str(exc))
    assert cli.main(["run", "--backend", "null", "--size", "160x90", "--physics", "inline"]) == 2
    err = capsys.readouterr().err
    assert "shader" in err and "vcreature scenario" in err


def test_bad_size_is_a_clear_error(capsys: pytest.CaptureFixture) -> None:
    """--size must be WIDTHxHEIGHT."""
    from app.entry import cli

    assert cli.main(["run", "--size", "huge"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err


def test_screenshot_command_writes_a_frame(tmp_path: Path) -> None:
    """`vcreature screenshot` plays a scenario to --at and writes the frame with the overlay."""
    out = tmp_path / "shot.png"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run([sys.executable, "-m", "app", "screenshot", str(out), "--scenario",
                             str(ROOT / "config/scenarios/look_at_still_apple.toml"), "--at", "0.5", "--size",
                             "480x270", "--overlay"], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    if result.returncode == 2 and "OpenGL" in result.stderr:
        pytest.skip(result.stderr)
    assert result.returncode == 0, result.stderr
    img = read_png(out)
    assert img.shape == (270, 480, 3)
    assert panel_mask(img[10:60, 15:120]).mean() > 0.4


# -- the real window under Xvfb ----------------------------------------------------------------
def xdo(display: str, *args: str) -> str:
    """Run xdotool on the display."""
    result = subprocess.run(["xdotool", *args], capture_output=True, text=True, timeout=30,
                            env={**os.environ, "DISPLAY": display})
    return result.stdout


def wait_for_window(display: str, title: str, proc: subprocess.Popen, timeout: float = 30.0) -> str:
    """The X id of the first window named exactly `title` that `proc` opens (fails if none does)."""
    window = ""
    deadline = time.monotonic() + timeout
    while not window and time.monotonic() < deadline and proc.poll() is None:
        window = xdo(display, "search", "--name", f"^{title}$").strip()
        time.sleep(0.2)
    assert window, f"no window appeared: {proc.stderr.read() if proc.stderr and proc.poll() is not None else ''}"
    return window.splitlines()[0]


def wait_for_file(folder: Path, count: int, timeout: float = 20.0) -> list[Path]:
    """Wait until the folder holds `count` screenshots."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        shots = sorted(folder.glob("vcreature-*.png"))
        if len(shots) >= count:
            time.sleep(0.2)
            return shots
        time.sleep(0.1)
    raise AssertionError(f"no screenshot {count} in {folder}")


def test_real_window_under_xvfb(xvfb: str, tmp_path: Path) -> None:
    """`vcreature run --operator` opens, follows synthetic mouse moves with the hand, shows the
    creature and the overlay on its F12 screenshot, and exits with 0 on SIGTERM."""
    env = {**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(ROOT), "VCREATURE_SCREENSHOT_DIR": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "app", "run", "--operator", "--size", "960x540"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        wid = wait_for_window(xvfb, "vcreature", proc)
        for x in range(380, 470, 15):  # wave on the creature's right (image left) ...
            xdo(xvfb, "mousemove", "--window", wid, str(x), "300")
            time.sleep(0.1)
        shots = [0]

        def hand_x(img: np.ndarray) -> float:
            xs = np.nonzero(hand_mask(img[:, 300:680]))[1]
            return float(xs.mean()) if len(xs) else math.nan

        def shot_until(test: Callable[[np.ndarray], bool], timeout: float = 60.0) -> np.ndarray:
            """F12 until a frame passes `test` (a loaded machine draws the moved hand late)."""
            deadline = time.monotonic() + timeout
            while True:
                xdo(xvfb, "key", "--window", wid, "F12")
                shots[0] += 1
                img = read_png(wait_for_file(tmp_path, shots[0], timeout=60.0)[-1])
                if test(img) or time.monotonic() > deadline:
                    return img
                time.sleep(0.3)
        left = shot_until(lambda img: hand_x(img) < 220)  # (nan: not yet in view)
        for x in range(470, 620, 15):  # ... then on its left (image right)
            xdo(xvfb, "mousemove", "--window", wid, str(x), "300")
            time.sleep(0.1)
        right = shot_until(lambda img: hand_x(img) > hand_x(left) + 30)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert left.shape == (540, 960, 3)
    assert creature_mask(left)[60:300, 380:580].mean() > 0.1  # the creature in the middle
    assert panel_mask(left[15:80, 20:200]).mean() > 0.4  # the Attention panel, top left
    assert panel_mask(left[15:80, 700:940]).mean() > 0.4  # the Tuning panel, top right
    xs = [hand_x(img) for img in (left, right)]
    assert xs[1] > xs[0] + 30, f"the hand did not follow the mouse: {xs}"


def test_key_table_binds_over_the_base_and_falls_through() -> None:
    """A key bound later wins while its condition holds, else the earlier binding runs; repeats and
    typing only reach the bindings that take them (Tab while typing in a field does nothing)."""
    from app.input_map import InputMap

    done: list[str] = []
    keys = InputMap()
    orbit = [False]
    keys.bind(glfw.KEY_LEFT, lambda: done.append("turn"), "turn", repeat=True, when=lambda: orbit[0])
    keys.bind(glfw.KEY_LEFT, lambda: done.append("seek"), "seek", when=lambda: not orbit[0])
    keys.bind(glfw.KEY_F1, lambda: done.append("overlay"), "overlay", typing=True)
    keys.bind(glfw.KEY_TAB, lambda: done.append("overlay"), "overlay")
    assert keys.press(glfw.KEY_LEFT, first=True) and done == ["seek"]
    assert not keys.press(glfw.KEY_LEFT, first=False)  # seeking takes no repeats
    orbit[0] = True
    assert keys.press(glfw.KEY_LEFT, first=False) and done == ["seek", "turn"]
    assert not keys.press(glfw.KEY_TAB, first=True, typing=True)
    assert keys.press(glfw.KEY_F1, first=True, typing=True) and done[-1] == "overlay"
    assert not keys.press(glfw.KEY_Q, first=True)
