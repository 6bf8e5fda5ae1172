"""Trace lines: one JSON object per control tick, in the creature frame (metres, degrees)."""

from __future__ import annotations

import json
import math
from typing import IO, Any

import numpy as np

from app.attention import VISUAL, AttentionState
from app.rotations import quat_to_rotvec
from app.runtime import Snapshot
from app.world.body import Creature

#: Decimal places kept in traces: 0.1 mm, far below anything a person sees, and stable text.
DIGITS = 5


def _vec(v: np.ndarray) -> list[float | None]:
    return [_num(x) for x in v]


def _num(x: float, digits: int = DIGITS) -> float | None:
    """Rounded; a non-finite number (which JSON cannot hold) becomes null."""
    x = float(x)
    return round(x, digits) if math.isfinite(x) else None


def bend_degrees(snapshot: Snapshot, creature: Creature) -> dict[str, float | None]:
    """Each body joint's rotation away from rest, in degrees."""
    state = snapshot.state
    ball = np.degrees(np.linalg.norm(quat_to_rotvec(state.ball_q), axis=1))
    hinge = np.degrees(np.abs(state.hinge_q))
    names = [j.name for j in creature.joints if j.kind == "ball"] + [j.name for j in creature.joints
                                                                     if j.kind == "hinge"]
    angles = dict(zip(names, np.concatenate([ball, hinge]).tolist(), strict=True))
    return {j.name: _num(angles[j.name], 3) for j in creature.joints if j.kind != "eye"}


def trace_line(snapshot: Snapshot, creature: Creature, markers: tuple[str, ...] = ()) -> dict[str, Any]:
    """Everything a test or a researcher reads about one tick (markers: those set this tick)."""
    state, thought = snapshot.state, snapshot.thought
    att, decision = thought.attention, thought.decision
    focus = att.focus
    visible, familiarity, surprise = att.column("visible"), att.column("familiarity"), att.column("surprise")
    return {
        "t": _num(state.t),
        "focus": decision.focus if focus >= 0 else None,
        "focus_kind": att.kinds[focus] if focus >= 0 else None,
        "focus_part": decision.focus_part,
        "a_bot": _num(att.a_bot[focus]) if focus >= 0 else None,
        "a_top": _num(att.a_top[focus]) if focus >= 0 else None,
        "rules": list(decision.rules),
        "gaze": _vec(thought.visual.eyes.gaze),
        "gaze_error_deg": None if thought.gaze_error_deg is None else _num(thought.gaze_error_deg, 3),
        "gaze_mode": thought.gaze.mode,
        "eyelid": _num(thought.motion.eyelid),
        "hands": {h: _vec(p) for h, p in thought.motion.palms.items()},
        "reach_targets": {h: _vec(p) for h, p in thought.motion.reach_targets.items()},
        "pointer": _vec(state.position("pointer")),
        "held": state.held,
        "holding": dict(state.holding),
        "grip": [_num(g) for g in thought.motion.grip],
        "events": [{"kind": k, "subject": s, **dict(d)} for k, s, d in state.events],
        "objects": {n: _vec(p) for n, p, label in zip(state.names, state.obj_pos, state.labels, strict=True)
                    if label not in ("pointer", "table")},
        "items": [_item(att, i, visible, familiarity, surprise) for i in range(len(att.names))],
        "contacts": [
            {"part": p, "other": o, "force": _num(f), "pressure": _num(pr, 1)}
            for p, o, f, pr in zip(thought.touch.parts, thought.touch.others, thought.touch.force,
                                   thought.touch.pressure, strict=True)
        ],
        "bend": bend_degrees(snapshot, creature),
        "head_pos": _vec(state.link_com[creature.part_link["head"] + 1]),
        "mood": {"name": thought.mood.name, "arousal": _num(thought.mood.arousal),
                 "valence": _num(thought.mood.valence), "blink": thought.mood.defensive_blink},
        "markers": list(markers),
    }


def _item(att: AttentionState, i: int, visible: np.ndarray, familiarity: np.ndarray,
          surprise: np.ndarray) -> dict[str, Any]:
    """One attention item: a_bot includes `surprise`; `visible` only for what is seen."""
    item = {"name": att.names[i], "kind": att.kinds[i], "part": att.parts[i] or None,
            "a_bot": _num(att.a_bot[i]), "a_top": _num(att.a_top[i]),
            "familiarity": _num(familiarity[i]), "surprise": _num(surprise[i])}
    if att.kinds[i] == VISUAL:
        item["visible"] = _num(visible[i])
    return item


def write_line(handle: IO[str], line: dict[str, Any]) -> None:
    """One compact JSON line."""
    handle.write(json.dumps(line, separators=(",", ":"), allow_nan=False) + "\n")
