"""The exhibit renderer: draws one `WorldState` with OpenGL 3.3 core shaders (moderngl).

The creature is one smooth skinned mesh (`app.render.skin`: linear-blend skinning by its
17 bodies' link poses, in the vertex shader), two eyes (whose irises and pupils sit around
each eye's local +x, so the gaze turns with the eye joints), lids, brows and fingers that a
`CreatureLook` opens and closes; then the apples, the table (legs added from config), the
creature's chair, the floor and the player's hand, each from its pose in the state.  One
1024x1024 shadow map from a warm key light gives contact shadows on the table; the floor is
left out of the shadow pass (it is far below and would only cost resolution).  The frame is
anti-aliased: multisampled where the GL offers samples (Mesa's llvmpipe offers 4), else FXAA
over the finished image.  Optional `Aids` overlay plain data the core fills in: the view
cone, gaze rays, a focus highlight, contact markers sized by pressure and reach targets.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

from app.config import Config
from app.render import features, meshes
from app.render.camera import EXHIBIT_EYE, Camera, look_at, orthographic
from app.render.common import PALETTE, Aids, Palette, Point, RenderUnavailable, as_point, contact_marks
from app.render.face import CreatureLook
from app.render.hand_cues import HandCues, draw_hand_cues, hand_mesh
from app.render.shaders import (
    BACKDROP_FS,
    BACKDROP_VS,
    DEPTH_FS,
    DEPTH_VS,
    FXAA_FS,
    FXAA_VS,
    SCENE_FS,
    SCENE_VS,
    SKIN_DEPTH_VS,
    SKIN_VS,
    with_defines,
)
from app.render.skin import CREAM, FUR, HEAD_OFFSET, HEAD_RADII, Skin, belly, group, load_skin, rest_origin
from app.rotations import quat_to_matrix
from app.world.body import Creature, Shape
from app.world.scene import rim_boxes
from app.world.state import WorldState

__all__ = ["PALETTE", "Aids", "CreatureLook", "Palette", "RenderUnavailable", "Renderer", "contact_marks"]

MODE_LIT, MODE_UNLIT, MODE_EYE, MODE_FACE, MODE_FLOOR, MODE_SKIN = 0, 1, 2, 3, 4, 5

#: Toward the key light (world frame): above, from the player's side and the creature's left,
#: so shadows fall across the table towards the image's left and stay visible.
LIGHT_DIR = (0.45, 0.55, 1.0)
#: The region the shadow map covers (x, y, z ranges, metres): table, creature and stand.
SHADOW_BOX = ((-0.35, 0.85), (-0.6, 0.6), (-0.85, 0.2))
#: The table rim's walnut: reads as a tray's edge, darker than anything else warm in the scene.
RIM_COLOR = (0.36, 0.25, 0.18)
#: Eyes are drawn this much larger than their 21 mm collision spheres so that they stand out
#: of the head and the gaze reads from across the table; their centres and poses are exact.
EYE_SCALE = 1.25
#: Lid shells are this much larger than the drawn eye, so they slide over it without touching.
LID_SCALE = 1.08
#: Elevation (deg, above the eye's centre) of the upper and lower lids' edges, open and closed:
#: open, the whole iris shows; closed, the lids overlap below the centre, as in a real blink.
UPPER_LID_DEG = (40.0, -22.0)
LOWER_LID_DEG = (-56.0, -12.0)
#: Share of the gaze's elevation the open lids follow, as real lids do: looking down lowers them.
LID_FOLLOW = 0.6
#: Brows: height above the eyes' centre (m), half spacing (m), resting tilt (rad, outer ends down).
BROW_HEIGHT, BROW_SPACING, BROW_REST_TILT = 0.036, 0.037, 0.12
BROW_COLOR = (0.58, 0.31, 0.16)
#: Normal offset (m) of the skin's shadow lookups: its triangles are larger than the shadow map's
#: texels are fine, so a bigger offset than other meshes' (4 mm) keeps the lit face free of the
#: faceted self-shadowing ("shadow terminator") that would otherwise follow the triangles.
SKIN_SHADOW_OFFSET = 0.012
#: The skin shader's face reaches this far (m) from the head's rest centre, and its belly oval starts
#: this far (m) in front of the belly's centre (app.render.shaders, SKIN_DETAIL); a triangle with a
#: vertex within DETAIL_MARGIN (m, a few of the skin's edge lengths) of either is drawn with them.
FACE_REACH, BELLY_FRONT, DETAIL_MARGIN = 0.13, -0.02, 0.02
#: Samples per pixel asked for when the GL offers multisampling.
MSAA_SAMPLES = 4


@dataclass
class _Item:
    """One draw: a cached mesh, its model matrix (4, 4) and how to shade it."""

    mesh: str
    model: np.ndarray
    color: Point
    mode: int = MODE_LIT
    cast: bool = True
    receive: bool = True
    size: float = 0.05
    spec: float = 0.25
    shininess: float = 24.0
    rim: float = 0.0
    alpha: float = 1.0
    name: str = ""


class _GpuMesh:
    """A mesh uploaded once: vertex and index buffers with the scene and depth vertex arrays."""

    def __init__(self, ctx: moderngl.Context, mesh: meshes.Mesh, scene: moderngl.Program,
                 depth: moderngl.Program) -> None:
        self.vbo = ctx.buffer(mesh.interleaved().tobytes())
        self.ibo = ctx.buffer(mesh.indices.astype("u4").tobytes())
        self.vao = ctx.vertex_array(
            scene, [(self.vbo, "3f 3f 3f 1f", "in_pos", "in_normal", "in_color", "in_tint")],
            index_buffer=self.ibo, index_element_size=4)
        self.depth_vao = ctx.vertex_array(
            depth, [(self.vbo, "3f 28x", "in_pos")], index_buffer=self.ibo, index_element_size=4)
        self.triangles = mesh.triangles

    def release(self) -> None:
        """Free the GL objects."""
        for obj in (self.vao, self.depth_vao, self.vbo, self.ibo):
            obj.release()


def detail_triangles(skin: Skin, head_rest: np.ndarray, belly_centre: np.ndarray,
                     belly_radii: tuple[float, float]) -> np.ndarray:
    """Which of the skin's triangles (M,) bool the face or the belly can touch: a vertex at rest
    within FACE_REACH (+ DETAIL_MARGIN) of the head's rest centre, or in front of the belly's
    plane and inside its (grown) oval; the skin shader's SKIN_DETAIL part is zero elsewhere."""
    p = skin.positions.astype(np.float64)
    near_face = np.linalg.norm(p - head_rest, axis=1) < FACE_REACH + DETAIL_MARGIN
    b = p - belly_centre
    oval = np.hypot(b[:, 1] / (belly_radii[0] + DETAIL_MARGIN), b[:, 2] / (belly_radii[1] + DETAIL_MARGIN))
    on_belly = (b[:, 0] > BELLY_FRONT - DETAIL_MARGIN) & (oval < 1.0)
    return (near_face | on_belly)[skin.indices].any(axis=1)


class _GpuSkin:
    """The skin uploaded once (attributes position, normal, colour, 4 bones, 4 weights) and its
    coarser shadow mesh.  The triangles the face or belly can touch (`detail`, (M,) bool) come
    first in the index buffer and are drawn with the `detail` program, the rest with `scene`."""

    def __init__(self, ctx: moderngl.Context, skin: Skin, scene: moderngl.Program, detail_prog: moderngl.Program,
                 depth: moderngl.Program, detail: np.ndarray) -> None:
        self.vbo = ctx.buffer(skin.interleaved().tobytes())
        # Triangles nearest the exhibit camera first (at rest): the arms and the face are drawn before
        # the chest and the back they hide, so depth testing rejects those fragments before shading.
        centroid = skin.positions[skin.indices].mean(axis=1)
        distance = np.linalg.norm(centroid - np.asarray(EXHIBIT_EYE), axis=1)
        order = np.lexsort((distance, ~detail))  # the face and belly (near the camera) first
        self.detail_count = 3 * int(detail.sum())  # indices
        self.ibo = ctx.buffer(skin.indices[order].astype("u4").tobytes())
        content = [(self.vbo, "3f 3f 3f 4f 4f", "in_pos", "in_normal", "in_color", "in_bones", "in_weights")]
        self.vao = ctx.vertex_array(scene, content, index_buffer=self.ibo, index_element_size=4)
        self.detail_vao = ctx.vertex_array(detail_prog, content, index_buffer=self.ibo, index_element_size=4)
        self.index_count = 3 * int(skin.indices.shape[0])
        # The shadow pass draws the coarser shadow mesh: shadows need no fine detail.
        shadow = skin.shadow
        self.shadow_vbo = ctx.buffer(np.hstack([shadow.positions, shadow.bones, shadow.weights]).astype("f4").tobytes())
        self.shadow_ibo = ctx.buffer(shadow.indices.astype("u4").tobytes())
        self.shadow_vao = ctx.vertex_array(
            depth, [(self.shadow_vbo, "3f 4f 4f", "in_pos", "in_bones", "in_weights")],
            index_buffer=self.shadow_ibo, index_element_size=4)
        self.triangles = skin.triangles

    def release(self) -> None:
        """Free the GL objects."""
        for obj in (self.vao, self.detail_vao, self.shadow_vao, self.vbo, self.ibo, self.shadow_vbo,
                    self.shadow_ibo):
            obj.release()


def _pose(pos: Sequence[float] | np.ndarray, rot: np.ndarray | None = None,
          scale: float | Sequence[float] = 1.0) -> np.ndarray:
    """Model matrix (4, 4) float64 = translate(pos (3,)) @ rot (3, 3) @ scale (scalar or (3,))."""
    m = np.eye(4)
    r = np.eye(3) if rot is None else np.asarray(rot, dtype=float)
    m[:3, :3] = r * np.asarray(scale, dtype=float)
    m[:3, 3] = pos
    return m


def _rot_z_to(direction: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) turning +z onto the unit `direction` (3,)."""
    d = direction / max(np.linalg.norm(direction), 1e-12)
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, d)
    x /= np.linalg.norm(x)
    y = np.cross(d, x)
    return np.stack([x, y, d], axis=1)


class Renderer:
    """Draws world states of one creature and config into whatever framebuffer is bound.

    Raises `RenderUnavailable` if the context is older than OpenGL 3.3 or a shader fails.
    """

    def __init__(self, ctx: moderngl.Context, creature: Creature, config: Config,
                 palette: Palette = PALETTE, shadow_size: int = 1024, antialias: str = "auto",
                 lite_skin: bool = False, shadow_taps: int = 4) -> None:
        """`antialias`: "auto" (multisampling where offered, else FXAA), "msaa", "fxaa" or "none";
        a target that is already multisampled is drawn into directly.  `lite_skin`: draw the skin's
        lighter level of detail (`Skin.lite`, for a software rasteriser).  `shadow_taps`: 4 (a soft
        4x4 texel filter) or 1 (2x2, a quarter of the shadow lookups)."""
        if ctx.version_code < 330:
            raise RenderUnavailable(
                f"the OpenGL context is version {ctx.version_code / 100:.1f}; the renderer needs 3.3 core. "
                "Headless commands (vcreature scenario) still work without rendering.")
        self.ctx = ctx
        self.creature = creature
        self.config = config
        self.palette = palette
        if antialias not in ("auto", "msaa", "fxaa", "none"):
            raise ValueError(f"antialias must be auto, msaa, fxaa or none, not {antialias!r}")
        samples = min(MSAA_SAMPLES, int(ctx.max_samples))
        if antialias in ("auto", "msaa") and samples >= 2:
            self.antialias, self.samples = "msaa", samples
        else:
            self.antialias, self.samples = ("none" if antialias == "none" else "fxaa"), 0
        if shadow_taps not in (1, 4):
            raise ValueError(f"shadow_taps must be 1 or 4, not {shadow_taps!r}")
        shading = ("SHADOW_ONE_TAP",) if shadow_taps == 1 else ()
        skin = load_skin(creature.spec)
        if lite_skin and skin.lite is not None:
            skin = skin.lite
        nbones = str(len(creature.parts))
        try:
            self.scene = ctx.program(vertex_shader=SCENE_VS, fragment_shader=with_defines(SCENE_FS, *shading))
            self.depth = ctx.program(vertex_shader=DEPTH_VS, fragment_shader=DEPTH_FS)
            skin_vs = SKIN_VS.replace("NBONES", nbones)
            self.skin_prog = ctx.program(vertex_shader=skin_vs, fragment_shader=with_defines(SCENE_FS, *shading))
            self.skin_detail = ctx.program(vertex_shader=skin_vs,
                                           fragment_shader=with_defines(SCENE_FS, "SKIN_DETAIL", *shading))
            self.skin_depth = ctx.program(vertex_shader=SKIN_DEPTH_VS.replace("NBONES", nbones),
                                          fragment_shader=DEPTH_FS)
            self.fxaa = ctx.program(vertex_shader=FXAA_VS, fragment_shader=FXAA_FS)
            self.fxaa_vao = ctx.vertex_array(self.fxaa, [])
            self.backdrop = ctx.program(vertex_shader=BACKDROP_VS, fragment_shader=BACKDROP_FS)
            self.backdrop_vao = ctx.vertex_array(self.backdrop, [])
            self.shadow_tex = ctx.depth_texture((shadow_size, shadow_size))
            self.shadow_tex.compare_func = "<="
            self.shadow_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self.shadow_tex.repeat_x = self.shadow_tex.repeat_y = False
            self.shadow_fbo = ctx.framebuffer(depth_attachment=self.shadow_tex)
        except moderngl.Error as exc:
            raise RenderUnavailable(
                f"the OpenGL driver refused the renderer's shaders or shadow map ({exc}). "
                "Headless commands (vcreature scenario) still work without rendering.") from exc
        self._meshes: dict[str, _GpuMesh] = {}
        by_name = {part.name: part for part in creature.parts}
        self._head_rest = by_name["head"].com()
        belly_centre, belly_radii = belly(creature.spec)
        detail = detail_triangles(skin, np.asarray(self._head_rest), np.asarray(belly_centre), belly_radii)
        self._skin = _GpuSkin(ctx, skin, self.skin_prog, self.skin_detail, self.skin_depth, detail)
        self._rest_inv = np.stack([_pose(-rest_origin(part)) for part in creature.parts])  # (P, 4, 4)
        self._part_rows = np.asarray([creature.part_link[part.name] + 1 for part in creature.parts])
        self._aa_target: tuple[tuple[int, int], list[Any]] | None = None
        self._cues: HandCues | None = None
        self._light_dir = np.asarray(LIGHT_DIR) / np.linalg.norm(LIGHT_DIR)
        self._light_vp = self._fit_light()
        self._static = self._static_items()
        self._part_mesh = {part.name: self._shape_mesh(creature.shapes[part.name]) for part in creature.parts
                           if part.name.startswith("eye")}

    # -- meshes ----------------------------------------------------------------------------
    def _mesh(self, key: str, build: Callable[[], meshes.Mesh]) -> str:
        """Upload the mesh `build()` under `key` once; returns the key."""
        if key not in self._meshes:
            self._meshes[key] = _GpuMesh(self.ctx, build(), self.scene, self.depth)
        return key

    def _shape_mesh(self, shape: Shape) -> str:
        """Cached mesh key for a creature shape, at its true size (spheres are unit, scaled)."""
        if shape.kind == "sphere":
            return self._mesh("sphere", meshes.sphere)
        if shape.kind == "capsule":
            key = f"capsule:{shape.radius:.4f}:{shape.length:.4f}"
            return self._mesh(key, lambda: meshes.capsule(shape.radius, shape.length))
        h = tuple(float(v) for v in shape.half_extents)
        key = f"box:{h}"
        return self._mesh(key, lambda: meshes.rounded_box(h, min(0.9 * min(h), 0.045)))

    # -- static scenery --------------------------------------------------------------------
    def _fit_light(self) -> np.ndarray:
        """Light view-projection (4, 4) of an orthographic shadow camera covering SHADOW_BOX."""
        (x0, x1), (y0, y1), (z0, z1) = SHADOW_BOX
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
        view = look_at(centre + 3.0 * self._light_dir, centre, (0.0, 0.0, 1.0)).astype(np.float64)
        corners = np.array([[x, y, z, 1.0] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
        lc = corners @ view.T
        lo, hi = lc[:, :3].min(0), lc[:, :3].max(0)
        proj = orthographic(lo[0], hi[0], lo[1], hi[1], -hi[2] - 0.05, -lo[2] + 0.05).astype(np.float64)
        return proj @ view

    def _static_items(self) -> list[_Item]:
        """The floor and the creature's stand (as app.world.scene builds them): scenery that never moves."""
        scene = self.config.scene
        pal = self.palette
        items = [_Item(self._mesh("floor", lambda: meshes.rounded_box((3.0, 3.0, 0.05), 0.01, 1)),
                       _pose((0.0, 0.0, scene.floor - 0.05)), pal.floor, MODE_FLOOR, cast=False,
                       size=3.0, spec=0.05, name="floor")]
        waist = self.creature.spec.parts[0]
        stand_top = float(waist.com()[2] - waist.half_extents[2])
        chair = self._mesh("chair", lambda: features.chair(stand_top, scene.floor, float(waist.com()[0])))
        # The chair casts no shadow: from the exhibit's side the table hides where it would fall.
        items.append(_Item(chair, np.eye(4), pal.stand, size=0.3, spec=0.2, shininess=30.0, name="stand",
                           cast=False))
        for k, (centre, half) in enumerate(rim_boxes(scene)):  # the table's low rim, a dark wooden lip
            items.append(_Item(self._mesh(f"rim:{half}", lambda h=half: meshes.rounded_box(h, 0.006)),
                               _pose(centre), RIM_COLOR, size=max(half), spec=0.2, name=f"rim{k}"))
        return items

    def _table_items(self, pos: np.ndarray, rot: np.ndarray, shape: Shape) -> list[_Item]:
        """The table top from its state pose and four legs down to the floor, from config."""
        h = tuple(float(v) for v in shape.half_extents)
        top = _Item(self._mesh(f"table:{h}", lambda: meshes.rounded_box(h, 0.012)), _pose(pos, rot),
                    self.palette.table, size=max(h), spec=0.2, shininess=40.0, name="table")
        leg_len = max(float(pos[2] - h[2] - self.config.scene.floor), 0.01)
        leg_half = (0.022, 0.022, leg_len / 2.0)
        key = self._mesh(f"leg:{leg_len:.4f}", lambda: meshes.rounded_box(leg_half, 0.01, 2))
        items = [top]
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                local = np.array([sx * (h[0] - 0.05), sy * (h[1] - 0.05), -h[2] - leg_len / 2.0])
                items.append(_Item(key, _pose(pos + rot @ local, rot), self.palette.table_legs,
                                   size=leg_len, spec=0.2, name="table"))
        return items

    # -- per frame -------------------------------------------------------------------------
    def _creature_items(self, state: WorldState, look: CreatureLook) -> list[_Item]:
        """The creature's features around its skin: eyes, lids, brows and fingers.  Only the fingers
        cast shadows (the face's features sit in the head's own shadow): the shadow pass stays cheap."""
        items = []
        face = look.face
        head_row = self.creature.part_link["head"] + 1
        head = _pose(state.frame_pos[head_row], state.frame_rot[head_row])
        head_at = np.asarray(self.creature.spec.parts[self._index("head")].at, dtype=float)
        for part in self.creature.parts:
            row = self.creature.part_link[part.name] + 1
            shape = self.creature.shapes[part.name]
            link = _pose(state.frame_pos[row], state.frame_rot[row])
            local = _pose(shape.offset, quat_to_matrix(np.asarray(shape.orientation)))
            size = max(shape.radius, *shape.half_extents) + shape.length / 2
            if part.name.startswith("eye"):
                eye_r = shape.radius * EYE_SCALE
                items.append(_Item(self._part_mesh[part.name], link @ local @ _pose((0, 0, 0), None, eye_r),
                                   as_point(part.color), MODE_EYE, size=size, spec=0.18, shininess=18.0,
                                   name=part.name, cast=False))
                centre = np.asarray(part.at, dtype=float) + np.asarray(shape.offset) - head_at
                gaze = head[:3, :3].T @ state.frame_rot[row][:, 0]  # the eye's axis in the head's frame
                follow = LID_FOLLOW * math.degrees(math.asin(float(np.clip(gaze[2], -1.0, 1.0))))
                for upper, (open_deg, shut_deg), amount in ((True, UPPER_LID_DEG, face.upper_lid),
                                                            (False, LOWER_LID_DEG, face.lower_lid)):
                    edge = math.radians(open_deg + follow + (shut_deg - open_deg - follow) * amount)
                    key = self._mesh(f"lid:{upper}", lambda upper=upper: features.lid(upper))
                    model = head @ _pose(centre, _rot_y(-edge), eye_r * LID_SCALE)
                    items.append(_Item(key, model, CREAM, spec=0.12, shininess=16.0, rim=0.2, size=eye_r,
                                       name=f"lid_{part.name}", cast=False))
                continue
            if group(part.name) == "hand":
                side = 1.0 if part.name.endswith("_left") else -1.0
                level = features.grip_level(look.grip[0 if side > 0 else 1])
                key = self._finger_mesh(side, level)
                items.append(_Item(key, link, FUR, spec=0.12, shininess=16.0, rim=0.3, size=0.05,
                                   name=part.name))
        items += self._brow_items(head, face.brow_raise, face.brow_tilt, head_at)
        return items

    def _finger_mesh(self, side: float, level: int) -> str:
        """Cached mesh key of a hand's fingers (side +1 left, -1 right) at a grip level."""
        return self._mesh(f"fingers:{side}:{level}", lambda: features.fingers(side, level / features.GRIP_LEVELS))

    def prepare_fingers(self) -> None:
        """Build every grip level's finger meshes now (about a second), so that a window's first grasps
        do not build them while frames are drawn (a few ms each, on the frame that first needs one)."""
        for side in (1.0, -1.0):
            for level in range(-features.GRIP_LEVELS, features.GRIP_LEVELS + 1):
                self._finger_mesh(side, level)

    def _index(self, name: str) -> int:
        """Index of a part in the body spec."""
        return next(i for i, part in enumerate(self.creature.parts) if part.name == name)

    def _brow_items(self, head: np.ndarray, raise_m: float, tilt: float, head_at: np.ndarray) -> list[_Item]:
        """Two brows on the forehead, raised by `raise_m` and tilted by `tilt` (inner ends up, rad)."""
        centre = self._head_rest + np.asarray(HEAD_OFFSET) - head_at  # the head look's centre, link frame
        rx, ry, rz = HEAD_RADII
        key = self._mesh("brow", features.brow)
        eye_z = float(np.mean([p.at[2] for p in self.creature.parts if p.name.startswith("eye")]))
        out = []
        for s in (1.0, -1.0):
            y = s * BROW_SPACING
            z = eye_z - self._head_rest[2] - HEAD_OFFSET[2] + BROW_HEIGHT + raise_m
            # On the head's front, just proud of the skin (the skin's head is an ellipsoid about centre).
            x = rx * math.sqrt(max(1.0 - (y / ry) ** 2 - (z / rz) ** 2, 0.05)) + 0.001
            yaw = math.atan2(y, x)
            roll = -s * (tilt + BROW_REST_TILT)  # about x: the inner ends up, the outer ends down
            rot = _rot_z(yaw) @ _rot_x(roll)
            out.append(_Item(key, head @ _pose(centre + np.array([x, y, z]), rot), BROW_COLOR, spec=0.05,
                             size=0.02, name="brow", cast=False))
        return out

    def _object_items(self, state: WorldState) -> list[_Item]:
        """Environment objects at their poses: the table, the hand, apples and any other kind."""
        items: list[_Item] = []
        rots = quat_to_matrix(state.obj_orn) if len(state.names) else np.zeros((0, 3, 3))
        kinds = self.config.scene.kinds
        for i, (name, label) in enumerate(zip(state.names, state.labels, strict=True)):
            pos, rot, radius = state.obj_pos[i], rots[i], float(state.obj_radius[i])
            if label == "table":
                items += self._table_items(pos, rot, state.obj_shapes[i])
            elif label == "pointer":
                closed = self._cues is not None and self._cues.closed
                key = self._mesh(f"hand:{closed}", lambda c=closed: hand_mesh(c))
                items.append(_Item(key, _pose(pos, rot, radius), self.palette.pointer, size=radius,
                                   spec=0.45, shininess=30.0, rim=0.3, name=name))
            else:
                color = as_point(kinds[label].color) if label in kinds else (0.7, 0.7, 0.7)
                if "apple" in label:
                    key = self._mesh("apple", meshes.apple)
                    spec, shin = 0.4, 60.0
                else:
                    key = self._mesh("sphere", meshes.sphere)
                    spec, shin = 0.3, 24.0
                items.append(_Item(key, _pose(pos, rot, radius), color, size=radius,
                                   spec=spec, shininess=shin, name=name))
        return items

    def items(self, state: WorldState, look: CreatureLook | None = None) -> list[_Item]:
        """Everything drawn for `state` besides the skin, scenery first."""
        return self._static + self._object_items(state) + self._creature_items(state, look or CreatureLook())

    def bones(self, state: WorldState) -> np.ndarray:
        """Skinning matrices (P, 4, 4), one per body part: its link's pose now times its rest pose's inverse."""
        links = np.zeros((len(self._part_rows), 4, 4))
        links[:, :3, :3] = state.frame_rot[self._part_rows]
        links[:, :3, 3] = state.frame_pos[self._part_rows]
        links[:, 3, 3] = 1.0
        return links @ self._rest_inv

    def render(self, state: WorldState, camera: Camera, aids: Aids | None = None,
               look: CreatureLook | None = None, cues: HandCues | None = None) -> None:
        """Draw `state` seen by `camera` into the currently bound framebuffer (its viewport), the
        creature's face and hands as `look` says (default: eyes open, a calm smile, hands open); with
        `cues`, the visitor's hand open or closed, its shadow, drop line and outlines (hand_cues)."""
        ctx = self.ctx
        self._cues = cues
        target = ctx.fbo
        viewport = target.viewport
        size = (int(viewport[2]), int(viewport[3]))
        direct = (self.antialias == "none" or getattr(target, "samples", 0) > 0
                  or tuple(viewport[:2]) != (0, 0) or size != tuple(target.size))
        if direct:
            self._render_scene(state, camera, aids, look, target, viewport)
            return
        fbo, colour = self._offscreen(size)
        self._render_scene(state, camera, aids, look, fbo, (0, 0, *size))
        if self.antialias == "msaa":
            ctx.copy_framebuffer(target, fbo)
            target.use()
            ctx.viewport = viewport
        else:
            target.use()
            ctx.viewport = viewport
            ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
            colour.use(location=0)
            self.fxaa["u_tex"].value = 0
            self.fxaa_vao.render(moderngl.TRIANGLES, vertices=3)

    def _offscreen(self, size: tuple[int, int]) -> tuple[Any, Any]:
        """The anti-aliasing framebuffer of `size` and its colour attachment, made once per size."""
        if self._aa_target is None or self._aa_target[0] != size:
            if self._aa_target is not None:
                for obj in self._aa_target[1]:
                    obj.release()
            ctx = self.ctx
            if self.antialias == "msaa":
                colour = ctx.renderbuffer(size, 4, samples=self.samples)
                depth = ctx.depth_renderbuffer(size, samples=self.samples)
            else:
                colour = ctx.texture(size, 4)
                colour.filter = (moderngl.LINEAR, moderngl.LINEAR)
                colour.repeat_x = colour.repeat_y = False
                depth = ctx.depth_renderbuffer(size)
            fbo = ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
            self._aa_target = (size, [fbo, colour, depth])
        fbo, colour, _ = self._aa_target[1]
        return fbo, colour

    def _render_scene(self, state: WorldState, camera: Camera, aids: Aids | None, look: CreatureLook | None,
                      target: Any, viewport: tuple[int, int, int, int]) -> None:
        """Shadow pass, then the scene into `target` at `viewport`."""
        ctx = self.ctx
        items = self.items(state, look)
        bones = np.ascontiguousarray(self.bones(state).transpose(0, 2, 1), dtype=np.float32).tobytes()
        # Shadow pass: casters only (the floor is not one).
        self.shadow_fbo.use()
        self.shadow_fbo.clear(depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)
        self._write(self.depth, "u_light_vp", self._light_vp)
        for item in items:
            if item.cast:
                self._write(self.depth, "u_model", item.model)
                self._meshes[item.mesh].depth_vao.render(moderngl.TRIANGLES)
        self._write(self.skin_depth, "u_light_vp", self._light_vp)
        self.skin_depth["u_bones"].write(bones)
        self._skin.shadow_vao.render(moderngl.TRIANGLES)
        # Colour pass.
        target.use()
        ctx.viewport = viewport
        target.clear(depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.cull_face = "back"
        for prog in (self.scene, self.skin_prog, self.skin_detail):
            self._write(prog, "u_view_proj", camera.view_projection)
            self._write(prog, "u_light_vp", self._light_vp)
            self._set(prog, "u_cam_pos", tuple(float(v) for v in camera.eye))
            self._set(prog, "u_light_dir", tuple(float(v) for v in self._light_dir))
            self._set(prog, "u_iris", self.palette.iris)
            self._set(prog, "u_fog_color", self.palette.horizon)
            self._set(prog, "u_fog_range", (2.5, 5.5))
            self._set(prog, "u_shadow", 0)
            self._set(prog, "u_shadow_offset", 0.004)
        self.shadow_tex.use(location=0)
        # Near to far, floor last, so depth testing skips hidden fragments early: the table before the
        # skin (it hides the legs and the lower belly), the skin before the chair it hides.
        glow_bone, glow_color = self._glow(aids)
        glowing = self.creature.parts[glow_bone].name if glow_bone >= 0 else None
        eye = np.asarray(camera.eye, dtype=float)
        chest_row = self.creature.part_link[self.creature.parts[self._index("chest")].name] + 1
        skin_at = float(np.linalg.norm(state.frame_pos[chest_row] - eye))
        order = sorted(items, key=lambda it: (it.mode == MODE_FLOOR, float(np.linalg.norm(it.model[:3, 3] - eye))))
        skin_drawn = False
        for item in order:
            if not skin_drawn and (item.mode == MODE_FLOOR or np.linalg.norm(item.model[:3, 3] - eye) > skin_at):
                self._draw_skin(bones, look or CreatureLook(), glow_bone, glow_color)
                skin_drawn = True
            # Lids are open shells: both faces are drawn (the shader lights the back face as its own).
            if item.name.startswith("lid_"):
                ctx.disable(moderngl.CULL_FACE)
                self._draw(item)
                ctx.enable(moderngl.CULL_FACE)
            elif item.name == glowing:  # the fingers of a highlighted hand glow with its skin
                tint = tuple(0.5 * a + 0.5 * b for a, b in zip(item.color, glow_color, strict=True))
                self._draw(dataclasses.replace(item, color=tint, rim=0.8))
            else:
                self._draw(item)
        if not skin_drawn:
            self._draw_skin(bones, look or CreatureLook(), glow_bone, glow_color)
        # The sky behind everything, after the opaque scene: depth testing shades only the pixels
        # nothing covers (a quarter of the frame), and nothing translucent is drawn yet.
        ctx.enable_only(moderngl.DEPTH_TEST)
        target.depth_mask = False
        self.backdrop["u_top"].value = self.palette.sky
        self.backdrop["u_bottom"].value = self.palette.horizon
        self.backdrop_vao.render(moderngl.TRIANGLES, vertices=3)
        target.depth_mask = True
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        if self._cues is not None:
            draw_hand_cues(self, state, self._cues, items, _pose)
        if aids is not None:
            self._draw_aids(state, aids, items)
        ctx.enable_only(moderngl.NOTHING)
        target.depth_mask = True

    def _glow(self, aids: Aids | None) -> tuple[int, Point]:
        """(part index, colour) of the creature part the aids highlight on the skin, or (-1, any):
        the first creature part among `highlights`, else the focus if it is one."""
        if aids is None:
            return -1, self.palette.highlight
        wanted = list(aids.highlights) + ([(aids.focus, self.palette.highlight)] if aids.focus else [])
        names = [part.name for part in self.creature.parts]
        for name, color in wanted:
            if name in names:
                return names.index(name), color
        return -1, self.palette.highlight

    def _draw_skin(self, bones: bytes, look: CreatureLook, glow_bone: int = -1,
                   glow_color: Point = PALETTE.highlight) -> None:
        """The creature's skin, posed by `bones` (P column-major mat4), with the look's mouth and
        the body part `glow_bone` (index into the parts, -1 none) glowing in `glow_color`."""
        belly_centre, belly_radii = belly(self.creature.spec)
        for prog in (self.skin_detail, self.skin_prog):
            self._set(prog, "u_glow_bone", int(glow_bone))
            self._set(prog, "u_glow_color", glow_color)
            prog["u_bones"].write(bones)
            self._set(prog, "u_head_rest", tuple(float(v) for v in self._head_rest))
            self._set(prog, "u_mouth", (float(look.face.mouth_curve), float(look.face.mouth_open)))
            self._set(prog, "u_belly", tuple(float(v) for v in np.asarray(belly_centre) - self._head_rest))
            self._set(prog, "u_belly_radii", belly_radii)
            self._set(prog, "u_cream", CREAM)
            self._set(prog, "u_color", FUR)
            self._set(prog, "u_alpha", 1.0)
            self._set(prog, "u_mode", MODE_SKIN)
            self._set(prog, "u_receive", 1.0)
            self._set(prog, "u_shadow_offset", SKIN_SHADOW_OFFSET)
            self._set(prog, "u_spec", 0.12)
            self._set(prog, "u_shininess", 14.0)
            self._set(prog, "u_rim", 0.35)
        skin = self._skin
        skin.detail_vao.render(moderngl.TRIANGLES, vertices=skin.detail_count)
        skin.vao.render(moderngl.TRIANGLES, vertices=skin.index_count - skin.detail_count, first=skin.detail_count)

    def _draw(self, item: _Item) -> None:
        """Draw one item with the scene program."""
        prog = self.scene
        self._write(prog, "u_model", item.model)
        self._set(prog, "u_color", item.color)
        self._set(prog, "u_alpha", item.alpha)
        self._set(prog, "u_mode", item.mode)
        self._set(prog, "u_receive", 1.0 if item.receive else 0.0)
        self._set(prog, "u_spec", item.spec)
        self._set(prog, "u_shininess", item.shininess)
        self._set(prog, "u_rim", item.rim)
        self._meshes[item.mesh].vao.render(moderngl.TRIANGLES)

    # -- aids ------------------------------------------------------------------------------
    def _eyes(self, state: WorldState) -> list[tuple[np.ndarray, np.ndarray]]:
        """(centre (3,), gaze direction (3,)) of each eye."""
        out = []
        for part in self.creature.parts:
            if part.name.startswith("eye"):
                row = self.creature.part_link[part.name] + 1
                rot = state.frame_rot[row]
                centre = state.frame_pos[row] + rot @ np.asarray(self.creature.shapes[part.name].offset)
                out.append((centre, rot[:, 0]))
        return out

    def _unlit(self, key: str, model: np.ndarray, color: Point, alpha: float) -> _Item:
        """An unlit aid item."""
        return _Item(key, model, color, MODE_UNLIT, cast=False, receive=False, alpha=alpha)

    def _stick(self, a: np.ndarray, b: np.ndarray, radius: float, color: Point, alpha: float) -> _Item:
        """A thin unlit cylinder from a (3,) to b (3,)."""
        d = b - a
        length = float(np.linalg.norm(d))
        key = self._mesh("stick", lambda: meshes.cylinder(1.0, 1.0, 10))
        return self._unlit(key, _pose((a + b) / 2, _rot_z_to(d), (radius, radius, max(length, 1e-4))),
                           color, alpha)

    def _draw_aids(self, state: WorldState, aids: Aids, items: list[_Item]) -> None:
        """Outlines, rays, markers and the translucent view cone, after the opaque scene."""
        ctx = self.ctx
        pal = self.palette
        outlines = ([(aids.focus, pal.highlight)] if aids.focus is not None else []) + list(aids.highlights)
        parts = {part.name for part in self.creature.parts}
        if outlines:
            # Inverted hull: the object drawn a little larger, back faces only, unlit (a creature part
            # glows on the skin instead, see _glow).
            ctx.cull_face = "front"
            for name, color in outlines:
                for item in items:
                    if item.name == name and name not in parts:
                        centre = item.model[:3, 3]
                        grow = 1.0 + 0.007 / max(item.size, 1e-3)
                        model = _pose(centre) @ _pose((0, 0, 0), None, grow) @ _pose(-centre) @ item.model
                        self._draw(self._unlit(item.mesh, model, color, 1.0))
            ctx.cull_face = "back"
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        ball = self._mesh("sphere", meshes.sphere)
        if aids.gaze_ray:
            # Each ray follows its eye's actual axis; with a target it is as long as the distance
            # to it, so converged eyes meet at the target and a lagging eye visibly misses.
            for centre, axis in self._eyes(state):
                start = centre + axis * self.creature.shapes["eye_left"].radius * EYE_SCALE
                length = aids.gaze_length
                if aids.gaze_target is not None:
                    length = float(np.linalg.norm(np.asarray(aids.gaze_target, dtype=float) - start))
                self._draw(self._stick(start, start + axis * length, 0.0025, pal.gaze, 0.85))
            if aids.gaze_target is not None:
                self._draw(self._unlit(ball, _pose(np.asarray(aids.gaze_target, dtype=float), None, 0.008),
                                       pal.gaze, 0.9))
        for point, pressure in aids.contacts:
            p = np.asarray(point, dtype=float)
            level = float(np.clip(pressure / max(aids.pressure_full, 1e-9), 0.0, 1.0))
            radius = 0.006 + 0.018 * math.sqrt(level)
            color = as_point(np.asarray(pal.contact_low) * (1 - level) + np.asarray(pal.contact_high) * level)
            self._draw(self._unlit(ball, _pose(p, None, radius), color, 0.9))
        if aids.drop_line is not None:
            top, bottom = (np.asarray(p, dtype=float) for p in aids.drop_line)
            self._draw(self._stick(top, bottom, 0.0015, pal.drop_line, 0.7))
            ring = self._mesh("ring", lambda: meshes.torus(1.0, 0.12, 24, 6))
            self._draw(self._unlit(ring, _pose(bottom + np.array([0.0, 0.0, 0.002]), None, 0.014),
                                   pal.drop_line, 0.7))
        for point in aids.reach_targets:
            p = np.asarray(point, dtype=float)
            self._draw(self._unlit(ball, _pose(p, None, 0.012), pal.reach, 0.9))
            for axis in np.eye(3):
                self._draw(self._stick(p - axis * 0.03, p + axis * 0.03, 0.002, pal.reach, 0.9))
        if aids.fov_cone:
            eyes = self._eyes(state)
            apex = np.mean([c for c, _ in eyes], axis=0)
            axis = np.mean([d for _, d in eyes], axis=0)
            half = math.radians(min(self.config.vision.fov_deg / 2.0, 80.0))
            r = math.tan(half) * aids.fov_length
            key = self._mesh("cone", meshes.cone)
            model = _pose(apex, _rot_z_to(axis), (r, r, aids.fov_length))
            rot = _rot_z_to(axis)
            for k in range(24):  # the rim, so the cone's extent reads even where it is faint
                a0, a1 = 2 * math.pi * k / 24, 2 * math.pi * (k + 1) / 24
                p0 = apex + rot @ np.array([r * math.cos(a0), r * math.sin(a0), aids.fov_length])
                p1 = apex + rot @ np.array([r * math.cos(a1), r * math.sin(a1), aids.fov_length])
                self._draw(self._stick(p0, p1, 0.002, pal.cone, 0.6))
            ctx.disable(moderngl.CULL_FACE)
            self.ctx.fbo.depth_mask = False
            self._draw(self._unlit(key, model, pal.cone, 0.08))
            self.ctx.fbo.depth_mask = True
            ctx.enable(moderngl.CULL_FACE)
        ctx.disable(moderngl.BLEND)

    # -- uniforms --------------------------------------------------------------------------
    @staticmethod
    def _write(prog: moderngl.Program, name: str, matrix: np.ndarray) -> None:
        """Upload a (4, 4) column-vector matrix (OpenGL wants column-major bytes)."""
        if name in prog:
            prog[name].write(np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T).tobytes())

    @staticmethod
    def _set(prog: moderngl.Program, name: str, value: object) -> None:
        """Set a uniform the compiler kept (unused ones are optimised away)."""
        if name in prog:
            prog[name].value = value

    def release(self) -> None:
        """Free every GL object the renderer made."""
        for mesh in self._meshes.values():
            mesh.release()
        self._meshes.clear()
        self._skin.release()
        if self._aa_target is not None:
            for obj in self._aa_target[1]:
                obj.release()
            self._aa_target = None
        for obj in (self.backdrop_vao, self.fxaa_vao, self.shadow_fbo, self.shadow_tex, self.scene, self.depth,
                    self.backdrop, self.skin_prog, self.skin_detail, self.skin_depth, self.fxaa):
            obj.release()


def _rot_x(a: float) -> np.ndarray:
    """Rotation (3, 3) about x by `a` radians."""
    c, t = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -t], [0.0, t, c]])


def _rot_y(a: float) -> np.ndarray:
    """Rotation (3, 3) about y by `a` radians (turns +x towards -z for a > 0)."""
    c, t = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, t], [0.0, 1.0, 0.0], [-t, 0.0, c]])


def _rot_z(a: float) -> np.ndarray:
    """Rotation (3, 3) about z by `a` radians."""
    c, t = math.cos(a), math.sin(a)
    return np.array([[c, -t, 0.0], [t, c, 0.0], [0.0, 0.0, 1.0]])
