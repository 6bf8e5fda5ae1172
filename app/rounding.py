"""Numbers as traces and logs keep them: rounded, and null where not finite."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Decimal places kept in traces: 0.1 mm, far below anything a person sees, and stable text.
DIGITS = 5


def rounded(x: float, digits: int = DIGITS) -> float | None:
    """Rounded; a non-finite number (which JSON cannot hold) becomes null."""
    x = float(x)
    return round(x, digits) if math.isfinite(x) else None


#: Vectors at least this long are rounded with numpy (below it, a Python loop is quicker).
BULK_MIN = 16

#: A scaled number this close to a half-way point (in units of the last kept digit) is rounded by
#: Python's `round` instead: far above the scaling's error (below 1e-8 for |y| < BULK_LIMIT), so
#: everywhere else numpy's `rint` picks the same last digit as Python's correctly rounded `round`.
HALFWAY_MARGIN = 1e-6

#: Scaled magnitudes beyond this (and anything not finite) go to Python's `round` too.
BULK_LIMIT = 1e8


def rounded_all(v: np.ndarray | Sequence[float], digits: int = DIGITS) -> list[float | None]:
    """Each number of `v` (flattened) `rounded`, bit for bit as `rounded` would: a trace line
    rounds some eighty numbers a tick, and a study session makes a line every tick."""
    a = np.asarray(v, dtype=np.float64).ravel()
    if a.size < BULK_MIN:
        isfinite = math.isfinite
        return [round(x, digits) if isfinite(x) else None for x in a.tolist()]
    scale = 10.0 ** digits
    inside = np.abs(a) < BULK_LIMIT / scale  # False where not finite: those go to `rounded` below
    y = np.where(inside, a, 0.0) * scale
    k = np.rint(y)
    values = (k / scale).tolist()
    for i in np.flatnonzero(~(inside & (np.abs(np.abs(y - k) - 0.5) > HALFWAY_MARGIN))).tolist():
        values[i] = rounded(a[i], digits)
    return values
