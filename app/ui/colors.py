"""Colours the overlay draws things in: every item in its own colour, wherever it appears.

An apple is drawn in its kind's colour from the config (the red apple red), the visitor's hand
in the renderer's hand blue, the table grey; anything else (body parts, other kinds' extras)
takes a colour from a fixed list that avoids those and the thresholds' own colours.
"""

from __future__ import annotations

import re

from app.config import Config
from app.render.common import PALETTE

RGBA = tuple[float, float, float, float]

#: The threshold lines' colours: a light cyan for t_look, violet for t_touch, unlike any item.
T_LOOK_COL: RGBA = (0.45, 0.90, 1.00, 1.0)
T_TOUCH_COL: RGBA = (0.80, 0.55, 1.00, 1.0)
#: Colours for items that have none of their own: warm and earthy, far from the apples' red and
#: green, the hand's blue and the thresholds' cyan and violet.
OTHERS: tuple[RGBA, ...] = ((0.95, 0.65, 0.25, 1.0), (0.90, 0.85, 0.55, 1.0), (0.75, 0.55, 0.40, 1.0),
                            (0.95, 0.55, 0.70, 1.0), (0.65, 0.65, 0.65, 1.0))


def item_label(name: str) -> str:
    """The label of a named item: 'redapple-2' is a 'redapple'."""
    return re.sub(r"-\d+$", "", name)


def item_color(name: str, config: Config | None, index: int = 0) -> RGBA:
    """The colour of the item `name` (an object name; `index` picks one of OTHERS for the rest)."""
    label = item_label(name)
    if config is not None and label in config.scene.kinds:
        r, g, b = config.scene.kinds[label].color
        return (float(r), float(g), float(b), 1.0)
    if label == "pointer":
        return (*PALETTE.pointer, 1.0)
    if label == "table":
        return (0.75, 0.75, 0.72, 1.0)
    return OTHERS[index % len(OTHERS)]
