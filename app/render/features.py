"""Meshes of the creature's moving features and its chair: fingers, eyelids, brows, the seat.

Fingers are built in the hand's link frame (at the wrist, +x along the hand, palm facing
-z) for a grip from -1 (stretched open: a hand held out) through 0 (open, relaxed curl) to 1
(a fist); lids are unit spherical shells
about the eye's centre whose edge the renderer tilts; a brow is a soft bar.  All are small
meshes from `app.render.meshes`, cached by the renderer.
"""

from __future__ import annotations

import functools

import numpy as np

from app.render import meshes

#: Fingers from the thumb side: (offset across the palm in units of its half width, length in m).
FINGERS = ((-0.74, 0.040), (-0.25, 0.046), (0.25, 0.044), (0.74, 0.035))
FINGER_RADIUS = 0.0102
#: Where the fingers leave the palm (m ahead of the wrist) and the palm's half width (m).
KNUCKLE_X, PALM_HALF_WIDTH = 0.066, 0.036
#: Share of each finger's length per phalanx, and the curl (rad) of each joint when open and closed.
PHALANX = (0.42, 0.32, 0.26)
CURL_OPEN = np.radians((12.0, 14.0, 10.0))
CURL_CLOSED = np.radians((80.0, 88.0, 62.0))
#: Stretched open (grip -1): the fingers straight, bent a little back at the knuckle.
CURL_STRETCHED = np.radians((-6.0, 2.0, 2.0))
#: Grip levels the finger meshes are cached at (a grasp is drawn within 1/16 of its value).
GRIP_LEVELS = 16
LASH = (0.30, 0.16, 0.10)
WOOD = (0.60, 0.40, 0.24)
CUSHION = (0.36, 0.58, 0.62)


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z_to(direction: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) turning +z onto `direction` (3,)."""
    d = direction / np.linalg.norm(direction)
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, d)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(d, x), d], axis=1)


def _bone(a: np.ndarray, b: np.ndarray, radius: float) -> meshes.Mesh:
    """A low-poly capsule from a (3,) to b (3,)."""
    d = b - a
    length = max(float(np.linalg.norm(d)) - 2 * radius, 1e-4)
    return meshes.transform(meshes.capsule(radius, length, 8, 4), _rot_z_to(d), tuple((a + b) / 2))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two (3,) vectors, as np.cross computes it without its per-call overhead (a digit's
    rings take dozens, and a hand's new grip level is built while a frame is drawn)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _chain(start: np.ndarray, direction: np.ndarray, lengths: list[float], curls: np.ndarray,
           axis: np.ndarray, radius: float, steps: int = 3, sides: int = 8) -> meshes.Mesh:
    """One smooth digit: a tube from `start` along `direction` through phalanges of `lengths`, each
    bending by its curl (rad) about `axis` (unit (3,)) spread along it, tapering a little and
    closed by a round tip.  The bend stays in one plane, so `axis` is every ring's side vector."""
    k = axis / np.linalg.norm(axis)
    d = direction / np.linalg.norm(direction)
    d = d - k * (k @ d)
    d /= np.linalg.norm(d)
    points, tangents = [start], [d]
    p = start
    for length, curl in zip(lengths, curls, strict=True):
        for _ in range(steps):
            a = curl / steps
            # Rodrigues: turn the direction about the joint's axis.
            d = d * np.cos(a) + _cross(k, d) * np.sin(a) + k * (k @ d) * (1 - np.cos(a))
            p = p + d * length / steps
            points.append(p)
            tangents.append(d)
    n_rings = len(points)
    radii = radius * (1.0 - 0.18 * np.linspace(0.0, 1.0, n_rings))
    # Round tip: rings shrinking on a quarter circle beyond the last point.
    tip = np.linspace(0.0, np.pi / 2, 4)[1:]
    for t in tip:
        points.append(p + d * radii[-1] * np.sin(t))
        tangents.append(d)
    radii = np.concatenate([radii, radii[-1] * np.cos(tip)])
    phi = np.linspace(0.0, 2.0 * np.pi, sides + 1)
    rings, normals = [], []
    for q, t, r in zip(points, tangents, radii, strict=True):
        side = k
        up = _cross(t, side)
        ring_n = np.cos(phi)[:, None] * side + np.sin(phi)[:, None] * up
        rings.append(q + r * ring_n)
        normals.append(ring_n)
    pos = np.concatenate(rings)
    nrm = np.concatenate(normals)
    cap = len(tip)
    nrm[-(sides + 1) * cap:] = (nrm[-(sides + 1) * cap:] + d * np.repeat(np.sin(tip), sides + 1)[:, None])
    idx = meshes._grid_indices(len(points) - 1, sides)
    tri = pos[idx]
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    if np.mean(np.einsum("ij,ij->i", face, nrm[idx].mean(axis=1))) < 0:
        idx = idx[:, [0, 2, 1]]
    return meshes._mesh(pos, nrm, idx)


@functools.cache
def fingers(side: float, grip: float) -> meshes.Mesh:
    """Four fingers and a thumb of a hand (side +1 left, -1 right) closed by `grip` (0..1), or
    stretched open by a negative one (-1: straight fingers, the thumb spread out).  Built once per
    process (every renderer draws the same few dozen grip levels; treat the mesh as read-only)."""
    stretch = float(np.clip(-grip, 0.0, 1.0))
    g = float(np.clip(grip, 0.0, 1.0))
    curl = CURL_OPEN + (CURL_CLOSED - CURL_OPEN) * g + (CURL_STRETCHED - CURL_OPEN) * stretch
    parts: list[meshes.Mesh] = []
    inward = -side  # the thumb is on the side towards the body's midline
    for across, length in FINGERS:
        start = np.array([KNUCKLE_X, -inward * across * PALM_HALF_WIDTH, -0.002])
        lengths = [length * s for s in PHALANX]
        parts.append(_chain(start, np.array([1.0, 0.0, 0.0]), lengths, curl, np.array([0.0, 1.0, 0.0]),
                            FINGER_RADIUS))
    # The thumb leaves the palm's inner edge near the wrist, forward and out; closing swings it
    # under the palm towards the fingers.
    base = np.array([0.020, inward * 0.030, -0.010])
    open_dir = np.array([0.62, inward * 0.70, -0.30])
    closed_dir = np.array([0.70, -inward * 0.15, -0.70])
    spread_dir = np.array([0.45, inward * 0.88, -0.15])
    direction = open_dir + (closed_dir - open_dir) * g + (spread_dir - open_dir) * stretch
    thumb_curl = np.radians((10.0, 15.0)) + np.radians((20.0, 45.0)) * g - np.radians((8.0, 12.0)) * stretch
    parts.append(_chain(base, direction, [0.024, 0.020], thumb_curl, np.array([0.0, 0.0, -inward]),
                        FINGER_RADIUS * 1.12))
    return meshes.merge(*parts)


def grip_level(grip: float) -> int:
    """The cached grip level (-GRIP_LEVELS..GRIP_LEVELS: stretched open .. a fist) nearest to `grip`."""
    return int(round(float(np.clip(grip, -1.0, 1.0)) * GRIP_LEVELS))


def lid(upper: bool, segments: int = 18, rings: int = 8) -> meshes.Mesh:
    """A unit spherical shell over the upper (or lower) half of an eye, front half only, edge on
    the equator (elevation 0) with a dark lash line; the renderer tilts it about y to close it."""
    az = np.linspace(-np.radians(105.0), np.radians(105.0), segments + 1)
    el = np.linspace(0.0, np.radians(88.0), rings + 1) * (1.0 if upper else -1.0)
    ee, aa = np.meshgrid(el, az, indexing="ij")
    d = np.stack([np.cos(ee) * np.cos(aa), np.cos(ee) * np.sin(aa), np.sin(ee)], -1).reshape(-1, 3)
    idx = meshes._grid_indices(rings, segments)
    if not upper:
        idx = idx[:, [0, 2, 1]]
    m = meshes._mesh(d, d, idx)
    edge = np.abs(ee.ravel()) < np.radians(5.0)
    tint = np.where(edge, 1.0, 0.0).astype(np.float32)
    colors = np.tile(np.asarray(LASH, np.float32), (len(d), 1))
    return meshes.Mesh(m.positions, m.normals, colors, tint, m.indices)


def brow() -> meshes.Mesh:
    """A soft brow bar along y, 3.4 cm long (scaled by the renderer's transform)."""
    return meshes.transform(meshes.sphere(1.0, 14, 8), None, (0, 0, 0), (0.004, 0.017, 0.0042))


def chair(seat_top: float, floor: float, centre_x: float) -> meshes.Mesh:
    """A small wooden chair with a soft cushion whose top is at `seat_top` (m), on the floor at
    `floor`, centred at x = `centre_x`, back rest behind (-x).  Fixed colours (wood, cushion)."""
    parts = []
    cushion_h = 0.022
    parts.append(_colored(meshes.rounded_box((0.125, 0.145, cushion_h), 0.018, 3), CUSHION,
                          (centre_x, 0.0, seat_top - cushion_h + 0.004)))
    board_top = seat_top - 2 * cushion_h + 0.004
    parts.append(_colored(meshes.rounded_box((0.135, 0.155, 0.014), 0.006, 2), WOOD,
                          (centre_x, 0.0, board_top - 0.014)))
    leg_top = board_top - 0.028
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            top = np.array([centre_x + sx * 0.105, sy * 0.125, leg_top])
            foot = np.array([centre_x + sx * 0.125, sy * 0.145, floor])
            parts.append(_colored(_bone(top, foot, 0.016), WOOD))
    for sy in (-1.0, 1.0):  # side rails between the legs
        z = floor + 0.35 * (leg_top - floor)
        parts.append(_colored(_bone(np.array([centre_x - 0.115, sy * 0.135, z]),
                                    np.array([centre_x + 0.115, sy * 0.135, z]), 0.009), WOOD))
    # Back rest: two posts rising behind the creature and a curved top rail.
    back_x = centre_x - 0.125
    for sy in (-1.0, 1.0):
        parts.append(_colored(_bone(np.array([back_x, sy * 0.13, board_top - 0.02]),
                                    np.array([back_x - 0.02, sy * 0.13, board_top + 0.30]), 0.014), WOOD))
    rail = meshes.transform(meshes.capsule(0.022, 0.25, 12, 6), np.array(
        [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]), (back_x - 0.02, 0.0, board_top + 0.29))
    parts.append(_colored(rail, WOOD))
    return meshes.merge(*parts)


def _colored(mesh: meshes.Mesh, color: tuple[float, float, float],
             offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> meshes.Mesh:
    """The mesh moved by `offset` with a fixed colour."""
    n = len(mesh.positions)
    moved = meshes.transform(mesh, None, offset)
    return meshes.Mesh(moved.positions, moved.normals, np.tile(np.asarray(color, np.float32), (n, 1)),
                       np.ones(n, np.float32), moved.indices)
