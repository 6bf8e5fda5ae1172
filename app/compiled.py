"""`compiled`: the one way the tick's arithmetic kernels are compiled (numba).

A few of the tick's per-joint and per-body computations (`app/motion/ball_kernels.py`,
`app/motion/damped_least_squares.py`, `app/senses/vision_kernels.py`, `app/forward_model.py`)
work on arrays of a handful of rows, where numpy's fixed cost per call is most of their time.
They are written as plain loops and compiled: IEEE arithmetic in the written order (no
fast-math, so no reordering or fused multiply-adds), so the same bits on every machine; most
give the bits of the numpy arithmetic they replaced (the IK step replaced BLAS and LAPACK calls,
whose kernels differ by CPU).  Each is compiled on its first call and kept on disk beside its
module (or in the user's cache where the package is read-only), so only the first run after an
install pays the compile, about a second (each process, where nothing can be written).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable)


def compiled(func: F) -> F:
    """Compile `func` in nopython mode, releasing the GIL, cached on disk; where no cache
    folder can be written (a read-only install and home), compiled afresh in each process."""
    try:
        return numba.njit(cache=True, nogil=True)(func)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(nogil=True)(func)
