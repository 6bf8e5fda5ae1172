"""The same arithmetic on every x86-64 machine, so that a run is the same run everywhere.

numpy picks SIMD kernels at run time by what the CPU offers, and some of them (AVX2, AVX-512)
round transcendental functions differently from its baseline kernels.  A last bit that differs
grows, over seconds of simulation, into another gaze or another grasp: measured on one machine
with the same code and inputs, a hovering hand shifted an apple 7.6 cm with numpy's baseline
kernels and 2.6 cm with its AVX-512 ones, and a session recorded where one set runs would not
replay bit for bit where the other does.  So the
package switches those kernels off before numpy loads (unless NPY_DISABLE_CPU_FEATURES is set
already, which leaves the choice to whoever set it; set it empty for every kernel), and the
session manifest records what numpy runs with, so that a replay that parts can say why.
"""

from __future__ import annotations

import os

#: numpy 2's run-time dispatched targets on x86-64 (numpy's `__cpu_dispatch__`), all switched off:
#: the baseline (X86_V2) kernels every x86-64-v2 machine runs alike.  No cost shows in the benches
#: (the arrays are small: numpy's per-call cost, not its kernels, is what a tick pays).
PORTABLE_DISABLE = "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
ENV = "NPY_DISABLE_CPU_FEATURES"


def pin_numpy_kernels() -> None:
    """Ask numpy for its baseline kernels (before it is imported; afterwards this does nothing)."""
    os.environ.setdefault(ENV, PORTABLE_DISABLE)


def numpy_kernels() -> dict[str, object]:
    """What numpy computes with here: its baseline and the dispatched targets in use (a manifest
    entry: two machines with the same entry compute the same run)."""
    import platform

    try:  # numpy's own tables (what np.show_runtime prints); private, so a numpy that moves them
        from numpy._core import _multiarray_umath as umath  # is recorded as unknown, never fails a session

        features = umath.__cpu_features__
        baseline = list(umath.__cpu_baseline__)
        dispatched = [name for name in umath.__cpu_dispatch__ if features.get(name)]
    except (ImportError, AttributeError):
        baseline = dispatched = None
    return {"machine": platform.machine(), "baseline": baseline, "dispatched": dispatched}
