"""Trace lines: one JSON object per control tick, in the creature frame (metres, degrees).

Every registered sense's items are among `items` (with their visible share where the sense says
its items may be partly sensed) and its percept adds the fields it logs (touch: `contacts`)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import IO, Any

import numpy as np

from app.attention import AttentionState
from app.rotations import norm
from app.rounding import rounded, rounded_all
from app.runtime import Snapshot
from app.senses.registry import sense_of
from app.world.body import Creature
from app.world.state import WorldState


def bend_degrees(snapshot: Snapshot, creature: Creature) -> dict[str, float | None]:
    """Each body joint's rotation away from rest, in degrees."""
    state = snapshot.state
    q = state.ball_q
    angles = np.concatenate([2.0 * np.arctan2(norm(q[:, :3]), np.abs(q[:, 3])), np.abs(state.hinge_q)])
    return dict(zip(creature.body_joint_names, rounded_all(np.degrees(angles[creature.bend_order]), 3), strict=True))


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
    motion, mood = thought.motion, thought.mood
    palms, reaches = motion.palms, motion.reach_targets
    gaze, pointer, head_pos, grip, scalars, positions, columns, *hands = _rounded_parts(
        thought.visual.eyes.gaze, state.position("pointer"), state.link_com[creature.part_link["head"] + 1],
        motion.grip, (state.t, motion.eyelid, mood.arousal, mood.valence), state.obj_pos.ravel(),
        np.stack([att.a_bot, att.a_top, familiarity, surprise, visible]).ravel(), *palms.values(), *reaches.values())
    t, eyelid, arousal, valence = scalars
    return {
        "t": t,
        "focus": decision.focus if focus >= 0 else None,
        "focus_kind": att.kinds[focus] if focus >= 0 else None,
        "focus_part": decision.focus_part,
        "a_bot": columns[focus] if focus >= 0 else None,
        "a_top": columns[len(att.names) + focus] if focus >= 0 else None,
        "rules": list(decision.rules),
        "gaze": gaze,
        "gaze_error_deg": None if thought.gaze_error_deg is None else rounded(thought.gaze_error_deg, 3),
        "gaze_mode": thought.gaze.mode,
        "eyelid": eyelid,
        "hands": dict(zip(palms, hands[:len(palms)], strict=True)),
        "reach_targets": dict(zip(reaches, hands[len(palms):], strict=True)),
        "pointer": pointer,
        "held": state.held,
        "holding": dict(state.holding),
        "grip": grip,
        "events": [{"kind": k, "subject": s, **dict(d)} for k, s, d in state.events],
        "objects": _objects(state, positions),
        "items": _items(att, columns, partial),
        **logged,
        "bend": bend_degrees(snapshot, creature),
        "head_pos": head_pos,
        "mood": {"name": mood.name, "arousal": arousal, "valence": valence, "blink": mood.defensive_blink},
        "markers": list(markers),
    }


def _rounded_parts(*parts: np.ndarray | Sequence[float]) -> list[list[float | None]]:
    """Each of `parts` (vectors, or a few numbers) `rounded_all`, rounded together in one pass."""
    arrays = [np.asarray(part, dtype=np.float64).ravel() for part in parts]
    flat = rounded_all(np.concatenate(arrays))
    out, start = [], 0
    for array in arrays:
        out.append(flat[start:start + array.size])
        start += array.size
    return out


def _items(att: AttentionState, columns: list[float | None], partial: set[str]) -> list[dict[str, Any]]:
    """The attention items from their rounded columns (a_bot, a_top, familiarity, surprise, visible,
    one after the other): a_bot includes `surprise`; `visible` only for the kinds in `partial` (what is seen)."""
    n = len(att.names)
    items = []
    for name, kind, part, a_bot, a_top, fam, sur, vis in zip(
            att.names, att.kinds, att.parts, columns[:n], columns[n:2 * n], columns[2 * n:3 * n],
            columns[3 * n:4 * n], columns[4 * n:], strict=True):
        item = {"name": name, "kind": kind, "part": part or None, "a_bot": a_bot, "a_top": a_top,
                "familiarity": fam, "surprise": sur}
        if kind in partial:
            item["visible"] = vis
        items.append(item)
    return items


def _objects(state: WorldState, positions: list[float | None]) -> dict[str, list[float | None]]:
    """Where each object is (not the hand or the table), from the rounded (n, 3) positions, flat."""
    return {name: positions[3 * i:3 * i + 3]
            for i, (name, label) in enumerate(zip(state.names, state.labels, strict=True))
            if label not in ("pointer", "table")}


#: The encoder of trace lines, made once (`json.dumps` makes a new one per call when given separators).
_LINE_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False)


def write_line(handle: IO[str], line: dict[str, Any]) -> None:
    """One compact JSON line."""
    handle.write(_LINE_ENCODER.encode(line) + "\n")
