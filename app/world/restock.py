"""Apples come back: an object of the starting scene that was eaten, taken out, or left the
table returns after `restock.after` seconds, rolling in from the table's side towards home.

It runs inside the runtime, once per control tick, on simulated time and positions only, so a
replay re-creates every return exactly; each one is a `return` event in the world's events.
Objects spawned later (a thrown apple) have no home and do not come back.
"""

from __future__ import annotations

import math

import numpy as np

from app.world.scene import POINTER, RIM_WIDTH, World


class Restock:
    """Remembers the starting scene's objects and how long each has been gone."""

    def __init__(self, world: World) -> None:
        self.homes: dict[str, tuple[str, np.ndarray]] = {}
        for name in world.object_names:
            thing = world.thing(name)
            if thing.label in (POINTER, "table"):
                continue
            pos = world.physics.getBasePositionAndOrientation(thing.body_id)[0]
            self.homes[name] = (thing.label, np.asarray(pos, dtype=float))
        self.gone_since: dict[str, float] = {}

    def update(self, t: float, world: World) -> None:
        """Bring back whatever has been gone for `restock.after` seconds."""
        rc = world.config.restock
        if not rc.enabled:
            return
        scene = world.config.scene
        names = set(world.object_names)
        holding = set(world.holding.values()) | {world.held}
        for name, (label, home) in self.homes.items():
            present = name in names
            gone = not present
            if present and name not in holding:
                pos = world.physics.getBasePositionAndOrientation(world.thing(name).body_id)[0]
                gone = (pos[2] < scene.table_top - rc.off_table_below
                        or not scene.table_x[0] <= pos[0] <= scene.table_x[1]
                        or not scene.table_y[0] <= pos[1] <= scene.table_y[1])
            if not gone:
                self.gone_since.pop(name, None)
                continue
            since = self.gone_since.setdefault(name, t)
            if t - since < rc.after:
                continue
            if present:
                world.remove(name)
            radius = scene.kinds[label].radius
            side = 1.0 if home[1] >= 0.0 else -1.0
            inset = radius + (RIM_WIDTH if scene.rim_height > 0.0 else 0.0) + 0.005  # clear of the rim
            y = float(np.clip(home[1] + side * rc.roll_from, scene.table_y[0] + inset, scene.table_y[1] - inset))
            start = (float(home[0]), y, scene.table_top + radius + 0.002)
            direction = -side if not math.isclose(y, home[1]) else 0.0
            world.spawn(label, start, (0.0, direction * rc.roll_speed, 0.0), name)
            world.note("return", name, {"label": label, "from": [round(v, 4) for v in start]})
            del self.gone_since[name]
