"""The physical ranges every number from a file or the command line is held to.

These are not tuning constants but the size of the world the simulation is meant for: a
table-top exhibit in a room.  A value outside them is a typing mistake (a missing minus, a
unit off by 1000), and running it would only fill the traces with nonsense or NaN, so the
settings layer (`app.settings.rule`) refuses it with the file, the key and this range.
"""

from __future__ import annotations

#: m: half the side of the room around the exhibit (the eyes' range is 3 m); every position
#: given in a file lies within this of the eyes, and an object found beyond it has left the world.
WORLD_RADIUS = 5.0
#: m/s: the fastest an object or the hand may be sent; a hard throw is about 10 m/s, and tests
#: hit the creature with up to 27 m/s to check that its joints hold.
MAX_SPEED = 30.0
#: s: the longest scenario, protocol, shake or kiosk run (24 hours).
MAX_DURATION = 86400.0
#: The largest seed numpy's generator and the manifests take (a non-negative 63-bit integer).
MAX_SEED = 2**63 - 1
#: m: how far below the floor an object may sink before it counts as having left the world.
BELOW_FLOOR = 1.0
#: m: how far an object may start inside another body (contact slop, rounding of positions).
OVERLAP_TOLERANCE = 0.005
#: Names the world gives its own bodies; no object may take them.
RESERVED_NAMES = ("pointer", "table")
