"""A first-time visitor at the real `vcreature run` window (Xvfb, xdotool), judged on its frames:
presses where an apple is seen lift it, whichever side the hand comes from; a flick throws it
across the table; R brings the apples back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.config import load_config
from app.render.camera import exhibit_camera
from app.render.offscreen import png_notes, read_png
from app.window.app import SIM_TIME_NOTE
from tests.test_window import ROOT, wait_for_file, wait_for_window, xdo

SIZE = (960, 540)
#: Where the cursor waits before each attempt, relative to the apple as seen (px): from the
#: image's left, right, above, below (nearer the viewer) and above-left.
SIDES = ((-170, 0), (170, 0), (0, -130), (0, 110), (-120, -100))
#: Simulated seconds over which frames must agree for an apple to count as at rest.
SETTLE_S = 1.5
#: Wall seconds any one wait may take at most: only a window that has stopped simulating (hung)
#: reaches it; a loaded machine's slow frames are waited for in simulated time.
WALL_GUARD_S = 300.0


def apple_mask(img: np.ndarray, label: str) -> np.ndarray:
    """Pixels of the red or the green apple (lit or in shade) in an RGB frame."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    if label == "redapple":
        return (r > 110) & (r - g > 70) & (r - b > 70) & (g < 90)
    return (g > 100) & (g - r > 25) & (g - b > 50)


def seen_at(img: np.ndarray, label: str) -> tuple[float, float] | None:
    """Centre (x, y) of the apple as seen, or None when it is not in view (fewer than 80 pixels)."""
    ys, xs = np.nonzero(apple_mask(img, label))
    if len(xs) < 80:
        return None
    return float(np.median(xs)), float(np.median(ys))


def on_table(pixel: tuple[float, float]) -> np.ndarray:
    """The world point (3,) of an apple resting on the table seen at `pixel`: its centre's height."""
    config = load_config()
    origin, d = exhibit_camera(SIZE[0] / SIZE[1]).ray(pixel, SIZE)
    z = config.scene.table_top + config.scene.kinds["redapple"].radius
    return origin + d * (z - origin[2]) / d[2]


def start_pixel(label: str) -> tuple[float, float]:
    """Where the apple of `label` is seen in the scene as the config sets it up."""
    config = load_config()
    at = next(o.position for o in config.scene.objects if o.label == label)
    x, y = exhibit_camera(SIZE[0] / SIZE[1]).project(np.asarray(at)[None], SIZE)[0]
    return float(x), float(y)


class Visitor:
    """Drives the window with xdotool and looks at it through F12 screenshots."""

    def __init__(self, display: str, window: str, shots: Path) -> None:
        self.display, self.window, self.shots, self.count = display, window, shots, 0

    def move(self, x: float, y: float) -> None:
        xdo(self.display, "mousemove", "--window", self.window, str(int(x)), str(int(y)))

    def glide(self, start: tuple[float, float], end: tuple[float, float], steps: int, pause: float) -> None:
        """Move the cursor from start to end in equal steps, `pause` seconds apart."""
        for k in range(1, steps + 1):
            self.move(start[0] + (end[0] - start[0]) * k / steps, start[1] + (end[1] - start[1]) * k / steps)
            time.sleep(pause)

    def swing(self, start: tuple[float, float], end: tuple[float, float], steps: int, pause: float) -> None:
        """A flick from start to end in equal steps `pause` seconds apart, the button let go with
        the last: one xdotool run, so that the X server gets (and times) the moves as paced, not
        as fast as a loaded machine starts a process per move."""
        chain: list[str] = []
        for k in range(1, steps + 1):
            x, y = start[0] + (end[0] - start[0]) * k / steps, start[1] + (end[1] - start[1]) * k / steps
            chain += ["mousemove", "--window", self.window, str(int(x)), str(int(y))]
            chain += ["sleep", str(pause)] if k < steps else []
        xdo(self.display, *chain, "mouseup", "1")

    def button(self, down: bool) -> None:
        """The left button, as the X server's own input (XTEST) at the cursor: `--window` would send
        a synthetic event instead, which is not what a visitor's mouse makes."""
        xdo(self.display, "mousedown" if down else "mouseup", "1")

    def key(self, name: str) -> None:
        xdo(self.display, "key", "--window", self.window, name)

    def look(self) -> tuple[np.ndarray, float]:
        """The frame now (F12) and the simulated time it shows (s, from the PNG's note)."""
        self.key("F12")
        self.count += 1
        path = wait_for_file(self.shots, self.count, timeout=60.0)[-1]  # a loaded machine draws slowly
        for _ in range(50):  # the window may still be writing it
            try:
                return read_png(path), float(png_notes(path)[SIM_TIME_NOTE])
            except (zlib.error, ValueError, OSError, KeyError):
                time.sleep(0.1)
        return read_png(path), float(png_notes(path)[SIM_TIME_NOTE])

    def settled(self, label: str, within: float = 30.0) -> tuple[float, float] | None:
        """Where the apple is seen once the frames over the last SETTLE_S simulated seconds (at
        least three) agree: it has stopped rolling or falling; after `within` simulated seconds,
        where it is seen then.  Simulated time, not the wall clock: a loaded machine runs the
        simulation at a fifth of real time or less, and draws a frame a second or two apart."""
        seen: list[tuple[float, tuple[float, float] | None]] = []
        guard = time.monotonic() + WALL_GUARD_S
        while time.monotonic() < guard:
            img, t = self.look()
            seen.append((t, seen_at(img, label)))
            before = [s for s, _ in seen if s <= t - SETTLE_S]
            if before:
                recent = [at for s, at in seen if s >= before[-1]]
                if len(recent) >= 3 and all(at is None for at in recent):
                    return None
                if len(recent) >= 3 and all(at is not None for at in recent) and \
                        max(np.hypot(a[0] - recent[-1][0], a[1] - recent[-1][1]) for a in recent) < 4.0:
                    return recent[-1]
            if t - seen[0][0] > within:
                return seen[-1][1]
            time.sleep(0.2)
        raise AssertionError(f"the window showed {seen[-1][0] - seen[0][0]:.1f} simulated s in {WALL_GUARD_S} s")

    def until_seen(self, label: str, test: Callable[[tuple[float, float]], bool],
                   within: float = 4.0) -> bool:
        """Whether a frame within `within` simulated seconds shows the apple where `test` says."""
        first: float | None = None
        guard = time.monotonic() + WALL_GUARD_S
        while time.monotonic() < guard:
            img, t = self.look()
            at = seen_at(img, label)
            if at is not None and test(at):
                return True
            first = t if first is None else first
            if t - first > within:
                return False
            time.sleep(0.2)
        raise AssertionError(f"the window showed too little simulated time in {WALL_GUARD_S} s")


def attempt(visitor: Visitor, label: str, side: tuple[int, int]) -> bool:
    """Wait with the cursor off to one side, go to the apple as seen and press there, lift; True
    when a frame shows the apple well above where it was.  Then it is put back down where it was
    taken and let go once a frame shows it there (a placing, not a throw: the hand has stopped),
    so the next attempt finds it on the table."""
    at = visitor.settled(label)
    assert at is not None, f"the {label} is not in view"
    start = (at[0] + side[0], at[1] + side[1])
    visitor.move(*start)
    time.sleep(0.5)
    visitor.glide(start, at, 4, 0.05)
    visitor.button(True)
    up = (at[0], at[1] - 90)
    visitor.glide(at, up, 6, 0.05)
    lifted = visitor.until_seen(label, lambda now: now[1] < at[1] - 40)
    if lifted:
        visitor.glide(up, (at[0], at[1] - 8), 6, 0.05)
        visitor.until_seen(label, lambda now: now[1] > at[1] - 25)  # down on the table again
    visitor.button(False)
    return lifted


#: The throw's swing: 150 px to the left (about 18 cm across the table) in 6 moves 15 ms apart,
#: let go with the last: a quick flick (the X server's times make it 1.1-1.7 m/s on a loaded
#: machine), out over the free table towards its left end.
SWING_PX, SWING_MOVES, SWING_PAUSE_S = 150, 6, 0.015


def throw(visitor: Visitor, proc: subprocess.Popen, freeze: bool) -> tuple[np.ndarray, tuple[float, float],
                                                                         tuple[float, float] | None]:
    """Take the green apple, lift it 100 px (about 12 cm), carry it right over the red apple and
    swing it back to the left, letting go past the red apple while moving: it flies on over the
    table's middle and rolls towards the left end (from the table's left half it bounced back off
    the rim 16 cm from where it was let go); with `freeze` the window is
    stopped through the swing and the release.  Returns where it was grasped (world (3,)), where
    the carried apple was seen before the swing, and where it came to rest (None: off the table)."""
    at = visitor.settled("greenapple")
    assert at is not None, "the green apple is not in view"
    grasped = on_table(at)
    visitor.glide((at[0] - 150, at[1]), at, 4, 0.05)
    visitor.button(True)
    visitor.glide(at, (at[0], at[1] - 100), 5, 0.05)
    assert visitor.until_seen("greenapple", lambda now: now[1] < at[1] - 50), "the green apple was not taken"
    middle = (at[0] + 330, at[1] - 100)  # over the table's right half, beyond the red apple
    visitor.glide((at[0], at[1] - 100), middle, 8, 0.05)
    carried = visitor.settled("greenapple")
    assert carried is not None, "the carried apple is not in view"
    if freeze:
        proc.send_signal(signal.SIGSTOP)
    try:
        visitor.swing(middle, (middle[0] - SWING_PX, middle[1]), SWING_MOVES, SWING_PAUSE_S)
    finally:
        if freeze:
            time.sleep(0.3)
            proc.send_signal(signal.SIGCONT)
    time.sleep(0.5)
    return grasped, carried, visitor.settled("greenapple")


#: The visitor's hand on its own: the creature looks at it, but reaches for nothing and takes no
#: apple (its reaches, grasps, meals and tugs of war have tests of their own).  Otherwise it may
#: eat the red apple before the visitor's first press (an eaten apple is gone for
#: `restock.after`, 20 s), and its paws roll the apples about between presses, one of them into
#: the table's corner at the edge of the view.
PROFILE = """[hands]
grasp = false

[mind]
t_touch = 1000.0
"""


def test_a_visitor_lifts_each_apple_throws_one_and_resets(xvfb: str, tmp_path: Path) -> None:  # noqa: F811
    """Five presses on each apple from five sides lift it at least four times; a quick swing
    throws the green apple over 25 cm from where the swing began and 20 cm beyond where it was
    let go, also with the window frozen through the swing; R puts both apples back where the
    scene started them."""
    shots = tmp_path / "shots"
    env = {**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(ROOT), "VCREATURE_SCREENSHOT_DIR": str(shots)}
    profile = tmp_path / "visitor.toml"
    profile.write_text(PROFILE, encoding="utf-8")
    # Output to files: a pipe nobody reads fills up with a line per screenshot and stops the window.
    out, err_file = (tmp_path / "stdout.txt").open("w"), (tmp_path / "stderr.txt").open("w")
    proc = subprocess.Popen([sys.executable, "-m", "app", "run", "--size", f"{SIZE[0]}x{SIZE[1]}", "--profile",
                             str(profile)], stdout=out, stderr=err_file, text=True, env=env, cwd=ROOT)
    try:
        visitor = Visitor(xvfb, wait_for_window(xvfb, "vcreature", proc, timeout=120.0), shots)
        homes = {label: visitor.settled(label) for label in ("redapple", "greenapple")}
        lifts = {label: [attempt(visitor, label, side) for side in SIDES] for label in homes}
        # Two throws of the green apple, the same swing each time: once as the window draws, once
        # with the window frozen (SIGSTOP) until the swing and the release are over, so that it
        # gets them in one poll (a slow frame) while the physics runs on; R between them.
        throws = [throw(visitor, proc, False)]
        visitor.key("r")
        home = start_pixel("greenapple")
        assert visitor.until_seen("greenapple", lambda now: np.hypot(*np.subtract(now, home)) < 8, within=10.0)
        throws.append(throw(visitor, proc, True))
        # R: both apples glide home.
        visitor.key("r")
        starts = {label: start_pixel(label) for label in homes}
        back = {label: visitor.until_seen(label, lambda now, h=home: np.hypot(*np.subtract(now, h)) < 8, within=10.0)
                for label, home in starts.items()}
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        out.close()
        err_file.close()
    err = (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 0 and "Traceback" not in err, err
    for label, results in lifts.items():
        assert sum(results) >= 4, f"{label} lifted in {sum(results)} of 5 presses: {results}"
    camera = exhibit_camera(SIZE[0] / SIZE[1])
    forward = -camera.view[2, :3].astype(float)

    def carried_plane(pixel: tuple[float, float], grasped: np.ndarray) -> np.ndarray:
        """Where `pixel` shows a point of the camera-facing plane the apple was carried in
        (through where it was grasped)."""
        origin, d = camera.ray(pixel, SIZE)
        return origin + d * float((grasped - origin) @ forward) / float(d @ forward)

    for frozen, (grasped, carried, landed) in zip((False, True), throws, strict=True):
        how = "with the window frozen" if frozen else "as the window drew"
        assert landed is not None, f"the apple thrown {how} left the table"
        travel = float(np.linalg.norm((on_table(landed) - carried_plane(carried, grasped))[:2]))
        assert travel >= 0.25, f"the throw {how} took the apple {travel:.2f} m from where the swing began"
        let_go = carried_plane((carried[0] - SWING_PX, carried[1]), grasped)
        beyond = float(np.linalg.norm((on_table(landed) - let_go)[:2]))
        assert beyond >= 0.20, f"the throw {how} landed the apple {beyond:.2f} m from where it was let go"
    assert all(back.values()), f"R did not bring the apples home: {back}"
