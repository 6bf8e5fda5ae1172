"""The mouse as the player's hand: a Driver that moves the pointer target once per tick.

The window feeds mouse positions and wheel notches in; the hand moves on the plane through
the hand that faces the camera (so it stays under the cursor whatever the view), and the
wheel moves it along the camera's view direction.  The target is kept in a box around the
table so that a wild flick cannot throw the hand out of reach of the creature.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.render.camera import Camera
from app.world.scene import World

#: Reach box of the hand (world frame, metres): over the table, in front of the creature.
BOX_LOW = np.array([0.05, -0.6, -0.28])
BOX_HIGH = np.array([1.0, 0.6, 0.35])
#: Metres per wheel notch.
WHEEL_STEP = 0.02


class MouseDriver:
    """Holds where the mouse wants the hand and hands it to the world every control tick."""

    def __init__(self, start: Sequence[float]) -> None:
        self.target = np.clip(np.asarray(start, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent: np.ndarray | None = None
        self.device = "mouse"

    def hold(self, position: Sequence[float]) -> None:
        """Take over the hand where it is (after a device let go of it): no jump, no fling."""
        self.target = np.clip(np.asarray(position, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent = self.target.copy()

    def point(self, camera: Camera, pixel: tuple[float, float], size: tuple[int, int]) -> None:
        """Put the hand where the ray through `pixel` meets the camera-facing plane through it."""
        origin, direction = camera.ray(pixel, size)
        forward = -camera.view[2, :3].astype(float)  # the camera looks along -z of its view frame
        denom = float(direction @ forward)
        if denom < 1e-6:
            return
        depth = float((self.target - origin) @ forward)
        hit = origin + direction * (depth / denom)
        self.target = np.clip(hit, BOX_LOW, BOX_HIGH)

    def push(self, camera: Camera, notches: float) -> None:
        """Move the hand along the view direction: wheel up (positive) moves it away from the viewer."""
        forward = -camera.view[2, :3].astype(float)
        self.target = np.clip(self.target + forward * WHEEL_STEP * notches, BOX_LOW, BOX_HIGH)

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Send the target and how fast it moved since the last tick; no config changes."""
        dt = world.config.physics.control_dt
        velocity = np.zeros(3) if self._sent is None else (self.target - self._sent) / dt
        world.set_pointer_target(self.target, velocity)
        self._sent = self.target.copy()
        return {}
