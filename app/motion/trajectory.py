"""Minimum-jerk profiles: x = x0 + delta * (10 s^3 - 15 s^4 + 6 s^5), s = t / T in [0, 1]."""

from __future__ import annotations


def min_jerk(s: float) -> tuple[float, float]:
    """Position fraction and its derivative d/ds at phase s (clamped to [0, 1])."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4)
