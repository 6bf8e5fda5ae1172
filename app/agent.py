"""The creature's mind-body loop for one control tick: senses -> attention -> mind -> motion.

Data flows one way: a WorldState in, a `Thought` (everything the creature perceived and
decided, for traces, logs and visual aids) and motor commands out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.attention import Attention, AttentionState
from app.config import Config
from app.mind import Decision, Mind
from app.motion.controller import BodyController, MotionReport
from app.motion.gaze import GazeCommand
from app.rotations import angle_between
from app.senses.touch import TouchPercept, feel
from app.senses.vision import LineOfSight, Vision, VisualPercept
from app.world.body import Creature
from app.world.state import WorldState


@dataclass(frozen=True)
class Thought:
    """One tick of the creature's inner life."""

    t: float
    visual: VisualPercept
    touch: TouchPercept
    attention: AttentionState
    decision: Decision
    gaze: GazeCommand
    motion: MotionReport
    gaze_error_deg: float | None  # angle from the eyes' gaze to the focus


@dataclass(frozen=True)
class MotorCommand:
    """What the world is told to do until the next tick."""

    torques: list[list[float]]
    eye_angles: np.ndarray  # (4,)
    eye_rates: np.ndarray   # (4,)


class Agent:
    """Runs the creature's senses, attention, character AI and controllers."""

    def __init__(self, creature: Creature, config: Config, sight: LineOfSight | None = None) -> None:
        self.creature = creature
        self.config = config
        self.vision = Vision(creature, config.vision, sight)
        self.attention = Attention(config.attention, config.memory, config.scene)
        self.mind = Mind(config.mind, config.attention)
        self.body = BodyController(creature, config)

    def reconfigure(self, config: Config) -> None:
        """Take new tuning values; controller state (saccades, reach plans) carries on.
        PD gains stay those of the start (they follow from the body, not from tuning)."""
        self.config = config
        self.vision.config = config.vision
        self.attention.reconfigure(config.attention, config.memory)
        self.mind = Mind(config.mind, config.attention)
        self.body.config = config
        self.body.gaze.config = config.gaze
        self.body.reach.config = config.reach

    def tick(self, state: WorldState) -> tuple[Thought, MotorCommand]:
        """Perceive the state, choose a focus and rules, and compute the motor command."""
        visual = self.vision.see(state)
        touch = feel(state, self.creature, self.config.touch)
        attention = self.attention.update(state.t, visual, touch, self.mind.interests)
        decision = self.mind.decide(attention)
        torques, gaze, report = self.body.update(state.t, state, decision)
        error = None
        if decision.target is not None:
            error = float(np.degrees(angle_between(visual.eyes.gaze, decision.target - visual.eyes.position)))
        thought = Thought(state.t, visual, touch, attention, decision, gaze, report, error)
        return thought, MotorCommand(torques, gaze.angles, gaze.rates)
