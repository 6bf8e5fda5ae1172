"""The mouse as the player's hand: a Driver that moves the pointer target once per tick.

The window feeds mouse positions and wheel notches in; the hand moves on the plane through
the hand that faces the camera (so it stays under the cursor whatever the view), or with
Shift on the horizontal plane through it, and the wheel moves it along the camera's view
direction.  The target is kept in a box around the table so that a wild flick cannot throw
the hand out of reach of the creature.

The left button grasps: `grab` and `release` are requests that `before_tick` applies where
the world is (the physics process, or this one with InlineSim).  A grab takes the nearest
apple within the grasp gap once the hand is at its target (ARRIVED), trying for up to
GRAB_WINDOW_S, so that a touch that has just moved the target grasps where the hand gets
to, not what it passes on the way; nothing in reach is no error.  A release lets go, the
apple keeping the hand's velocity: a throw when moving, a placing when still.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.render.camera import Camera
from app.world.scene import GrabError, World

#: Reach box of the hand (world frame, metres): over the table, in front of the creature.
BOX_LOW = np.array([0.05, -0.6, -0.28])
BOX_HIGH = np.array([1.0, 0.6, 0.35])
#: Metres per wheel notch.
WHEEL_STEP = 0.02
#: Seconds a grab request keeps looking for an apple in reach (the hand crosses the table in about 0.3 s).
GRAB_WINDOW_S = 0.5
#: Metres from its target within which the hand counts as there (it trails a fast input by ~1 cm).
ARRIVED = 0.03


class MouseDriver:
    """Holds where the mouse wants the hand and hands it to the world every control tick."""

    def __init__(self, start: Sequence[float]) -> None:
        self.target = np.clip(np.asarray(start, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent: np.ndarray | None = None
        self.device = "mouse"
        self._grab_left: float | None = None  # seconds a pending grab still tries; None: no grab asked
        self._release = False

    def hold(self, position: Sequence[float]) -> None:
        """Take over the hand where it is (after a device let go of it): no jump, no fling, and no
        grasp asked for while the device drove (a release still applies: the button is up)."""
        self.target = np.clip(np.asarray(position, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent = self.target.copy()
        self._grab_left = None

    def point(self, camera: Camera, pixel: tuple[float, float], size: tuple[int, int],
              horizontal: bool = False) -> None:
        """Put the hand where the ray through `pixel` meets the camera-facing plane through it, or
        with `horizontal` (Shift) the level plane through it, so that it keeps its height."""
        origin, direction = camera.ray(pixel, size)
        forward = -camera.view[2, :3].astype(float)  # the camera looks along -z of its view frame
        if horizontal:
            forward = np.array([0.0, 0.0, 1.0 if direction[2] >= 0.0 else -1.0])
        denom = float(direction @ forward)
        if denom < 1e-6:
            return
        depth = float((self.target - origin) @ forward)
        if depth <= 0.0:  # the plane is behind the viewer (Shift, with the hand above the camera)
            return
        hit = origin + direction * (depth / denom)
        self.target = np.clip(hit, BOX_LOW, BOX_HIGH)

    def push(self, camera: Camera, notches: float) -> None:
        """Move the hand along the view direction: wheel up (positive) moves it away from the viewer."""
        forward = -camera.view[2, :3].astype(float)
        self.target = np.clip(self.target + forward * WHEEL_STEP * notches, BOX_LOW, BOX_HIGH)

    def grab(self) -> None:
        """Ask to grasp the nearest apple in reach (the left button went down)."""
        self._grab_left = GRAB_WINDOW_S
        self._release = False

    def release(self) -> None:
        """Ask to let go (the left button came up); a grab still pending is dropped."""
        self._grab_left = None
        self._release = True

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Send the target and how fast it moved since the last tick, then apply a pending grab or
        release; no config changes."""
        dt = world.config.physics.control_dt
        velocity = np.zeros(3) if self._sent is None else (self.target - self._sent) / dt
        world.set_pointer_target(self.target, velocity)
        self._sent = self.target.copy()
        if self._release:
            self._release = False
            world.release()
        if self._grab_left is not None:
            hand = np.asarray(world.physics.getBasePositionAndOrientation(world.pointer.body_id)[0])
            there = float(np.linalg.norm(hand - self.target)) <= ARRIVED
            if there and world.held is None and (name := nearest_apple(world)) is not None:
                try:
                    world.grab(name)
                except GrabError:  # out of reach after all: try again next tick
                    pass
            self._grab_left -= dt
            if world.held is not None or self._grab_left <= 0.0:
                self._grab_left = None
        return {}


def nearest_apple(world: World) -> str | None:
    """The name of the apple (any spawned object: not the hand, not the table) nearest the hand
    and within its grasp gap, or None."""
    kinds = world.config.scene.kinds
    gaps = [(world.gap(name), name) for name in world.object_names if world.thing(name).label in kinds]
    gaps = [g for g in gaps if g[0] <= world.config.pointer.grab_gap]
    return min(gaps)[1] if gaps else None
