"""Numbers as traces and logs keep them: rounded, and null where not finite."""

from __future__ import annotations

import math

import numpy as np

#: Decimal places kept in traces: 0.1 mm, far below anything a person sees, and stable text.
DIGITS = 5


def rounded(x: float, digits: int = DIGITS) -> float | None:
    """Rounded; a non-finite number (which JSON cannot hold) becomes null."""
    x = float(x)
    return round(x, digits) if math.isfinite(x) else None


def rounded_all(v: np.ndarray) -> list[float | None]:
    """Each number of a vector `rounded`."""
    return [rounded(x) for x in v]
