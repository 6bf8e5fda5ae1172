"""The creature's look beyond its pose: lids, brows, mouth and hands, from plain numbers.

`face_expression(lid, arousal, valence)` turns a blink and a mood into the face's shape;
`look_of(thought)` reads what the creature is doing (a tick's `Thought`) into a
`CreatureLook` the renderer draws.  Kept free of OpenGL so the core can build looks anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


def _clip(x: float, lo: float = 0.0, hi: float = 1.0) -> float:
    return float(min(max(x, lo), hi))


@dataclass(frozen=True)
class FaceExpression:
    """The face's shape.

    upper_lid, lower_lid: how far each lid has closed over the eye, 0 open .. 1 closed.
    brow_raise: brows up (+) or down (-), metres.
    brow_tilt: inner ends of the brows up (+, worried) or down (-, cross), radians.
    mouth_curve: corners up (+1, a smile) .. down (-1, a frown).
    mouth_open: 0 closed .. 1 wide open.
    """

    upper_lid: float = 0.0
    lower_lid: float = 0.0
    brow_raise: float = 0.0
    brow_tilt: float = 0.0
    mouth_curve: float = 0.45
    mouth_open: float = 0.0


#: A calm, friendly resting face: a slight smile (mouth_curve at neutral mood).
RESTING_SMILE = 0.45
#: How far the brows move with arousal (m): 4 mm reads from across the table on a 9 cm head.
BROW_TRAVEL = 0.004
#: Low arousal lets the upper lids droop this far (sleepy); a blink closes them whatever the mood.
SLEEPY_LID = 0.3
#: Pleasure pushes the lower lids up this far (a smile reaches the eyes).
SMILE_SQUINT = 0.25


def face_expression(lid: float, arousal: float = 0.0, valence: float = 0.0) -> FaceExpression:
    """The face for a lid closure `lid` (0 open .. 1 closed) and a mood: `arousal` and `valence`
    in [-1, 1] (calm .. excited, displeased .. pleased)."""
    lid, arousal, valence = _clip(lid), _clip(arousal, -1.0, 1.0), _clip(valence, -1.0, 1.0)
    upper = _clip(lid + SLEEPY_LID * max(-arousal, 0.0) * (1.0 - lid))
    lower = _clip(lid + SMILE_SQUINT * max(valence, 0.0) * (1.0 - lid))
    # Sad (displeased, calm): inner ends up; cross (displeased, excited): inner ends down.
    tilt = 0.35 * max(-valence, 0.0) * (0.5 - arousal) / 1.5
    return FaceExpression(upper_lid=upper, lower_lid=lower, brow_raise=BROW_TRAVEL * arousal, brow_tilt=tilt,
                          mouth_curve=RESTING_SMILE + (1.0 - RESTING_SMILE) * valence if valence >= 0.0
                          else RESTING_SMILE + (1.0 + RESTING_SMILE) * valence,
                          mouth_open=_clip(0.6 * max(arousal, 0.0) * (0.5 + 0.5 * max(valence, 0.0))))


@dataclass(frozen=True)
class CreatureLook:
    """What the renderer draws besides the pose: the face and how closed each hand is (0..1)."""

    face: FaceExpression = FaceExpression()
    grip: tuple[float, float] = (0.0, 0.0)


def mood_of(thought: Any) -> tuple[float, float]:
    """(arousal, valence) for the face, from the tick's mood (`app/feelings.py`): arousal 0 calm ..
    1 alarmed (raised brows, an open mouth), valence -1 unpleasant .. 1 pleasant (the mouth's curve)."""
    mood = thought.mood
    return float(mood.arousal), float(mood.valence)


def look_of(thought: Any) -> CreatureLook:
    """The look of one tick's `Thought`: its motion report's eyelid and grip, and its mood."""
    motion = thought.motion
    arousal, valence = mood_of(thought)
    left, right = motion.grip
    return CreatureLook(face_expression(float(motion.eyelid), arousal, valence), (_clip(left), _clip(right)))
