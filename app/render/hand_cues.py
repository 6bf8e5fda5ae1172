"""What the visitor's hand shows besides itself: that it is open or closed, where it is in depth,
and what it would take or holds.

`HandCues` is plain data the window fills in each frame (the core may build it without OpenGL).
The renderer draws the hand with `hand_mesh(closed)` and, after the opaque scene, calls
`draw_hand_cues`, which adds a soft shadow straight below the hand on the table (or floor), a
thin drop line down to it, and an outline on the apple or body part under the cursor (what a
press would take) or in the hand.  A screen is flat: the key light's shadow falls to one side,
and without a mark straight below it a visitor cannot tell how far away the hand is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.render import meshes
from app.world.state import WorldState

Point = tuple[float, float, float]

#: Outline colours: amber for what a press would take (it stands out on the pale table and on
#: either apple), the hand's blue deepened for what it holds.
HOVER_COLOR: Point = (1.00, 0.72, 0.00)
HELD_COLOR: Point = (0.20, 0.55, 1.00)
#: The shadow below the hand: radius in hand radii, darkest alpha (hand on the table) and the
#: height (m) over which it fades to a third of that, as a real soft shadow would.
SHADOW_SCALE = 1.25
SHADOW_ALPHA = 0.45
SHADOW_FADE_M = 0.35
#: The drop line: radius (m) and alpha; it stops where the shadow begins.
LINE_RADIUS = 0.0018
LINE_ALPHA = 0.55
LINE_COLOR: Point = (0.20, 0.35, 0.55)
#: Outline thickness (m) added around the outlined body.
OUTLINE_M = 0.006


@dataclass(frozen=True)
class HandCues:
    """closed: the button is down or the hand holds something; hover: what a press would take
    (an object's or body part's name) or None; held: what the hand holds or None."""

    closed: bool = False
    hover: str | None = None
    held: str | None = None


def hand_mesh(closed: bool) -> meshes.Mesh:
    """The visitor's hand in units of its radius, seen from behind: a palm with four fingers and
    a thumb, spread open or curled into a fist; a white cuff at the wrist faces the player (+x)."""
    palm = meshes.transform(meshes.sphere(1.0, 16, 10), scale=(0.55, 0.85, 0.75))
    parts = [palm]
    finger = meshes.capsule(0.16, 0.55, 10, 6)
    for k, y in enumerate((-0.45, -0.15, 0.15, 0.45)):
        if closed:  # curled: short knuckles folded forward over the palm
            parts.append(meshes.transform(meshes.sphere(1.0, 10, 6), None, (-0.45, y * 0.9, 0.45), 0.24))
        else:  # spread: fingers up and a little outwards, towards the creature
            tilt = math.radians(-20.0)
            splay = math.radians((k - 1.5) * 9.0)
            rot = _rot_y(tilt) @ _rot_x(-splay)
            parts.append(meshes.transform(finger, rot, (-0.15, y * 1.1, 0.95), 1.0))
    thumb_at = (-0.25, -0.70, 0.10) if closed else (-0.05, -0.95, 0.25)
    thumb_rot = _rot_x(math.radians(50.0 if closed else 65.0))
    parts.append(meshes.transform(meshes.capsule(0.18, 0.35, 10, 6), thumb_rot, thumb_at, 1.0))
    cuff = meshes.torus(0.62, 0.17, 16, 6, color=(0.96, 0.96, 0.94))
    z_to_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    parts.append(meshes.transform(cuff, z_to_x, (0.55, 0.0, -0.10)))
    return meshes.merge(*parts)


def below(state: WorldState, position: np.ndarray, table: tuple[tuple[float, ...], tuple[float, ...], float],
          floor: float) -> float:
    """Height (z, m) of what lies straight below `position` (3,): the table top (its rim ignored)
    where the hand is over it, else the floor."""
    (x0, x1), (y0, y1), top = table
    if x0 <= position[0] <= x1 and y0 <= position[1] <= y1 and position[2] >= top:
        return top
    return floor


def draw_hand_cues(renderer: Any, state: WorldState, cues: HandCues, items: list[Any],
                   pose: Callable[..., np.ndarray]) -> None:
    """Outline, shadow and drop line for `cues`, into the renderer's bound framebuffer, after its
    opaque pass (`items`: what it drew, by name; `pose`: its model-matrix builder)."""
    import moderngl

    ctx = renderer.ctx
    outline = [(cues.held, HELD_COLOR)] if cues.held else [(cues.hover, HOVER_COLOR)] if cues.hover else []
    for name, color in outline:
        ctx.cull_face = "front"  # inverted hull: the body a little larger, back faces only
        for item in items:
            if item.name == name:
                centre = item.model[:3, 3]
                grow = 1.0 + OUTLINE_M / max(item.size, 1e-3)
                model = pose(centre) @ pose((0, 0, 0), None, grow) @ pose(-centre) @ item.model
                renderer._draw(renderer._unlit(item.mesh, model, color, 1.0))
        ctx.cull_face = "back"
    if "pointer" not in state.names:
        return
    i = state.names.index("pointer")
    hand = np.asarray(state.obj_pos[i], dtype=float)
    radius = float(state.obj_radius[i])
    scene = renderer.config.scene
    ground = below(state, hand, (scene.table_x, scene.table_y, scene.table_top), scene.floor)
    height = max(float(hand[2] - radius - ground), 0.0)
    ctx.enable(moderngl.BLEND)
    ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
    ctx.fbo.depth_mask = False
    disc = renderer._mesh("cue-disc", lambda: meshes.cylinder(1.0, 1.0, 24))
    fade = 1.0 / (1.0 + 2.0 * height / SHADOW_FADE_M)
    r = radius * SHADOW_SCALE * (1.0 + 0.6 * height / SHADOW_FADE_M)  # softer and wider further up
    for k, (scale, share) in enumerate(((1.0, 0.6), (0.7, 0.4))):  # two discs: a soft edge, a dark core
        model = pose((hand[0], hand[1], ground + 0.0015 + 0.0005 * k), None, (r * scale, r * scale, 0.001))
        renderer._draw(renderer._unlit(disc, model, (0.05, 0.06, 0.08), SHADOW_ALPHA * fade * share))
    if height > 0.01:
        top, bottom = hand - np.array([0.0, 0.0, radius]), np.array([hand[0], hand[1], ground + 0.002])
        renderer._draw(renderer._stick(bottom, top, LINE_RADIUS, LINE_COLOR, LINE_ALPHA))
    ctx.fbo.depth_mask = True
    ctx.disable(moderngl.BLEND)


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
