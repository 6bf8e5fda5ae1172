"""The real `vcreature kiosk --windowed` under Xvfb: the quit keys and the window manager's close
request do nothing; the operator chord, the PIN and Quit end it with exit code 0."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import time
from pathlib import Path

from app.kiosk.pin import MIN_ITERATIONS, hash_pin
from tests.test_window import ROOT, wait_for_window, xdo

PIN = "2468"


def send_wm_delete(display: str, window: int) -> None:
    """Send the window the WM_DELETE_WINDOW client message a window manager sends for its close button."""
    x11 = ctypes.CDLL("libX11.so.6")
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XInternAtom.restype = ctypes.c_ulong
    x11.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    x11.XSendEvent.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_long, ctypes.c_void_p]
    x11.XFlush.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]

    class ClientMessage(ctypes.Structure):
        _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                    ("display", ctypes.c_void_p), ("window", ctypes.c_ulong), ("message_type", ctypes.c_ulong),
                    ("format", ctypes.c_int), ("data", ctypes.c_long * 5), ("pad", ctypes.c_long * 16)]

    dpy = x11.XOpenDisplay(display.encode())
    assert dpy, f"cannot open {display}"
    try:
        event = ClientMessage()
        event.type = 33  # ClientMessage
        event.window = window
        event.message_type = x11.XInternAtom(dpy, b"WM_PROTOCOLS", 0)
        event.format = 32
        event.data[0] = x11.XInternAtom(dpy, b"WM_DELETE_WINDOW", 0)
        event.data[1] = 0  # CurrentTime
        x11.XSendEvent(dpy, window, 0, 0, ctypes.byref(event))
        x11.XFlush(dpy)
    finally:
        x11.XCloseDisplay(dpy)


def test_kiosk_window_ignores_quit_keys_and_quits_from_the_menu(xvfb: str, tmp_path: Path) -> None:
    """Esc, Alt+F4, Ctrl+Q, Ctrl+W and a close request leave the kiosk running; chord + PIN + Quit exits 0."""
    site = tmp_path / "kiosk.toml"
    site.write_text(f'[operator]\npin_hash = "{hash_pin(PIN, MIN_ITERATIONS)}"\n'
                    f'[counters]\ndb = "{tmp_path / "counters.sqlite3"}"\n'
                    f'[logs]\ndir = "{tmp_path / "logs"}"\n')
    env = {**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(ROOT)}
    env.pop("NOTIFY_SOCKET", None)
    proc = subprocess.Popen([sys.executable, "-m", "app", "kiosk", "--windowed", "--size", "640x360",
                             "--kiosk-config", str(site)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        wid = wait_for_window(xvfb, "vcreature", proc, 20.0)
        time.sleep(1.0)
        for keys in ("Escape", "alt+F4", "ctrl+q", "ctrl+w"):
            xdo(xvfb, "key", "--window", wid, keys)
            time.sleep(0.3)
        send_wm_delete(xvfb, int(wid))
        time.sleep(1.5)
        assert proc.poll() is None, f"the kiosk ended on a quit key or close request: {proc.stderr.read()}"
        xdo(xvfb, "key", "--window", wid, "ctrl+shift+o")
        time.sleep(0.3)
        for digit in PIN:
            xdo(xvfb, "key", "--window", wid, digit)
            time.sleep(0.1)
        xdo(xvfb, "key", "--window", wid, "Return")
        time.sleep(0.5)
        xdo(xvfb, "key", "--window", wid, "7")  # the 7th item: Quit the exhibit
        code = proc.wait(timeout=8)
    finally:
        if proc.poll() is None:
            proc.kill()
        _, err = proc.communicate(timeout=10)
    assert code == 0, err
    assert "Traceback" not in err
    log = (tmp_path / "logs").glob("*.log*")
    text = "".join(p.read_text() for p in log)
    assert "operator quit the exhibit" in text
    assert "quit key" in text
    assert "window close request ignored" in text


def test_operator_menu_and_caption_drawn_on_the_null_backend(tmp_path: Path) -> None:
    """The chord and PIN (as glfw key events) open the menu, which is drawn over the scene; Quit ends the loop."""
    import glfw
    import pytest

    from app.config import load_config
    from app.devices.mouse import MouseDriver
    from app.host.local import LocalKiosk
    from app.kiosk.controller import KioskController
    from app.kiosk.inputs import InputSwitch
    from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
    from app.window.app import Options
    from app.window.backends import Event, WindowUnavailable, open_window
    from app.window.kiosk_app import KioskApp
    from tests.test_window import panel_mask

    kiosk = with_kiosk_overrides(load_kiosk_config(), operator={"pin_hash": hash_pin(PIN, MIN_ITERATIONS)},
                                 attract={"after": 0.0})
    try:
        window = open_window("null", (480, 270))
    except WindowUnavailable as exc:
        pytest.skip(str(exc))
    config = load_config()
    mouse = MouseDriver(config.pointer.start)
    switch = InputSwitch(mouse, config.pointer)
    controller = KioskController(config, kiosk, switch)
    sim = LocalKiosk(controller, switch)
    app = KioskApp(sim, window, Options(max_frames=3))
    try:
        def press(k: int, mods: int = 0) -> None:
            window.inject(Event("key", key=k, action=glfw.PRESS, mods=mods))
            window.inject(Event("key", key=k, action=glfw.RELEASE, mods=mods))

        window.inject(Event("close"))
        press(glfw.KEY_ESCAPE)
        app.run()
        assert not app.quit and app.result is not None and app.result.caption  # idle: the caption shows
        press(glfw.KEY_O, glfw.MOD_CONTROL | glfw.MOD_SHIFT)
        for digit in PIN:
            press(glfw.KEY_0 + int(digit))
        press(glfw.KEY_ENTER)
        app.run()
        assert app.result.menu is not None and app.result.menu.state == "menu"
        image = window.read_pixels()
        assert panel_mask(image[100:170, 160:320]).mean() > 0.3  # the menu panel, centred
        press(glfw.KEY_7)
        app.options.max_frames = 50
        app.run()
        assert app.quit and window.should_close()
    finally:
        app.close()
        sim.close()
        controller.close()


def test_operator_switches_to_a_device_and_back_in_the_physics_process(tmp_path: Path) -> None:
    """In the kiosk's physics process: the menu's "Next input device" starts the simulated device,
    which then moves the hand and hides the cursor; the next choice gives the hand back to the
    mouse, cursor shown.  Counters and logs are written by the physics process."""
    import glfw
    import pytest

    from app.host.remote_kiosk import RemoteKiosk
    from app.kiosk.kiosk_config import load_kiosk_config, with_kiosk_overrides
    from app.kiosk.notify import NullNotifier
    from app.window.app import Options
    from app.window.backends import Event, WindowUnavailable, open_window
    from app.window.kiosk_app import KioskApp

    kiosk = with_kiosk_overrides(load_kiosk_config(), operator={"pin_hash": hash_pin(PIN, MIN_ITERATIONS)},
                                 input={"devices": ("mouse", "simulated")},
                                 counters={"db": str(tmp_path / "counters.sqlite3")},
                                 logs={"dir": str(tmp_path / "logs")})
    try:
        window = open_window("null", (480, 270))
    except WindowUnavailable as exc:
        pytest.skip(str(exc))
    sim = RemoteKiosk(kiosk, None, ["default"], ["mouse", "simulated"], "mouse", NullNotifier())
    app = KioskApp(sim, window, Options(max_seconds=1.0))

    def press(k: int, mods: int = 0) -> None:
        window.inject(Event("key", key=k, action=glfw.PRESS, mods=mods))

    def run_until(done, seconds: float = 15.0) -> None:
        deadline = time.monotonic() + seconds
        while not done() and time.monotonic() < deadline:
            app.options.max_seconds = 0.3
            app.run()

    try:
        run_until(lambda: False, 1.0)
        assert app._cursor_shown is True and sim.input_status == "mouse"
        hand_before = sim.snapshot.state.pointer_target.copy()
        press(glfw.KEY_O, glfw.MOD_CONTROL | glfw.MOD_SHIFT)
        for digit in PIN:
            press(glfw.KEY_0 + int(digit))
        press(glfw.KEY_ENTER)
        press(glfw.KEY_4)  # Next input device
        run_until(lambda: sim.using_device)
        assert sim.device_name == "simulated" and sim.input_status.startswith("simulated")
        assert app._cursor_shown is False, "the cursor shows while a device moves the hand"
        run_until(lambda: False, 1.5)
        moved = float(((sim.snapshot.state.pointer_target - hand_before) ** 2).sum() ** 0.5)
        assert moved > 0.02, "the simulated device did not move the hand"
        assert "input device: simulated" in app.result.menu.message
        press(glfw.KEY_4)  # and back to the mouse
        run_until(lambda: not sim.using_device and sim.device_name == "mouse")
        assert app._cursor_shown is True and sim.input_status == "mouse"
    finally:
        app.close()
        sim.close()
    text = "".join(p.read_text() for p in (tmp_path / "logs").glob("*.log*"))
    assert "input device now simulated" in text and "kiosk stopped" in text
