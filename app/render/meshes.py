"""Low-poly triangle meshes for everything the exhibit draws, built once with numpy.

Each mesh is centred on its shape's origin in the shape's own frame (a capsule's axis is
local z, as in pybullet), carries smooth per-vertex normals and, where a mesh has parts of
fixed colour (an apple's stem and leaf), per-vertex colours with a weight saying how much
they replace the body colour the renderer gives.  All meshes stay near or under 1k triangles
so that software rasterisers (llvmpipe) draw a whole frame quickly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STEM_COLOR = (0.36, 0.22, 0.10)
LEAF_COLOR = (0.30, 0.62, 0.16)


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh.

    positions, normals: (N, 3) float32; colors: (N, 3) float32 fixed per-vertex colours;
    tint: (N,) float32, 0 where the renderer's body colour applies and 1 where `colors` does;
    indices: (M, 3) uint32 triangles, counter-clockwise seen from outside.
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    tint: np.ndarray
    indices: np.ndarray

    @property
    def triangles(self) -> int:
        """Number of triangles."""
        return int(self.indices.shape[0])

    def interleaved(self) -> np.ndarray:
        """Vertex data as (N, 10) float32 rows: position, normal, colour, tint."""
        return np.hstack([self.positions, self.normals, self.colors, self.tint[:, None]]).astype(np.float32)


def _mesh(positions: np.ndarray, normals: np.ndarray, indices: np.ndarray,
          color: tuple[float, float, float] | None = None) -> Mesh:
    """Pack arrays into a Mesh; `color` given means the whole mesh has that fixed colour."""
    n = len(positions)
    colors = np.tile(np.asarray(color if color else (1.0, 1.0, 1.0), np.float32), (n, 1))
    tint = np.full(n, 1.0 if color else 0.0, np.float32)
    norms = np.linalg.norm(normals, axis=1, keepdims=True)
    return Mesh(positions.astype(np.float32), (normals / np.maximum(norms, 1e-12)).astype(np.float32),
                colors, tint, np.asarray(indices, np.uint32).reshape(-1, 3))


def merge(*meshes: Mesh) -> Mesh:
    """One mesh holding all the given ones (indices renumbered)."""
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    return Mesh(
        np.vstack([m.positions for m in meshes]),
        np.vstack([m.normals for m in meshes]),
        np.vstack([m.colors for m in meshes]),
        np.concatenate([m.tint for m in meshes]),
        np.vstack([m.indices + off for m, off in zip(meshes, offsets, strict=True)]),
    )


def transform(mesh: Mesh, rotation: np.ndarray | None = None, offset: tuple[float, float, float] = (0, 0, 0),
              scale: float | tuple[float, float, float] = 1.0) -> Mesh:
    """The mesh scaled (scalar or (3,)), then rotated by `rotation` (3, 3), then moved by `offset` (3,)."""
    r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    pos = (mesh.positions * s) @ r.T + np.asarray(offset, dtype=float)
    normals = (mesh.normals / s) @ r.T
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return Mesh(pos.astype(np.float32), normals.astype(np.float32), mesh.colors, mesh.tint, mesh.indices)


def _grid_indices(rows: int, cols: int) -> np.ndarray:
    """Triangles (2*rows*cols, 3) of a (rows+1) x (cols+1) vertex grid, row-major."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (r * (cols + 1) + c).ravel()
    b, d = a + 1, a + cols + 1
    e = d + 1
    return np.stack([np.stack([a, d, b], 1), np.stack([b, d, e], 1)], 1).reshape(-1, 3)


def _latlong(segments: int, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sphere directions (rings+1, segments+1, 3) from the north pole down, and polar angles."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    dirs = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    return dirs, t


def sphere(radius: float = 1.0, segments: int = 28, rings: int = 16) -> Mesh:
    """UV sphere of `radius` (about 2*segments*rings triangles)."""
    dirs, _ = _latlong(segments, rings)
    d = dirs.reshape(-1, 3)
    return _mesh(d * radius, d, _grid_indices(rings, segments))


def capsule(radius: float, length: float, segments: int = 24, rings: int = 16) -> Mesh:
    """Capsule along local z: a cylinder of `length` between two hemispheres of `radius`."""
    rings += rings % 2
    dirs, _ = _latlong(segments, rings)
    half = rings // 2
    top = dirs[: half + 1]
    bottom = dirs[half:]
    d = np.concatenate([top, bottom], axis=0)
    shift = np.zeros_like(d)
    shift[: half + 1, :, 2] = length / 2.0
    shift[half + 1:, :, 2] = -length / 2.0
    pos = d * radius + shift
    return _mesh(pos.reshape(-1, 3), d.reshape(-1, 3), _grid_indices(rings + 1, segments))


def rounded_box(half_extents: tuple[float, float, float] | np.ndarray, round_radius: float | None = None,
                steps: int = 3) -> Mesh:
    """Box of `half_extents` (3,) with edges rounded by `round_radius` (default: a soft fifth).

    Each face is a grid whose outer rows bend around the rounded edges, so the mesh has
    6 * (2*steps+1)^2 * 2 triangles (588 for steps=3) and smooth normals on the edges.
    """
    h = np.asarray(half_extents, dtype=float)
    r = float(min(round_radius if round_radius is not None else 0.2 * h.min(), 0.999 * h.min()))
    inner = h - r
    ang = np.linspace(0.0, np.pi / 2.0, steps + 1)
    edge = 1.0 - np.cos(ang)  # 0 at the flat face border, 1 at the edge
    meshes = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            u_ax, v_ax = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                u_ax, v_ax = v_ax, u_ax

            def coords(ax: int) -> np.ndarray:
                neg = -inner[ax] - r * edge[::-1]
                pos = inner[ax] + r * edge
                return np.concatenate([neg, pos[:]])  # 2*(steps+1) values, middle pair is the flat span

            cu, cv = coords(u_ax), coords(v_ax)
            gu, gv = np.meshgrid(cu, cv, indexing="ij")
            p = np.zeros(gu.shape + (3,))
            p[..., u_ax], p[..., v_ax] = gu, gv
            p[..., axis] = sign * h[axis]
            core = np.clip(p, -inner, inner)
            d = p - core
            n = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
            pos = core + r * n
            rows, cols = gu.shape[0] - 1, gu.shape[1] - 1
            meshes.append(_mesh(pos.reshape(-1, 3), n.reshape(-1, 3), _grid_indices(rows, cols)))
    return merge(*meshes)


def cylinder(radius: float = 1.0, length: float = 1.0, segments: int = 16,
             color: tuple[float, float, float] | None = None) -> Mesh:
    """Capped cylinder along local z from -length/2 to +length/2."""
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    ring = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], 1)
    z = np.array([0.0, 0.0, 1.0])
    side_p = np.vstack([ring * radius + z * length / 2, ring * radius - z * length / 2])
    side = _mesh(side_p, np.vstack([ring, ring]), _grid_indices(1, segments), color)
    caps = []
    for s in (1.0, -1.0):
        centre = np.array([[0.0, 0.0, s * length / 2]])
        pts = np.vstack([centre, ring[:-1] * radius + z * s * length / 2])
        k = np.arange(segments)
        tri = np.stack([np.zeros(segments, int), 1 + k, 1 + (k + 1) % segments], 1)
        if s < 0:
            tri = tri[:, [0, 2, 1]]
        caps.append(_mesh(pts, np.tile(z * s, (len(pts), 1)), tri, color))
    return merge(side, *caps)


def torus(major: float, minor: float, segments: int = 20, sides: int = 8,
          color: tuple[float, float, float] | None = None) -> Mesh:
    """Torus about local z: a tube of radius `minor` around a circle of radius `major`."""
    u = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    v = np.linspace(0.0, 2.0 * np.pi, sides + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    centre = np.stack([np.cos(uu), np.sin(uu), np.zeros_like(uu)], -1)
    n = centre * np.cos(vv)[..., None] + np.array([0.0, 0.0, 1.0]) * np.sin(vv)[..., None]
    pos = centre * major + n * minor
    return _mesh(pos.reshape(-1, 3), n.reshape(-1, 3), _grid_indices(segments, sides), color)


def cone(segments: int = 32) -> Mesh:
    """Open cone with its apex at the origin and its unit-radius rim at z = 1 (for the view cone)."""
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    rim = np.stack([np.cos(phi), np.sin(phi), np.ones_like(phi)], 1)
    apex = np.zeros_like(rim)
    normals = np.stack([np.cos(phi), np.sin(phi), -np.ones_like(phi)], 1)
    return _mesh(np.vstack([apex, rim]), np.vstack([normals, normals]), _grid_indices(1, segments))


def _smooth_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (N, 3), shared across vertices at the same position (seams)."""
    tri = positions[indices]
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    key = np.round(positions * 1e5).astype(np.int64)
    _, group = np.unique(key, axis=0, return_inverse=True)
    group = group.ravel()
    acc = np.zeros((group.max() + 1, 3))
    for k in range(3):
        np.add.at(acc, group[indices[:, k]], face)
    return acc[group]


def apple(radius: float = 1.0) -> Mesh:
    """An apple of bounding `radius`: a slightly squashed sphere dimpled at both poles,
    with a brown stem and a small green leaf in fixed colours (the body takes the kind's colour)."""
    segments, rings = 28, 16
    dirs, theta = _latlong(segments, rings)
    # Radius profile: squashed 10 %, with dimples around the stem and the calyx.
    prof = 1.0 - 0.22 * np.exp(-(theta / 0.32) ** 2) - 0.12 * np.exp(-((np.pi - theta) / 0.35) ** 2)
    prof = prof * (1.0 + 0.04 * np.sin(theta) ** 2)
    pos = dirs * prof[..., None]
    pos[..., 2] *= 0.9
    pos = pos.reshape(-1, 3) * radius
    idx = _grid_indices(rings, segments)
    body = _mesh(pos, _smooth_normals(pos, idx), idx)
    top = float(pos[:, 2].max())
    dimple = 0.9 * 0.78 * radius
    stem = cylinder(0.07 * radius, 0.42 * radius, segments=8, color=STEM_COLOR)
    stem = transform(stem, _rot_x(0.25), (0.0, 0.0, dimple + 0.2 * radius))
    leaf = _leaf(0.6 * radius, 0.3 * radius)
    # Leaf sprouts from the stem's side, tipped up and out.
    base = (0.0, -0.02 * radius, max(top, dimple + 0.18 * radius))
    leaf = transform(leaf, _rot_z(1.9) @ _rot_y(-0.35), base)
    return merge(body, stem, leaf)


def _leaf(length: float, width: float, steps: int = 8) -> Mesh:
    """A double-sided, slightly curled leaf along +x from the origin."""
    s = np.linspace(0.0, 1.0, steps + 1)
    half_w = width * np.sin(np.pi * s) ** 0.8
    xs = s * length
    lift = 0.25 * length * s ** 2
    rows = []
    for side in (-1.0, 0.0, 1.0):
        rows.append(np.stack([xs, side * half_w, lift + (abs(side) * 0.15 * width)], 1))
    grid = np.stack(rows, 0)  # (3, steps+1, 3)
    p = grid.reshape(-1, 3)
    up = _grid_indices(2, steps)
    down = up[:, [0, 2, 1]]
    n_up = _smooth_normals(p, up)
    front = _mesh(p, n_up, up, LEAF_COLOR)
    back = _mesh(p - n_up / np.linalg.norm(n_up, axis=1, keepdims=True) * 1e-4 * length, -n_up, down,
                 LEAF_COLOR)
    return merge(front, back)


def _rot_x(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about x by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about y by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about z by `a` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
