"""The exhibit renderer: draws one `WorldState` with OpenGL 3.3 core shaders (moderngl).

Every rigid body is drawn from its pose in the state: the creature's 17 bodies and two
eyes (whose irises and pupils sit around each eye's local +x, so the gaze turns with the
eye joints), the apples, the table (legs added from config), the stand, the floor and the
player's hand.  One 1024x1024 shadow map from a warm key light gives contact shadows on
the table; the floor is left out of the shadow pass (it is far below and would only cost
resolution).  Optional `Aids` overlay plain data the core fills in: the view cone, gaze
rays, a focus highlight, contact markers sized by pressure and reach targets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import moderngl
import numpy as np

from app.config import Config
from app.render import meshes
from app.render.camera import Camera, look_at, orthographic
from app.render.common import PALETTE, Aids, Palette, Point, RenderUnavailable, as_point, contact_marks
from app.render.hand_cues import HandCues, draw_hand_cues, hand_mesh
from app.render.shaders import BACKDROP_FS, BACKDROP_VS, DEPTH_FS, DEPTH_VS, SCENE_FS, SCENE_VS
from app.rotations import quat_to_matrix
from app.world.body import Creature, Shape
from app.world.scene import rim_boxes
from app.world.state import WorldState

__all__ = ["PALETTE", "Aids", "Palette", "RenderUnavailable", "Renderer", "contact_marks"]

MODE_LIT, MODE_UNLIT, MODE_EYE, MODE_FACE, MODE_FLOOR = 0, 1, 2, 3, 4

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
                 palette: Palette = PALETTE, shadow_size: int = 1024) -> None:
        if ctx.version_code < 330:
            raise RenderUnavailable(
                f"the OpenGL context is version {ctx.version_code / 100:.1f}; the renderer needs 3.3 core. "
                "Headless commands (vcreature scenario) still work without rendering.")
        self.ctx = ctx
        self.creature = creature
        self.config = config
        self.palette = palette
        try:
            self.scene = ctx.program(vertex_shader=SCENE_VS, fragment_shader=SCENE_FS)
            self.depth = ctx.program(vertex_shader=DEPTH_VS, fragment_shader=DEPTH_FS)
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
        self._cues: HandCues | None = None
        self._light_dir = np.asarray(LIGHT_DIR) / np.linalg.norm(LIGHT_DIR)
        self._light_vp = self._fit_light()
        self._static = self._static_items()
        self._part_mesh = {part.name: self._shape_mesh(creature.shapes[part.name]) for part in creature.parts}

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

    def mesh_triangles(self) -> dict[str, int]:
        """Triangle count of every uploaded mesh (for checks and budgets)."""
        return {k: m.triangles for k, m in self._meshes.items()}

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
        half = (0.12, 0.14, (stand_top - scene.floor) / 2.0)
        items.append(_Item(self._mesh("stand", lambda: meshes.rounded_box(half, 0.02)),
                           _pose((float(waist.com()[0]), 0.0, scene.floor + half[2])), pal.stand,
                           size=0.3, spec=0.15, name="stand"))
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
    def _creature_items(self, state: WorldState) -> list[_Item]:
        """The creature's 19 rigid bodies at their link poses."""
        items = []
        for part in self.creature.parts:
            row = self.creature.part_link[part.name] + 1
            shape = self.creature.shapes[part.name]
            link = _pose(state.frame_pos[row], state.frame_rot[row])
            local = _pose(shape.offset, quat_to_matrix(np.asarray(shape.orientation)))
            mode, scale, spec, shin, rim = MODE_LIT, 1.0, 0.18, 18.0, 0.35
            size = max(shape.radius, *shape.half_extents) + shape.length / 2
            if shape.kind == "sphere":
                scale = shape.radius
            if part.name.startswith("eye"):
                mode, scale, rim = MODE_EYE, shape.radius * EYE_SCALE, 0.0
            elif part.name == "head":
                mode = MODE_FACE
            items.append(_Item(self._part_mesh[part.name], link @ local @ _pose((0, 0, 0), None, scale),
                               as_point(part.color), mode, size=size, spec=spec,
                               shininess=shin, rim=rim, name=part.name))
        return items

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

    def items(self, state: WorldState) -> list[_Item]:
        """Everything drawn for `state`, scenery first."""
        return self._static + self._object_items(state) + self._creature_items(state)

    def render(self, state: WorldState, camera: Camera, aids: Aids | None = None,
               cues: HandCues | None = None) -> None:
        """Draw `state` seen by `camera` into the currently bound framebuffer (its viewport); with
        `cues`, the visitor's hand open or closed, its shadow, drop line and outlines (hand_cues)."""
        ctx = self.ctx
        self._cues = cues
        target = ctx.fbo
        viewport = target.viewport
        items = self.items(state)
        # Shadow pass: casters only (the floor is not one).
        self.shadow_fbo.use()
        self.shadow_fbo.clear(depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)
        self._write(self.depth, "u_light_vp", self._light_vp)
        for item in items:
            if item.cast:
                self._write(self.depth, "u_model", item.model)
                self._meshes[item.mesh].depth_vao.render(moderngl.TRIANGLES)
        # Colour pass.
        target.use()
        ctx.viewport = viewport
        target.clear(depth=1.0)
        ctx.enable_only(moderngl.NOTHING)
        self.backdrop["u_top"].value = self.palette.sky
        self.backdrop["u_bottom"].value = self.palette.horizon
        self.backdrop_vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.cull_face = "back"
        prog = self.scene
        self._write(prog, "u_view_proj", camera.view_projection)
        self._write(prog, "u_light_vp", self._light_vp)
        self._set(prog, "u_cam_pos", tuple(float(v) for v in camera.eye))
        self._set(prog, "u_light_dir", tuple(float(v) for v in self._light_dir))
        self._set(prog, "u_iris", self.palette.iris)
        self._set(prog, "u_fog_color", self.palette.horizon)
        self._set(prog, "u_fog_range", (2.5, 5.5))
        self._set(prog, "u_shadow", 0)
        self.shadow_tex.use(location=0)
        # Near to far, floor last, so depth testing skips hidden fragments early.
        eye = np.asarray(camera.eye, dtype=float)
        order = sorted(items, key=lambda it: (it.mode == MODE_FLOOR,
                                              float(np.linalg.norm(it.model[:3, 3] - eye))))
        for item in order:
            self._draw(item)
        if cues is not None:
            draw_hand_cues(self, state, cues, items, _pose)
        if aids is not None:
            self._draw_aids(state, aids, items)
        ctx.enable_only(moderngl.NOTHING)
        target.depth_mask = True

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
        if aids.focus is not None:
            # Inverted hull: the focused body drawn a little larger, back faces only, unlit.
            ctx.cull_face = "front"
            for item in items:
                if item.name == aids.focus:
                    centre = item.model[:3, 3]
                    grow = 1.0 + 0.007 / max(item.size, 1e-3)
                    model = _pose(centre) @ _pose((0, 0, 0), None, grow) @ _pose(-centre) @ item.model
                    self._draw(self._unlit(item.mesh, model, pal.highlight, 1.0))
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
        for obj in (self.backdrop_vao, self.shadow_fbo, self.shadow_tex, self.scene, self.depth,
                    self.backdrop):
            obj.release()

