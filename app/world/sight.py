"""Lines of sight in the simulation: which rays reach the body they aim at.

The senses never touch pybullet; vision is handed a `RayCaster`, which casts a batch of rays
with pybullet's `rayTestBatch` and reports, per ray, whether the first body it meets is the
one it was aimed at.  Everything with a collision shape blocks a ray: the table, other
objects, the player's hand and the creature's own body.  The eyes have no collision shape,
so a ray leaves them freely.
"""

from __future__ import annotations

from collections.abc import Sequence
from operator import itemgetter

import numpy as np

from app.physics import Physics
from app.world.scene import World

#: The first field of a ray's result: the unique id of the body it hit first (-1: none).
_FIRST = itemgetter(0)


class RayCaster:
    """Batched line-of-sight tests against the bodies of one world."""

    def __init__(self, physics: Physics, world: World) -> None:
        self.physics = physics
        self.world = world

    def reaches(self, starts: np.ndarray, ends: np.ndarray, targets: Sequence[str]) -> np.ndarray:
        """For R rays from starts (R, 3) to ends (R, 3), each aimed at the body named in
        `targets` (R,): True where the first body hit is that body, (R,) bool.  A ray that hits
        nothing (its end lies in no body) counts as reaching its target."""
        if len(targets) == 0:
            return np.zeros(0, dtype=bool)
        ids = {name: self.world.thing(name).body_id for name in set(targets)}
        aimed = np.fromiter(map(ids.__getitem__, targets), dtype=int, count=len(targets))
        hits = self.physics.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=1)
        first = np.fromiter(map(_FIRST, hits), dtype=int, count=len(hits))
        return (first == aimed) | (first < 0)
