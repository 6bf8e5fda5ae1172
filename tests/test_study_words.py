"""The experimenter panel's schedule line reads in words."""

from __future__ import annotations

from pathlib import Path

from app.study.protocol import load_protocol
from app.ui.study_words import key_words, schedule_words

ROOT = Path(__file__).resolve().parents[1]


def test_the_papers_ramp_reads_in_words() -> None:
    """Before, during and after the paper's ramp: the apple's interest, its step, now -> next, when."""
    steps = load_protocol(ROOT / "config/studies/paper.toml").steps_for("P01")
    key = next(iter(steps[0].changes))
    assert key_words(key) == "red apple interest"
    first = schedule_words(steps, 0, 0.0)
    assert first.startswith("red apple interest: step 0 of ") and "start -> " in first
    later = schedule_words(steps, 1, steps[1].t - 42.0)
    v0, v1 = steps[0].changes[key], steps[1].changes[key]
    assert later.splitlines()[0] == f"red apple interest: step 1 of {len(steps)}, {v0:.2f} -> {v1:.2f} in 42 s"
    assert later.splitlines()[1].startswith("green apple interest: step 1 of ")
    assert schedule_words(steps, len(steps), 600.0).endswith("(last)")
    assert "attention." not in later and "top_down" not in later
