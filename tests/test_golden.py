"""Golden images: a few exhibit frames rendered headless must still look as they did.

Each frame is played headless to its time and drawn through EGL by the same code as
`vcreature screenshot`, then compared with tests/golden/NAME.png within a tolerance (a
different driver or GPU antialiases edges differently; a moved creature, apple or panel
fails).  On a failure the actual image is written next to the golden as NAME.actual.png.
Regenerate after an intended change with:  VCREATURE_REGEN_GOLDEN=1 make test
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from app.render.common import RenderUnavailable
from app.render.offscreen import read_png, write_png

GOLDEN = Path(__file__).resolve().parent / "golden"
SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"
REGEN = os.environ.get("VCREATURE_REGEN_GOLDEN") == "1"
SIZE = (320, 180)

#: name: (scenario file or None for nobody at the exhibit, time, overlay, aids, render size)
CASES = {
    "rest": (None, 0.0, False, False, SIZE),
    "gaze_left_apple": ("look_at_still_apple.toml", 2.0, False, True, SIZE),
    "overlay": ("look_at_still_apple.toml", 2.0, True, False, (640, 360)),
}


def frame(name: str) -> np.ndarray:
    """The case's frame at SIZE, (180, 320, 3) uint8 (the overlay case is drawn at 640x360 and halved,
    so that its text stays legible and the golden stays small)."""
    from app.window.app import aids_for
    from app.window.screenshot import play_to, render_frame

    scenario, at, overlay, aids, size = CASES[name]
    runtime, snapshots = play_to(SCENARIOS / scenario if scenario else None, at)
    try:
        image = render_frame(runtime, snapshots, size, overlay, aids_for(runtime.snapshot) if aids else None)
    except RenderUnavailable as exc:
        pytest.skip(f"no OpenGL 3.3 offscreen context: {exc}")
    finally:
        runtime.close()
    if size != SIZE:
        h, w = image.shape[:2]
        image = image.reshape(h // 2, 2, w // 2, 2, 3).mean(axis=(1, 3)).round().astype(np.uint8)
    return image


def compare(actual: np.ndarray, golden: np.ndarray) -> tuple[float, float]:
    """(mean absolute difference in levels, share of pixels off by more than 48 levels in any channel)."""
    diff = np.abs(actual.astype(int) - golden.astype(int))
    return float(diff.mean()), float((diff.max(axis=2) > 48).mean())


@pytest.mark.parametrize("name", list(CASES))
def test_frame_matches_golden(name: str) -> None:
    """The frame is within tolerance of its golden image."""
    actual = frame(name)
    path = GOLDEN / f"{name}.png"
    if REGEN:
        write_png(path, actual)
        return
    assert path.exists(), (f"no golden image {path}; create it with: VCREATURE_REGEN_GOLDEN=1 "
                           f"python -m pytest tests/test_golden.py")
    golden = read_png(path)
    mean, share = compare(actual, golden) if golden.shape == actual.shape else (255.0, 1.0)
    if mean > 4.0 or share > 0.03:
        out = write_png(GOLDEN / f"{name}.actual.png", actual)
        pytest.fail(f"{name}: frame differs from {path} (mean {mean:.2f} levels, {100 * share:.1f}% of pixels "
                    f"far off; allowed 4.0 and 3%). Actual image: {out}. If the change is intended, "
                    f"regenerate with: VCREATURE_REGEN_GOLDEN=1 make test")


def test_golden_images_stay_small() -> None:
    """Golden images are 320x180 and small on disk, so the repository stays light."""
    for name in CASES:
        path = GOLDEN / f"{name}.png"
        if path.exists():
            assert read_png(path).shape == (SIZE[1], SIZE[0], 3)
            assert path.stat().st_size < 120_000, path


def test_screenshot_shows_the_lids_closed_during_a_blink() -> None:
    """`vcreature screenshot`'s frame follows the motion report's eyelid: the eyes show white, iris
    and pupil with the lids open and only skin with them closed."""
    import dataclasses

    from app.render.camera import exhibit_camera
    from app.runtime import Snapshot
    from app.window.screenshot import play_to, render_frame

    size = (640, 360)
    runtime, snapshots = play_to(None, 0.0)
    try:
        snap = runtime.snapshot
        cam = exhibit_camera(size[0] / size[1])
        eyes = [snap.state.frame_pos[runtime.world.creature.part_link[n] + 1] for n in ("eye_left", "eye_right")]
        centres = np.round(cam.project(np.asarray(eyes), size)).astype(int)
        shares = {}
        for lid in (0.0, 1.0):
            motion = dataclasses.replace(snap.thought.motion, eyelid=lid)
            runtime.snapshot = Snapshot(snap.state, dataclasses.replace(snap.thought, motion=motion))
            try:
                image = render_frame(runtime, snapshots, size)
            except RenderUnavailable as exc:
                pytest.skip(f"no OpenGL 3.3 offscreen context: {exc}")
            share = []
            for col, row in centres:
                box = image[row - 6:row + 7, col - 6:col + 7].astype(int)
                eye = (box.min(axis=2) > 200) | (box.max(axis=2) < 50) | (box[..., 2] > box[..., 0] + 30)
                share.append(float(eye.mean()))
            shares[lid] = share
    finally:
        runtime.close()
    assert min(shares[0.0]) > 0.4, shares
    assert max(shares[1.0]) < 0.03, shares
