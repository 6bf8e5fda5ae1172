"""Trace numbers: the one-pass rounding of a vector gives, bit for bit, what `round` gives each
number (traces and session logs are compared as text, so a last digit that differs is a mismatch)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rounding import BULK_MIN, rounded, rounded_all


def same(a: float | None, b: float | None) -> bool:
    """Equal, with the same sign of zero, or both null."""
    if a is None or b is None:
        return a is b
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=BULK_MIN, max_size=64),
       st.sampled_from([3, 5]))
def test_a_long_vector_rounds_as_each_number_would(values: list[float], digits: int) -> None:
    got = rounded_all(np.array(values), digits)
    want = [rounded(x, digits) for x in values]
    assert all(same(g, w) for g, w in zip(got, want, strict=True)), list(zip(values, got, want, strict=True))


def test_half_way_numbers_and_signed_zeros_round_as_python_rounds_them() -> None:
    """Numbers on (or next to) a half-way point of the last kept digit, where scaling by 10^digits
    is inexact, and tiny negatives that round to -0.0."""
    halves = (np.arange(-2000, 2000) + 0.5) / 1e5
    near = np.concatenate([np.nextafter(halves, np.inf), np.nextafter(halves, -np.inf)])
    tiny = -np.array([1e-9, 4e-6, 4.9e-6, 5e-6, 5.1e-6])
    for values in (halves, near, tiny, np.array([1e300, -1e300, np.inf, -np.inf, np.nan] * 4)):
        got = rounded_all(values)
        assert all(same(g, rounded(x)) for g, x in zip(got, values.tolist(), strict=True))


def test_short_and_long_vectors_and_sequences_agree() -> None:
    rng = np.random.default_rng(3)
    values = rng.normal(0.0, 2.0, 40)
    assert rounded_all(values) == rounded_all(values[:10]) + rounded_all(values[10:])
    assert rounded_all(tuple(values[:3])) == [rounded(x) for x in values[:3]]
