"""Dear ImGui drawn with moderngl, so the overlay works the same in a glfw window and on EGL.

imgui-bundle's own Python OpenGL backend needs PyOpenGL, which the exhibit does not ship;
this renderer is the few moderngl calls that ImGui's draw lists need: one program, one
streamed vertex/index buffer pair, scissor rectangles and the font atlas as textures
(ImGui >= 1.92 hands textures to the renderer, `renderer_has_textures`).
"""

from __future__ import annotations

import ctypes
from typing import Any

import moderngl
import numpy as np
from imgui_bundle import imgui

VS = """
#version 330
uniform mat4 u_proj;
in vec2 in_pos;
in vec2 in_uv;
in vec4 in_color;
out vec2 v_uv;
out vec4 v_color;
void main() {
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = u_proj * vec4(in_pos, 0.0, 1.0);
}
"""

FS = """
#version 330
uniform sampler2D u_tex;
in vec2 v_uv;
in vec4 v_color;
out vec4 f_color;
void main() {
    f_color = v_color * texture(u_tex, v_uv);
}
"""


class ImGuiRenderer:
    """Renders `imgui.get_draw_data()` into the framebuffer bound on `ctx`."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=VS, fragment_shader=FS)
        self.vbo = ctx.buffer(reserve=1 << 20, dynamic=True)
        self.ibo = ctx.buffer(reserve=1 << 18, dynamic=True)
        index = "u4" if imgui.INDEX_SIZE == 4 else "u2"
        self.index_size = imgui.INDEX_SIZE
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "2f 2f 4f1", "in_pos", "in_uv", "in_color")],
                                    index_buffer=self.ibo, index_element_size=4 if index == "u4" else 2)
        self.textures: dict[int, moderngl.Texture] = {}
        self._filtering = moderngl.LINEAR  # how the textures are sampled now (see render)
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        pio = imgui.get_platform_io()
        pio.renderer_texture_max_width = pio.renderer_texture_max_height = ctx.info["GL_MAX_TEXTURE_SIZE"]

    # -- textures ----------------------------------------------------------------------------
    def _update_textures(self) -> None:
        """Create, update or destroy the textures ImGui asks for (the font atlas, mostly)."""
        for tex in imgui.get_platform_io().textures:
            status = tex.status
            if status == imgui.ImTextureStatus.ok or status == imgui.ImTextureStatus.destroyed:
                continue
            if status in (imgui.ImTextureStatus.want_create, imgui.ImTextureStatus.want_updates):
                pixels = np.ascontiguousarray(tex.get_pixels_array(), dtype=np.uint8)
                old = self.textures.pop(int(tex.tex_id), None) if status == imgui.ImTextureStatus.want_updates else None
                if old is not None and old.size == (tex.width, tex.height):
                    old.write(pixels.tobytes())
                    gl = old
                else:
                    if old is not None:
                        old.release()
                    gl = self.ctx.texture((tex.width, tex.height), 4, pixels.tobytes())
                    gl.filter = (self._filtering, self._filtering)
                    gl.repeat_x = gl.repeat_y = False
                self.textures[gl.glo] = gl
                tex.set_tex_id(gl.glo)
                tex.status = imgui.ImTextureStatus.ok
            elif status == imgui.ImTextureStatus.want_destroy:
                gl = self.textures.pop(int(tex.tex_id), None)
                if gl is not None:
                    gl.release()
                tex.set_tex_id(0)
                tex.status = imgui.ImTextureStatus.destroyed

    # -- drawing -----------------------------------------------------------------------------
    def render(self, draw_data: Any, fb_size: tuple[int, int]) -> None:
        """Draw ImGui's draw lists over what is in the bound framebuffer of `fb_size` pixels."""
        self._update_textures()
        width, height = draw_data.display_size.x, draw_data.display_size.y
        if width <= 0 or height <= 0:
            return
        ox, oy = draw_data.display_pos.x, draw_data.display_pos.y
        sx, sy = fb_size[0] / width, fb_size[1] / height
        # Drawn 1:1, the atlas's texels fall on pixels: unfiltered sampling shows the same text for a
        # fraction of a software rasteriser's work; scaled (a HiDPI screen), it is filtered.
        self._filter(moderngl.NEAREST if (sx, sy) == (1.0, 1.0) else moderngl.LINEAR)
        proj = np.array([
            [2.0 / width, 0.0, 0.0, -(2 * ox + width) / width],
            [0.0, -2.0 / height, 0.0, (2 * oy + height) / height],
            [0.0, 0.0, -1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ], dtype=np.float32)
        self.prog["u_proj"].write(proj.T.tobytes())
        self.prog["u_tex"].value = 0
        ctx = self.ctx
        ctx.enable_only(moderngl.BLEND)
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.viewport = (0, 0, fb_size[0], fb_size[1])
        for commands in draw_data.cmd_lists:
            vsize = commands.vtx_buffer.size() * imgui.VERTEX_SIZE
            isize = commands.idx_buffer.size() * self.index_size
            if vsize > self.vbo.size:
                self.vbo.orphan(max(vsize, 2 * self.vbo.size))
            if isize > self.ibo.size:
                self.ibo.orphan(max(isize, 2 * self.ibo.size))
            self.vbo.write(ctypes.string_at(commands.vtx_buffer.data_address(), vsize))
            self.ibo.write(ctypes.string_at(commands.idx_buffer.data_address(), isize))
            for command in commands.cmd_buffer:
                if command.elem_count == 0:
                    continue
                x0, y0, x1, y1 = command.clip_rect.x, command.clip_rect.y, command.clip_rect.z, command.clip_rect.w
                x0, x1 = (x0 - ox) * sx, (x1 - ox) * sx
                y0, y1 = (y0 - oy) * sy, (y1 - oy) * sy
                if x1 <= x0 or y1 <= y0:
                    continue
                tex = self.textures.get(int(command.tex_ref.get_tex_id()))
                if tex is not None:
                    tex.use(0)
                ctx.scissor = (int(x0), int(fb_size[1] - y1), int(x1 - x0), int(y1 - y0))
                # No renderer_has_vtx_offset flag: ImGui splits big lists, so vtx_offset is always 0.
                self.vao.render(moderngl.TRIANGLES, vertices=command.elem_count, first=command.idx_offset)
        ctx.scissor = None
        ctx.disable(moderngl.BLEND)

    def _filter(self, mode: int) -> None:
        """Sample ImGui's textures with `mode` (moderngl.NEAREST or LINEAR)."""
        if mode != self._filtering:
            for tex in self.textures.values():
                tex.filter = (mode, mode)
            self._filtering = mode

    def release(self) -> None:
        """Free the GL objects (call before the context goes)."""
        for tex in self.textures.values():
            tex.release()
        self.textures.clear()
        for obj in (self.vao, self.vbo, self.ibo, self.prog):
            obj.release()
