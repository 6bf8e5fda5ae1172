"""The experimenter panel's schedule line in words, not config keys.

"red apple interest: step 1 of 10, 0.10 -> 0.20 in 42 s": what changes next, where it is in its
ramp, its value now and next, and when.  Keys without a name of their own show as they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from app.study.protocol import Step

#: Names for the keys a protocol changes most; attention.top_down.<label> is '<label> interest'.
KEY_WORDS = {
    "mind.t_look": "look threshold",
    "mind.t_touch": "reach threshold",
    "attention.k_T": "motion gain",
    "attention.k_S": "looming gain",
    "attention.k_R": "spin gain",
    "attention.k_P": "touch gain",
}


def key_words(key: str) -> str:
    """A dotted config key as an experimenter would say it."""
    if key in KEY_WORDS:
        return KEY_WORDS[key]
    prefix = "attention.top_down."
    if key.startswith(prefix):
        label = key[len(prefix):]
        for word in ("apple", "ball", "cube"):  # 'redapple' reads 'red apple'
            if label.endswith(word) and label != word:
                label = f"{label[: -len(word)]} {word}"
        return f"{label.replace('_', ' ')} interest"
    return key


def _value(v: Any) -> str:
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def schedule_words(steps: Sequence[Step], fired: int, elapsed: float) -> str:
    """One line per key the next step changes (or, after the last, the last step changed):
    '<key words>: step k of n, <now> -> <next> in <s> s', or '... step n of n, <value> (last)'."""
    if not steps:
        return "no schedule"
    upcoming = steps[fired] if fired < len(steps) else None
    shown = upcoming if upcoming is not None else steps[-1]
    lines = []
    for key, value in shown.changes.items():
        mine = [k for k, s in enumerate(steps) if key in s.changes]
        done = [k for k in mine if k < fired]
        now = _value(steps[done[-1]].changes[key]) if done else "start"
        if upcoming is None:
            lines.append(f"{key_words(key)}: step {len(mine)} of {len(mine)}, {_value(value)} (last)")
        else:
            wait = max(upcoming.t - elapsed, 0.0)
            lines.append(f"{key_words(key)}: step {len(done)} of {len(mine)}, {now} -> {_value(value)} "
                         f"in {wait:.0f} s")
    return "\n".join(lines)
