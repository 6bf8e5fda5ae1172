"""What the renderer takes besides a state: visual aids, the palette, and its one error.

Kept free of OpenGL imports so that the core can build `Aids` and catch `RenderUnavailable`
on a machine without moderngl or a GPU.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from app.world.state import WorldState

Point = tuple[float, float, float]


class RenderUnavailable(RuntimeError):
    """OpenGL 3.3 rendering cannot run here (no context, or a shader the driver refuses)."""


@dataclass(frozen=True)
class Palette:
    """Colours (sRGB, 0..1) of everything that is not the creature or an object kind."""

    sky: Point = (0.70, 0.80, 0.90)
    horizon: Point = (0.93, 0.89, 0.83)
    floor: Point = (0.74, 0.67, 0.60)
    table: Point = (0.86, 0.84, 0.80)
    table_legs: Point = (0.56, 0.40, 0.28)
    stand: Point = (0.46, 0.52, 0.60)
    pointer: Point = (0.55, 0.80, 1.00)
    iris: Point = (0.30, 0.52, 0.80)
    highlight: Point = (1.00, 0.86, 0.20)
    drop_line: Point = (0.20, 0.30, 0.45)
    gaze: Point = (1.00, 0.95, 0.35)
    cone: Point = (1.00, 0.93, 0.55)
    reach: Point = (0.20, 0.85, 0.75)
    contact_low: Point = (1.00, 0.90, 0.25)
    contact_high: Point = (0.95, 0.15, 0.10)


PALETTE = Palette()


@dataclass(frozen=True)
class Aids:
    """Optional visual aids, all off by default; plain data so the core can fill them in.

    fov_cone: draw the eyes' field of view (config.vision.fov_deg) as a translucent cone from
    between the eyes along their mean gaze, `fov_length` metres long.
    gaze_ray: draw a ray from each eye along its axis, to `gaze_target` if given, else
    `gaze_length` metres.
    focus: name of an environment object (state.names) or a creature part to outline.
    contacts: (point (3,), pressure) pairs; marker radius grows with pressure / pressure_full.
    reach_targets: points (3,) the hands are reaching for.
    highlights: (name, colour) pairs: environment objects are outlined in the colour, a creature
    part glows in it on the skin (e.g. what the visitor's hand would grab, what it holds).
    drop_line: (top, bottom) points: a thin line straight down from the hand or what it holds to
    the surface below, with a small ring where it lands (a depth cue).
    """

    fov_cone: bool = False
    fov_length: float = 0.45
    gaze_ray: bool = False
    gaze_target: Point | None = None
    gaze_length: float = 0.6
    focus: str | None = None
    contacts: tuple[tuple[Point, float], ...] = ()
    pressure_full: float = 2.0e4
    reach_targets: tuple[Point, ...] = field(default_factory=tuple)
    highlights: tuple[tuple[str, Point], ...] = ()
    drop_line: tuple[Point, Point] | None = None


def contact_marks(state: WorldState) -> tuple[tuple[Point, float], ...]:
    """(point, normal force in N) for every contact in the state: `Aids.contacts` input for when
    no pressure is computed (then set `pressure_full` in newtons)."""
    return tuple((as_point(c.position), float(c.force)) for c in state.contacts)


def as_point(v: Sequence[float] | np.ndarray) -> Point:
    """A (3,) sequence as a plain (x, y, z) or (r, g, b) tuple of floats."""
    return (float(v[0]), float(v[1]), float(v[2]))
