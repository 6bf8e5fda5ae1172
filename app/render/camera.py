"""Cameras: the fixed exhibit view from the player's side and an orbit view for the operator.

Matrices are numpy float32 (4, 4) in the usual column-vector convention (clip = P @ V @ p);
the renderer transposes them when it hands them to OpenGL.  World frame: metres, +x towards
the player, +y the creature's left, +z up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

EXHIBIT_EYE = (1.35, 0.0, 0.05)
EXHIBIT_TARGET = (0.1, 0.0, -0.2)
EXHIBIT_FOV_DEG = 40.0


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """View matrix (4, 4) float32 of a camera at `eye` looking at `target` with `up` roughly up."""
    e, t, u = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = t - e
    f /= np.linalg.norm(f)
    s = np.cross(f, u)
    if np.linalg.norm(s) < 1e-9:  # looking straight along `up`: pick any side vector
        s = np.cross(f, np.array([1.0, 0.0, 0.0]))
    s /= np.linalg.norm(s)
    v = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, v, -f
    m[:3, 3] = -m[:3, :3] @ e
    return m.astype(np.float32)


def perspective(fovy_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (4, 4) float32 with vertical field of view `fovy_deg`."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


def orthographic(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    """OpenGL orthographic projection (4, 4) float32 (used for the light's shadow map)."""
    m = np.eye(4)
    m[0, 0], m[1, 1], m[2, 2] = 2 / (right - left), 2 / (top - bottom), -2 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m.astype(np.float32)


@dataclass(frozen=True)
class Camera:
    """A view: view and projection matrices (4, 4) float32 and the eye position (3,)."""

    view: np.ndarray
    projection: np.ndarray
    eye: np.ndarray

    @classmethod
    def looking(cls, eye: Sequence[float], target: Sequence[float], aspect: float,
                fovy_deg: float = EXHIBIT_FOV_DEG, near: float = 0.05, far: float = 20.0) -> Camera:
        """A perspective camera at `eye` looking at `target`."""
        return cls(look_at(eye, target), perspective(fovy_deg, aspect, near, far),
                   np.asarray(eye, dtype=np.float32))

    @property
    def view_projection(self) -> np.ndarray:
        """P @ V, (4, 4) float32."""
        return (self.projection @ self.view).astype(np.float32)

    def project(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Pixel coordinates (N, 2) (column, row from the top) of world points (N, 3) in an image of
        `size` (width, height); points behind the camera come out as NaN."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        clip = np.hstack([p, np.ones((len(p), 1))]) @ self.view_projection.T.astype(np.float64)
        w = clip[:, 3:4]
        ndc = np.where(w > 1e-9, clip[:, :2] / np.where(w > 1e-9, w, 1.0), np.nan)
        width, height = size
        return np.stack([(ndc[:, 0] + 1) / 2 * width, (1 - ndc[:, 1]) / 2 * height], axis=1)

    def ray(self, pixel: tuple[float, float], size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """World ray (origin (3,), unit direction (3,)) through a pixel (column, row from the top),
        e.g. to place the player's hand where the mouse points."""
        width, height = size
        ndc = np.array([2 * pixel[0] / width - 1, 1 - 2 * pixel[1] / height, 1.0, 1.0])
        inv = np.linalg.inv(self.view_projection.astype(np.float64))
        far = inv @ ndc
        far = far[:3] / far[3]
        origin = self.eye.astype(np.float64)
        d = far - origin
        return origin, d / np.linalg.norm(d)


def exhibit_camera(aspect: float) -> Camera:
    """The fixed exhibit view: from the player's side across the table, at the creature's eye height."""
    return Camera.looking(EXHIBIT_EYE, EXHIBIT_TARGET, aspect)


@dataclass
class OrbitCamera:
    """An operator's camera circling `target`: yaw about +z from +x, pitch up from the horizon (degrees)."""

    yaw: float = 0.0
    pitch: float = 10.0
    distance: float = 1.6
    target: tuple[float, float, float] = (0.15, 0.0, -0.25)
    fovy_deg: float = EXHIBIT_FOV_DEG

    def eye(self) -> np.ndarray:
        """Camera position (3,) float64."""
        yaw, pitch = math.radians(self.yaw), math.radians(self.pitch)
        offset = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
        return np.asarray(self.target, dtype=np.float64) + self.distance * offset

    def camera(self, aspect: float) -> Camera:
        """The current view as a Camera."""
        return Camera.looking(self.eye(), self.target, aspect, self.fovy_deg)

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn around the target by degrees; pitch stays within (-89, 89)."""
        self.yaw = (self.yaw + d_yaw) % 360.0
        self.pitch = float(np.clip(self.pitch + d_pitch, -89.0, 89.0))
