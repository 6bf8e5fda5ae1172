"""The creature's skin: one smooth mesh over its body, with linear-blend skinning weights.

The collision shapes stay what they are in physics; this is only how the creature looks.  Each
body part gets one or more rounded "look" primitives close to its collision shape (a round
belly, a head with a muzzle and two ears, tapered limbs, a palm: the fingers are separate,
see `app.render.hands`).  Their signed distance fields are joined with a smooth minimum
between each part and its parent only, so shoulders, hips and the neck blend while an arm
never melts into the chest it hangs beside.  Marching cubes (scikit-image) meshes the field
at rest, the mesh is decimated (fast-simplification) to a budget a software rasteriser
draws quickly, and every vertex gets the field's gradient as its normal (smooth, no seams),
a colour (warm fur, a cream face, belly and palms) and up to four bone weights from the
parts it lies near.  The eyes are drawn separately (they turn); so are lids and brows.

The mesh ships in assets/creature_skin.npz, tagged with a hash of the body file and this
builder's version; regenerate it after changing assets/creature.toml with

    python -m app.render.skin

A stale or missing file is rebuilt in memory when scikit-image is installed (a few seconds).
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.render.common import RenderUnavailable
from app.world.body import ASSET, BodySpec, PartSpec, load_body_spec

SKIN_ASSET = ASSET.parent / "creature_skin.npz"
#: Bumped whenever the look primitives or the builder change, so shipped meshes go stale.
BUILDER_VERSION = 11
#: Marching-cubes voxel (m): 4 mm resolves a 9 mm finger-less palm edge and the ears' rims.
VOXEL = 0.004
#: Triangles kept after decimation: a smooth silhouette at the exhibit's distance; llvmpipe's cost
#: grows with triangles (set-up and binning), so this is about the old primitives' total.
TRIANGLE_BUDGET = 16000
#: Triangles of the coarser copy drawn into the shadow map (a software rasteriser pays per triangle).
SHADOW_BUDGET = 4000
#: Triangles of the lighter level of detail a software renderer draws (`Skin.lite`): at the exhibit's
#: distance and its half-resolution scene the silhouette still reads round (normals come from the
#: field, not the facets), for about half the skin's vertex and triangle set-up work there.
LITE_BUDGET = 8000
#: Fur, face/belly cream and palm pink (sRGB).
FUR = (0.93, 0.58, 0.32)
CREAM = (0.99, 0.87, 0.68)
PALM = (0.97, 0.72, 0.62)
#: Smooth-union radius (m) where each part meets its parent: wide at the trunk, small at the wrist.
BLEND = {"abdomen": 0.05, "chest": 0.05, "neck": 0.035, "head": 0.03, "upper_arm": 0.035,
         "lower_arm": 0.02, "hand": 0.014, "upper_leg": 0.045, "lower_leg": 0.025, "foot": 0.02}
#: Skinning weights fall off over this many blend radii from a joint; the head's band is narrow so
#: that the face (muzzle, nose, mouth) moves with the head alone and never stretches with the neck.
WEIGHT_BAND = 1.5
HEAD_WEIGHT_BAND = 0.6
#: Blend radius between a part's own primitives (the head's muzzle and ears).
INNER_BLEND = 0.012
#: The head's look: an ellipsoid a little larger than the 8.5 cm collision sphere and set back, so
#: that the head reads big and round (a young animal's proportions) while the eyes still stand out.
HEAD_OFFSET = (-0.020, 0.0, 0.012)
HEAD_RADII = (0.104, 0.108, 0.098)
#: Each ear's centre from the head's centre (m; y for the left ear), on the top of the head.
EAR_CENTRE = (-0.030, 0.072, 0.082)


@dataclass(frozen=True)
class SkinShadow:
    """A coarser copy of the skin for the shadow pass: positions (K, 3), bones and weights (K, 4)
    float32 as in `Skin`, indices (L, 3) uint32."""

    positions: np.ndarray
    bones: np.ndarray
    weights: np.ndarray
    indices: np.ndarray


@dataclass(frozen=True)
class Skin:
    """The skin mesh in the creature frame at rest.

    positions, normals, colors: (N, 3) float32; bones: (N, 4) float32 part indices into
    `BodySpec.parts`; weights: (N, 4) float32 summing to 1; indices: (M, 3) uint32
    (counter-clockwise from outside); source: hash of what it was built from; shadow: the
    coarse copy the shadow pass draws.
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    bones: np.ndarray
    weights: np.ndarray
    indices: np.ndarray
    source: str
    shadow: SkinShadow
    lite: Skin | None = None  # the same skin with LITE_BUDGET triangles (its own lite is None)

    @property
    def triangles(self) -> int:
        """Number of triangles."""
        return int(self.indices.shape[0])

    def interleaved(self) -> np.ndarray:
        """Vertex rows (N, 17) float32: position, normal, colour, 4 bones, 4 weights."""
        return np.hstack([self.positions, self.normals, self.colors, self.bones, self.weights]).astype(np.float32)


def group(name: str) -> str:
    """Joint group of a part name: 'upper_arm_left' -> 'upper_arm'."""
    return name.removesuffix("_left").removesuffix("_right")


def rest_origin(part: PartSpec) -> np.ndarray:
    """Where the part's link frame sits at rest (creature frame, (3,)): the base at its centre,
    every other part at its joint (app.world.body's convention)."""
    return np.asarray(part.com() if part.parent is None else part.at, dtype=float)


# -- signed distances (points (N, 3) -> (N,)) -------------------------------------------------
def _sphere(p: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    return np.linalg.norm(p - c, axis=1) - r


def _ellipsoid(p: np.ndarray, c: np.ndarray, radii: np.ndarray, rot: np.ndarray | None = None) -> np.ndarray:
    """Approximate distance to an ellipsoid (good near its surface, which is what meshing needs)."""
    q = p - c
    if rot is not None:
        q = q @ rot
    k0 = np.linalg.norm(q / radii, axis=1)
    k1 = np.linalg.norm(q / radii**2, axis=1)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-9)


def _capsule(p: np.ndarray, a: np.ndarray, b: np.ndarray, ra: float, rb: float) -> np.ndarray:
    """Tapered capsule from a (radius ra) to b (radius rb)."""
    ba = b - a
    t = np.clip((p - a) @ ba / float(ba @ ba), 0.0, 1.0)
    return np.linalg.norm(p - a - t[:, None] * ba, axis=1) - (ra + (rb - ra) * t)


def _round_box(p: np.ndarray, c: np.ndarray, h: np.ndarray, r: float) -> np.ndarray:
    q = np.abs(p - c) - (h - r)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0) - r


def smooth_min(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum: min(a, b) with a fillet of radius about k where they meet."""
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b + (a - b) * h - k * h * (1.0 - h)


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def part_distance(part: PartSpec, p: np.ndarray) -> np.ndarray:
    """Signed distance (N,) from points (N, 3) to the part's look (creature frame, rest)."""
    name, g = part.name, group(part.name)
    side = 1.0 if name.endswith("_left") else -1.0
    at = np.asarray(part.at, dtype=float)
    com = part.com()
    if g == "head":
        c = com
        d = _ellipsoid(p, c + np.asarray(HEAD_OFFSET), np.asarray(HEAD_RADII))
        # A round muzzle below the eyes: where the mouth and nose sit.
        muzzle = _ellipsoid(p, c + np.array([0.030, 0.0, -0.048]), np.array([0.054, 0.064, 0.038]))
        d = smooth_min(d, muzzle, INNER_BLEND)
        for s in (1.0, -1.0):  # two round ears on top, tipped outwards
            ear = _ellipsoid(p, c + np.array([EAR_CENTRE[0], s * EAR_CENTRE[1], EAR_CENTRE[2]]),
                             np.array([0.013, 0.030, 0.033]),
                             _rot_x(-s * 0.55))
            d = smooth_min(d, ear, INNER_BLEND)
        return d
    if g == "waist":
        return _round_box(p, com, np.asarray(part.half_extents) * np.array([1.0, 0.95, 1.0]), 0.05)
    if g == "chest":
        # Narrower at the top than the collision box: shoulders slope, the belly is round.
        # A soft round chest widening into the belly, no corners.
        upper = _ellipsoid(p, com + np.array([0.0, 0.0, 0.01]), np.array([0.078, 0.118, 0.095]))
        d = smooth_min(upper, _ellipsoid(p, com - np.array([-0.006, 0.0, 0.045]),
                                         np.array([0.082, 0.112, 0.075])), 0.04)
        for s in (1.0, -1.0):  # shoulders sloping from the neck to where the arms hang
            d = smooth_min(d, _capsule(p, com + np.array([-0.008, s * 0.03, 0.095]),
                                       com + np.array([-0.008, s * 0.14, 0.05]), 0.04, 0.037), 0.06)
        return d
    if g == "abdomen":
        return _capsule(p, at + np.array([0.012, 0.0, 0.0]), np.asarray(part.end), 0.095, 0.082)
    if g == "neck":
        return _capsule(p, at, np.asarray(part.end), 0.05, 0.048)
    if g == "upper_arm":
        return _capsule(p, at, np.asarray(part.end), 0.041, 0.033)
    if g == "lower_arm":
        return _capsule(p, at, np.asarray(part.end), 0.031, 0.026)
    if g == "hand":
        # The palm only (the fingers are separate meshes that close on a grasp).
        return _round_box(p, at + np.array([0.036, 0.0, -0.004]), np.array([0.040, 0.037, 0.014]), 0.012)
    if g == "upper_leg":
        return _capsule(p, at + np.array([0.0, -side * 0.005, 0.0]), np.asarray(part.end), 0.058, 0.044)
    if g == "lower_leg":
        return _capsule(p, at, np.asarray(part.end) + np.array([0.0, 0.0, 0.01]), 0.043, 0.034)
    if g == "foot":
        sole = _round_box(p, com + np.array([0.0, 0.0, 0.003]), np.array([0.085, 0.042, 0.022]), 0.02)
        return smooth_min(sole, _sphere(p, com + np.array([0.055, 0.0, 0.0]), 0.036), 0.02)
    if part.shape == "sphere":
        return _sphere(p, com, part.radius)
    if part.shape == "capsule":
        return _capsule(p, at, np.asarray(part.end), part.radius, part.radius)
    return _round_box(p, com, np.asarray(part.half_extents), 0.5 * min(part.half_extents))


def skin_parts(spec: BodySpec) -> list[int]:
    """Indices of the parts the skin covers (all but the eyes, which turn inside the head)."""
    return [i for i, part in enumerate(spec.parts) if not group(part.name).startswith("eye")]


def _field(spec: BodySpec, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(skin field (N,), per-part distances (N, P) for the parts in `skin_parts`, +inf elsewhere)."""
    idx = skin_parts(spec)
    by_name = {part.name: i for i, part in enumerate(spec.parts)}
    dist = np.full((len(p), len(spec.parts)), np.inf)
    for i in idx:
        dist[:, i] = part_distance(spec.parts[i], p)
    field = dist[:, idx].min(axis=1)
    for i in idx:
        part = spec.parts[i]
        if part.parent is not None and part.parent in by_name:
            k = BLEND.get(group(part.name), 0.02)
            field = np.minimum(field, smooth_min(dist[:, i], dist[:, by_name[part.parent]], k))
    return field, dist


def source_hash(spec: BodySpec) -> str:
    """Hash of the body's parts and this builder: a shipped skin is current when it matches."""
    text = repr([(p.name, p.parent, p.shape, p.at, p.radius, p.half_extents, p.center, p.end) for p in spec.parts])
    key = f"{BUILDER_VERSION}:{VOXEL}:{TRIANGLE_BUDGET}:{SHADOW_BUDGET}:{LITE_BUDGET}:{text}"
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _smoothstep(a: float, b: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - a) / (b - a), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


#: The belly's cream oval on the trunk's front: centre below the chest's centre (m) and radii
#: across and up (m); the face's cream is drawn by the shader (app.render.shaders, mode 5).
BELLY_DROP, BELLY_RADII = 0.12, (0.085, 0.17)


def belly(spec: BodySpec) -> tuple[tuple[float, float, float], tuple[float, float]]:
    """(centre (3,) on the trunk's front at rest, (half width, half height)) of the cream belly."""
    chest = next(p for p in spec.parts if group(p.name) == "chest").com()
    return (float(chest[0]) + 0.04, 0.0, float(chest[2]) - BELLY_DROP), BELLY_RADII


def _colors(spec: BodySpec, p: np.ndarray, nearest: np.ndarray) -> np.ndarray:
    """Vertex colours (N, 3): fur, with pink palms and inner ears (face and belly are per pixel)."""
    names = [spec.parts[i].name for i in nearest]
    groups = np.array([group(n) for n in names])
    by_name = {part.name: part for part in spec.parts}
    head = by_name["head"].com()
    d = p - head
    on_head = groups == "head"
    # Inner ears: an oval on each ear's front face, above where the ear meets the head.
    q = d - np.array([EAR_CENTRE[0], 0.0, EAR_CENTRE[2]])
    q[:, 1] = np.abs(d[:, 1]) - EAR_CENTRE[1]
    oval = (q[:, 1] / 0.02) ** 2 + ((q[:, 2] - 0.008) / 0.022) ** 2
    ear = _smoothstep(0.002, 0.006, q[:, 0]) * (1.0 - _smoothstep(0.7, 1.0, oval)) * on_head
    palm = (1.0 - _smoothstep(-0.012, -0.004, p[:, 2] - np.array(
        [by_name[n].at[2] if group(n) == "hand" else 0.0 for n in names]))) * (groups == "hand")
    color = np.tile(np.asarray(FUR), (len(p), 1))
    return color + (np.asarray(PALM) - color) * np.maximum(ear, palm)[:, None]


def _weights(spec: BodySpec, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bones (N, 4) and weights (N, 4): the nearest part, and its parent or children where the
    vertex lies within their joint's blend band, falling off smoothly."""
    parents = {i: next((j for j, q in enumerate(spec.parts) if q.name == part.parent), None)
               for i, part in enumerate(spec.parts)}
    nearest = np.argmin(dist, axis=1)
    n_parts = len(spec.parts)
    w = np.zeros_like(dist)
    for i in range(n_parts):
        rows = nearest == i
        if not rows.any():
            continue
        w[rows, i] = 1.0
        near = [(j, BLEND.get(group(spec.parts[i].name), 0.02)) for j in [parents[i]] if j is not None]
        near += [(j, BLEND.get(group(spec.parts[j].name), 0.02)) for j in range(n_parts) if parents[j] == i]
        for j, k in near:
            if np.isinf(dist[rows, j]).all():
                continue
            heads = "head" in (group(spec.parts[i].name), group(spec.parts[j].name))
            gap = (dist[rows, j] - dist[rows, i]) / ((HEAD_WEIGHT_BAND if heads else WEIGHT_BAND) * k)
            w[rows, j] = np.clip(1.0 - gap, 0.0, 1.0) ** 2
    order = np.argsort(-w, axis=1)[:, :4]
    top = np.take_along_axis(w, order, axis=1)
    top /= top.sum(axis=1, keepdims=True)
    return order.astype(np.float32), top.astype(np.float32)


def _gradient(spec: BodySpec, p: np.ndarray, eps: float = 5e-4) -> np.ndarray:
    """Unit normals (N, 3): the skin field's central-difference gradient."""
    g = np.zeros_like(p)
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = eps
        g[:, axis] = _field(spec, p + step)[0] - _field(spec, p - step)[0]
    return g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)


def build_skin(spec: BodySpec) -> Skin:
    """Mesh the body's look at rest (needs scikit-image and fast-simplification: a few seconds)."""
    try:
        import fast_simplification  # noqa: F401 - used by _decimated; checked here for one clear message
        from skimage.measure import marching_cubes
    except ImportError as exc:
        raise RenderUnavailable(
            f"the creature's skin mesh {SKIN_ASSET.name} is missing or stale and cannot be rebuilt here "
            f"({exc}); install scikit-image and fast-simplification, then run: python -m app.render.skin") from exc
    lo = np.min([part.com() for part in spec.parts], axis=0) - 0.16
    hi = np.max([part.com() for part in spec.parts], axis=0) + 0.16
    axes = [np.arange(lo[k], hi[k] + VOXEL, VOXEL) for k in range(3)]
    shape = tuple(len(a) for a in axes)
    volume = np.empty(shape, dtype=np.float32)
    yy, zz = np.meshgrid(axes[1], axes[2], indexing="ij")
    for ix, x in enumerate(axes[0]):  # one x slab at a time keeps memory small
        pts = np.stack([np.full(yy.size, x), yy.ravel(), zz.ravel()], axis=1)
        volume[ix] = _field(spec, pts)[0].reshape(yy.shape)
    verts, faces, _, _ = marching_cubes(volume, 0.0, spacing=(VOXEL, VOXEL, VOXEL))
    verts = verts + lo
    coarse = _decimated(spec, verts, faces, SHADOW_BUDGET)
    shadow_bones, shadow_weights = _weights(spec, coarse[2])
    shadow = SkinShadow(coarse[0].astype(np.float32), shadow_bones, shadow_weights, coarse[1])
    lite = _skin_of(spec, _decimated(spec, verts, faces, LITE_BUDGET), shadow, None)
    return _skin_of(spec, _decimated(spec, verts, faces, TRIANGLE_BUDGET), shadow, lite)


def _skin_of(spec: BodySpec, mesh: tuple[np.ndarray, np.ndarray, np.ndarray], shadow: SkinShadow,
             lite: Skin | None) -> Skin:
    """The skin of a decimated `mesh` (`_decimated`'s positions, triangles, distances): normals,
    colours and weights from the field."""
    positions, triangles, dist = mesh
    bones, weights = _weights(spec, dist)
    colors = _colors(spec, positions, np.argmin(dist, axis=1))
    return Skin(positions.astype(np.float32), _gradient(spec, positions).astype(np.float32),
                colors.astype(np.float32), bones, weights, triangles, source_hash(spec), shadow, lite)


def _decimated(spec: BodySpec, verts: np.ndarray, faces: np.ndarray,
               budget: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (N, 3), triangles (M, 3) uint32, per-part distances (N, P)) of the mesh decimated to
    `budget` triangles, its vertices pulled back onto the surface (decimation moves them)."""
    import fast_simplification

    if len(faces) > budget:
        verts, faces = fast_simplification.simplify(verts.astype(np.float32), faces.astype(np.int32),
                                                    1.0 - budget / len(faces))
    verts = np.asarray(verts, dtype=np.float64)
    for _ in range(2):
        f, _ = _field(spec, verts)
        verts = verts - f[:, None] * _gradient(spec, verts)
    return verts, np.asarray(faces, dtype=np.uint32), _field(spec, verts)[1]


def save_skin(skin: Skin, path: Path = SKIN_ASSET) -> Path:
    """Write the skin (with its shadow copy and its lite level of detail, "lite_" keys) as a compressed npz."""
    sh = skin.shadow
    arrays = {"source": np.array(skin.source), "shadow_positions": sh.positions,
              "shadow_bones": sh.bones.astype(np.uint8), "shadow_weights": sh.weights.astype(np.float16),
              "shadow_indices": sh.indices}
    for prefix, mesh in (("", skin), ("lite_", skin.lite)):
        if mesh is not None:
            arrays |= {f"{prefix}positions": mesh.positions, f"{prefix}normals": mesh.normals.astype(np.float16),
                       f"{prefix}colors": mesh.colors.astype(np.float16), f"{prefix}bones": mesh.bones.astype(np.uint8),
                       f"{prefix}weights": mesh.weights.astype(np.float16), f"{prefix}indices": mesh.indices}
    np.savez_compressed(path, **arrays)
    return path


def read_skin(path: Path = SKIN_ASSET) -> Skin | None:
    """The skin stored at `path`, or None if there is none."""
    if not path.exists():
        return None
    with np.load(path) as data:
        if "shadow_indices" not in data:
            return None

        def weights(key: str) -> np.ndarray:
            w = data[key].astype(np.float32)
            return w / w.sum(axis=1, keepdims=True)

        shadow = SkinShadow(data["shadow_positions"].astype(np.float32), data["shadow_bones"].astype(np.float32),
                            weights("shadow_weights"), data["shadow_indices"].astype(np.uint32))

        def mesh(prefix: str, lite: Skin | None) -> Skin:
            return Skin(data[f"{prefix}positions"].astype(np.float32), data[f"{prefix}normals"].astype(np.float32),
                        data[f"{prefix}colors"].astype(np.float32), data[f"{prefix}bones"].astype(np.float32),
                        weights(f"{prefix}weights"), data[f"{prefix}indices"].astype(np.uint32), str(data["source"]),
                        shadow, lite)

        return mesh("", mesh("lite_", None) if "lite_indices" in data else None)


_BUILT: dict[str, Skin] = {}


def load_skin(spec: BodySpec, path: Path = SKIN_ASSET) -> Skin:
    """The shipped skin when it was built from this body, else a fresh build in memory (once per
    process and body: every later renderer reuses it)."""
    skin = read_skin(path)
    key = source_hash(spec)
    if skin is not None and skin.source == key:
        return skin
    if key not in _BUILT:
        _BUILT[key] = build_skin(spec)
    return _BUILT[key]


def main(argv: list[str] | None = None) -> int:
    """`python -m app.render.skin [BODY.toml]`: rebuild assets/creature_skin.npz from the body file."""
    args = sys.argv[1:] if argv is None else argv
    spec = load_body_spec(Path(args[0])) if args else load_body_spec()
    skin = build_skin(spec)
    out = save_skin(skin)
    lite = skin.lite.triangles if skin.lite is not None else 0
    print(f"{out}: {len(skin.positions)} vertices, {skin.triangles} triangles ({lite} in the lite level of detail)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
