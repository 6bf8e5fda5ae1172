"""Rendering: the exhibit's look, drawn from world states (offscreen first).

Import `app.render.offscreen.render_png` for one frame to a PNG, `Offscreen` for many,
`app.render.renderer.Renderer` to draw into a window's framebuffer.  This package's top
level imports no OpenGL, so `Aids`, `Camera` and `RenderUnavailable` are safe everywhere.
"""

from app.render.camera import Camera, OrbitCamera, exhibit_camera
from app.render.common import Aids, Palette, RenderUnavailable, contact_marks

__all__ = ["Aids", "Camera", "OrbitCamera", "Palette", "RenderUnavailable", "contact_marks", "exhibit_camera"]
