"""The overlay's attention bars show the parts memory adds: surprise at the end of the bottom-up
part, and a ghost past the bar for the pull familiarity took away (screenshots, real EGL)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.render.common import RenderUnavailable

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"
SIZE = (960, 540)


def pink(img: np.ndarray) -> np.ndarray:
    """Pixels of the surprise part's colour."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 200) & (g < 110) & (b > 110) & (b < 190)


def ghost(img: np.ndarray) -> np.ndarray:
    """Pixels of the familiarity ghost: a light neutral grey over the dark panel."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (abs(r - g) < 12) & (abs(r - b) < 22) & (r >= 95) & (r <= 150)


def test_bars_show_surprise_and_what_familiarity_took() -> None:
    """Just after the green apple is struck back its bar ends in the surprise colour; the same
    tick drawn with every item familiar shows the ghost; drawn without either, neither shows."""
    from app.window.screenshot import play_to, render_frame

    runtime, snapshots = play_to(SCENARIOS / "surprise_struck_back.toml", 2.24)
    try:
        snapshot = runtime.snapshot
        att = snapshot.thought.attention
        green = [i for i in range(len(att.names)) if att.key(i) == ("visual", "greenapple", "")]
        assert green and att.column("surprise")[green[0]] > 0.1  # the strike surprises

        def draw(familiarity: np.ndarray, surprise: np.ndarray) -> np.ndarray:
            runtime.snapshot = replace(snapshot, thought=replace(snapshot.thought, attention=replace(
                att, familiarity=familiarity, surprise=surprise)))
            image = render_frame(runtime, snapshots, SIZE, overlay=True)
            return image[: int(0.32 * SIZE[1]), : int(0.375 * SIZE[0])]  # the attention panel

        n = len(att.names)
        try:
            plain = draw(np.zeros(n), np.zeros(n))
            surprised = draw(np.zeros(n), att.column("surprise"))
            familiar = draw(np.full(n, 0.8), np.zeros(n))
        except RenderUnavailable as exc:
            pytest.skip(f"no OpenGL 3.3 offscreen context: {exc}")
    finally:
        runtime.close()
    assert panel_like(plain).mean() > 0.3
    assert pink(surprised).sum() > pink(plain).sum() + 60      # the struck apple's bar ends in surprise
    assert ghost(familiar).sum() > ghost(plain).sum() + 400    # familiar things show what they lost
    assert ghost(surprised).sum() < ghost(plain).sum() + 60    # no ghost where nothing is familiar


def panel_like(img: np.ndarray) -> np.ndarray:
    """Pixels of the overlay's dark blue-grey panels (as in test_window)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r < 70) & (g < 80) & (b < 110) & (b >= r)
