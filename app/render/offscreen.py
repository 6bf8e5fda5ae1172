"""Offscreen rendering: an EGL (headless) OpenGL 3.3 context, a framebuffer, pixels and PNGs.

`Offscreen` keeps one context and framebuffer for rendering many frames (tests, videos,
timing); `render_png` is the one-shot form.  Anything that stops OpenGL from working here
(no moderngl, no EGL, no 3.3 context, a refused shader) comes out as `RenderUnavailable`
with a message that says so, never as a driver traceback.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from app.config import Config
from app.render.camera import Camera, exhibit_camera
from app.render.common import Aids, RenderUnavailable
from app.render.face import CreatureLook
from app.world.body import Creature
from app.world.state import WorldState

HEADLESS_HINT = "Headless commands (vcreature scenario) still work without rendering."


def create_context() -> Any:
    """A standalone OpenGL 3.3+ moderngl context: EGL first, then the platform default."""
    try:
        import moderngl
    except ImportError as exc:
        raise RenderUnavailable(f"the moderngl package is not installed ({exc}). {HEADLESS_HINT}") from exc
    errors = []
    for kwargs in ({"backend": "egl"}, {}):
        try:
            return moderngl.create_context(standalone=True, require=330, **kwargs)
        except Exception as exc:  # noqa: BLE001 - glcontext raises plain Exceptions of many kinds
            errors.append(f"{kwargs.get('backend', 'default')}: {exc}")
    raise RenderUnavailable(
        "no OpenGL 3.3 context could be created for offscreen rendering ("
        + "; ".join(errors) + f"). {HEADLESS_HINT}")


class Offscreen:
    """A headless context with a `size` (width, height) framebuffer and a Renderer.

    `samples` > 0 renders multisampled (anti-aliased) and resolves before reading back;
    0 draws without anti-aliasing (exact, aliased edges: for tests that count pixels).
    """

    def __init__(self, creature: Creature, config: Config, size: tuple[int, int] = (1280, 720),
                 samples: int = 4) -> None:
        self.ctx = create_context()
        import moderngl

        from app.render.renderer import Renderer

        self.size = (int(size[0]), int(size[1]))
        try:
            samples = min(samples, self.ctx.max_samples) if samples > 0 else 0
            self.fbo = self.ctx.framebuffer(
                color_attachments=[self.ctx.renderbuffer(self.size, 4)],
                depth_attachment=self.ctx.depth_renderbuffer(self.size))
            self.msaa = None
            if samples > 0:
                self.msaa = self.ctx.framebuffer(
                    color_attachments=[self.ctx.renderbuffer(self.size, 4, samples=samples)],
                    depth_attachment=self.ctx.depth_renderbuffer(self.size, samples=samples))
        except moderngl.Error as exc:
            self.ctx.release()
            raise RenderUnavailable(f"the OpenGL driver refused a {self.size} framebuffer ({exc}). "
                                    f"{HEADLESS_HINT}") from exc
        try:
            self.renderer = Renderer(self.ctx, creature, config, antialias="auto" if samples > 0 else "none")
        except RenderUnavailable:
            self.ctx.release()
            raise

    def render(self, state: WorldState, camera: Camera | None = None, aids: Aids | None = None,
               look: CreatureLook | None = None) -> np.ndarray:
        """Render `state` (the creature's face and hands as `look` says) and return the image
        (height, width, 3) uint8, top row first."""
        width, height = self.size
        cam = camera if camera is not None else exhibit_camera(width / height)
        target = self.msaa or self.fbo
        # Current first: another context made and released in this process (render_png) leaves none.
        with self.ctx:
            target.use()
            self.renderer.render(state, cam, aids, look)
            if self.msaa is not None:
                self.ctx.copy_framebuffer(self.fbo, self.msaa)
            data = self.fbo.read(components=3, alignment=1)
        image = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)
        return image[::-1].copy()

    def close(self) -> None:
        """Release the renderer and the context."""
        self.renderer.release()
        self.ctx.release()

    def __enter__(self) -> Offscreen:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_png(state: WorldState, creature: Creature, config: Config, path: str | Path,
               size: tuple[int, int] = (1280, 720), aids: Aids | None = None,
               camera: Camera | None = None) -> Path:
    """Render one frame offscreen and write it to `path` as a PNG; returns the path."""
    with Offscreen(creature, config, size) as off:
        image = off.render(state, camera, aids)
    return write_png(path, image)


def write_png(path: str | Path, image: np.ndarray, notes: Mapping[str, str] | None = None) -> Path:
    """Write an RGB image (height, width, 3) uint8 as an 8-bit PNG (stdlib zlib only), with
    `notes` as tEXt chunks (Latin-1 keyword -> text; e.g. the simulated time a window's frame shows)."""
    img = np.ascontiguousarray(image, dtype=np.uint8)
    height, width = img.shape[:2]
    raw = np.hstack([np.zeros((height, 1), np.uint8), img.reshape(height, width * 3)]).tobytes()

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    text = b"".join(chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1"))
                    for key, value in (notes or {}).items())
    data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + text + chunk(b"IDAT", zlib.compress(raw, 6))
            + chunk(b"IEND", b""))
    out = Path(path)
    out.write_bytes(data)
    return out


def png_notes(path: str | Path) -> dict[str, str]:
    """The tEXt chunks of a PNG (keyword -> text), as `write_png` writes its notes."""
    data = Path(path).read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG")
    notes, pos = {}, 8
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"tEXt" and b"\0" in body:
            key, value = body.split(b"\0", 1)
            notes[key.decode("latin-1")] = value.decode("latin-1")
    return notes


def read_png(path: str | Path) -> np.ndarray:
    """Read an 8-bit RGB or RGBA non-interlaced PNG into (height, width, 3) uint8 (for tests)."""
    data = Path(path).read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG")
    pos, idat = 8, b""
    width = height = channels = 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or color not in (2, 6) or interlace:
                raise ValueError(f"{path}: only 8-bit RGB/RGBA non-interlaced PNGs are read")
            channels = 3 if color == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, 1 + width * channels)
    stride = channels
    out = np.zeros((height, width * channels), np.int32)
    prev = np.zeros(width * channels, np.int32)
    for y in range(height):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        cur = np.zeros_like(line)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 255
        else:
            for x in range(len(line)):
                a = cur[x - stride] if x >= stride else 0
                b = prev[x]
                c = prev[x - stride] if x >= stride else 0
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (line[x] + pred) & 255
        out[y], prev = cur, cur
    return out.reshape(height, width, channels)[:, :, :3].astype(np.uint8)


def main(argv: list[str] | None = None) -> int:
    """`python -m app.render.offscreen [out.png] [WIDTHxHEIGHT]`: the default scene at rest, one frame."""
    import sys

    from app.config import load_config
    from app.physics import Physics
    from app.world.body import load_body_spec
    from app.world.scene import World

    args = sys.argv[1:] if argv is None else argv
    path = args[0] if args else "frame.png"
    width, height = (int(v) for v in (args[1] if len(args) > 1 else "1280x720").split("x"))
    config = load_config()
    with Physics(config.physics.dt, config.physics.solver_iterations) as physics:
        world = World(physics, config, load_body_spec())
        state = world.read_state(0.0, 0)
        try:
            out = render_png(state, world.creature, config, path, (width, height))
        except RenderUnavailable as exc:
            print(f"cannot render: {exc}", file=sys.stderr)
            return 2
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
