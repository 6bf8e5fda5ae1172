"""Idle life: breathing at 12-20 a minute, blinks at 10-20 a minute lasting 100-300 ms, blinks
with large gaze shifts, drift during fixations; seeded, so a replay is identical."""

from __future__ import annotations

import numpy as np
from conftest import trace_of

from app.config import load_config
from app.motion.idle import Idle

DT = 0.02


def run_idle(seconds: float, seed: int = 5, rate: float | None = None,
             saccades: tuple[float, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Lid closure and breath (T,) of the idle controller alone, fixating a still target."""
    idle = Idle(load_config().idle, DT, np.random.default_rng(seed))
    if rate is not None:
        idle.breath_rate = rate
    lids, breaths = [], []
    for k in range(round(seconds / DT)):
        out = idle.update(k * DT, 40.0 if round(k * DT, 2) in saccades else 0.0, True)
        lids.append(out.eyelid)
        breaths.append(out.breath)
    return np.asarray(lids), np.asarray(breaths)


def blinks(lids: np.ndarray) -> list[float]:
    """Durations (s) of the lid's closures, from crossing half-closed to reopening past the rest."""
    closed = lids > 0.5
    starts = np.flatnonzero(~closed[:-1] & closed[1:])
    out = []
    for s in starts:
        open_before = np.flatnonzero(lids[:s + 1] <= lids.min() + 1e-6)
        open_after = np.flatnonzero(lids[s + 1:] <= lids.min() + 1e-6)
        if len(open_before) and len(open_after):
            out.append((s + 1 + open_after[0] - open_before[-1]) * DT)
    return out


def cycles_per_minute(signal: np.ndarray, seconds: float) -> float:
    """Breaths a minute: upward crossings of the signal's mean."""
    above = signal > signal.mean()
    return float(np.sum(~above[:-1] & above[1:])) * 60.0 / seconds


def test_spontaneous_blinks_are_10_to_20_a_minute_and_last_100_to_300_ms() -> None:
    for seed in (1, 2, 3):
        lids, _ = run_idle(180.0, seed)
        durations = blinks(lids)
        assert 10 * 3 <= len(durations) <= 20 * 3, (seed, len(durations))
        assert 0.1 <= min(durations) and max(durations) <= 0.3 + 2 * DT


def test_large_gaze_shifts_carry_blinks_and_a_blink_can_be_asked_for() -> None:
    at = tuple(round(1.0 + 2.0 * k, 2) for k in range(30))
    lids, _ = run_idle(61.0, saccades=at)
    closed = lids > 0.5
    evoked = sum(bool(closed[round(t / DT):round(t / DT) + 6].any()) for t in at)
    assert evoked >= 0.4 * len(at)
    idle = Idle(load_config().idle, DT, np.random.default_rng(0))
    idle.blink(3.0)
    assert max(idle.lid(3.0 + 0.005 * k) for k in range(20)) > 0.99 and idle.lid(3.5) < 0.2


def test_breathing_is_12_to_20_a_minute_at_rest_and_faster_when_raised() -> None:
    _, breath = run_idle(60.0)
    assert 12.0 <= cycles_per_minute(breath, 60.0) <= 20.0
    _, fast = run_idle(60.0, rate=30.0)
    assert 28.0 <= cycles_per_minute(fast, 60.0) <= 32.0


def test_the_creature_breathes_and_blinks_when_nobody_is_there() -> None:
    trace = trace_of("nobody_there")
    later = [line for line in trace if line["t"] >= 1.0]
    chest = np.array([line["bend"]["chest"] for line in later])
    assert 0.3 < np.ptp(chest) < 3.0                       # the chest moves, a little
    assert 12.0 <= cycles_per_minute(chest, 8.0) <= 22.5   # at its breathing rate (2-3 in 8 s)
    lids = np.array([line["eyelid"] for line in later])
    assert lids.max() > 0.9 and np.median(lids) < 0.2       # open, with blinks


def test_idle_life_replays_identically() -> None:
    first, _ = run_idle(20.0, seed=9)
    second, _ = run_idle(20.0, seed=9)
    other, _ = run_idle(20.0, seed=10)
    assert np.array_equal(first, second) and not np.array_equal(first, other)
