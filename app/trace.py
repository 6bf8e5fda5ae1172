"""Trace lines: one JSON object per control tick, in the creature frame (metres, degrees).

Every registered sense's items are among `items` (with their visible share where the sense says
its items may be partly sensed) and its percept adds the fields it logs (touch: `contacts`)."""

from __future__ import annotations

import json
from typing import IO, Any

import numpy as np

from app.attention import AttentionState
from app.rotations import quat_to_rotvec
from app.rounding import rounded, rounded_all
from app.runtime import Snapshot
from app.senses.registry import sense_of
from app.world.body import Creature


def bend_degrees(snapshot: Snapshot, creature: Creature) -> dict[str, float | None]:
    """Each body joint's rotation away from rest, in degrees."""
    state = snapshot.state
    ball = np.degrees(np.linalg.norm(quat_to_rotvec(state.ball_q), axis=1))
    hinge = np.degrees(np.abs(state.hinge_q))
    names = [j.name for j in creature.joints if j.kind == "ball"] + [j.name for j in creature.joints
                                                                     if j.kind == "hinge"]
    angles = dict(zip(names, np.concatenate([ball, hinge]).tolist(), strict=True))
    return {j.name: rounded(angles[j.name], 3) for j in creature.joints if j.kind != "eye"}


def trace_line(snapshot: Snapshot, creature: Creature, markers: tuple[str, ...] = ()) -> dict[str, Any]:
    """Everything a test or a researcher reads about one tick (markers: those set this tick)."""
    state, thought = snapshot.state, snapshot.thought
    att, decision = thought.attention, thought.decision
    focus = att.focus
    visible, familiarity, surprise = att.column("visible"), att.column("familiarity"), att.column("surprise")
    partial = {kind for kind in thought.percepts if (sense := sense_of(kind)) is not None and sense.partial}
    logged: dict[str, Any] = {}
    for percept in thought.percepts.values():
        logged.update(percept.logged())
    return {
        "t": rounded(state.t),
        "focus": decision.focus if focus >= 0 else None,
        "focus_kind": att.kinds[focus] if focus >= 0 else None,
        "focus_part": decision.focus_part,
        "a_bot": rounded(att.a_bot[focus]) if focus >= 0 else None,
        "a_top": rounded(att.a_top[focus]) if focus >= 0 else None,
        "rules": list(decision.rules),
        "gaze": rounded_all(thought.visual.eyes.gaze),
        "gaze_error_deg": None if thought.gaze_error_deg is None else rounded(thought.gaze_error_deg, 3),
        "gaze_mode": thought.gaze.mode,
        "eyelid": rounded(thought.motion.eyelid),
        "hands": {h: rounded_all(p) for h, p in thought.motion.palms.items()},
        "reach_targets": {h: rounded_all(p) for h, p in thought.motion.reach_targets.items()},
        "pointer": rounded_all(state.position("pointer")),
        "held": state.held,
        "holding": dict(state.holding),
        "grip": [rounded(g) for g in thought.motion.grip],
        "events": [{"kind": k, "subject": s, **dict(d)} for k, s, d in state.events],
        "objects": {n: rounded_all(p) for n, p, label in zip(state.names, state.obj_pos, state.labels, strict=True)
                    if label not in ("pointer", "table")},
        "items": [_item(att, i, visible, familiarity, surprise, partial) for i in range(len(att.names))],
        **logged,
        "bend": bend_degrees(snapshot, creature),
        "head_pos": rounded_all(state.link_com[creature.part_link["head"] + 1]),
        "mood": {"name": thought.mood.name, "arousal": rounded(thought.mood.arousal),
                 "valence": rounded(thought.mood.valence), "blink": thought.mood.defensive_blink},
        "markers": list(markers),
    }


def _item(att: AttentionState, i: int, visible: np.ndarray, familiarity: np.ndarray,
          surprise: np.ndarray, partial: set[str]) -> dict[str, Any]:
    """One attention item: a_bot includes `surprise`; `visible` only for the kinds in `partial`
    (what is seen)."""
    item = {"name": att.names[i], "kind": att.kinds[i], "part": att.parts[i] or None,
            "a_bot": rounded(att.a_bot[i]), "a_top": rounded(att.a_top[i]),
            "familiarity": rounded(familiarity[i]), "surprise": rounded(surprise[i])}
    if att.kinds[i] in partial:
        item["visible"] = rounded(visible[i])
    return item


def write_line(handle: IO[str], line: dict[str, Any]) -> None:
    """One compact JSON line."""
    handle.write(json.dumps(line, separators=(",", ":"), allow_nan=False) + "\n")
