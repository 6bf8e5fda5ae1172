"""The creature's mind-body loop for one control tick: senses -> attention -> mind -> motion.

Data flows one way: a WorldState in, a `Thought` (everything the creature perceived and
decided, for traces, logs and visual aids) and motor commands out.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from app.appetite import Appetite
from app.attention import Attention, AttentionState
from app.config import Config
from app.feelings import CALM, Feelings, Mood
from app.mind import Decision, Mind
from app.motion.controller import BodyController, MotionReport
from app.motion.gaze import GazeCommand
from app.motion.grasp import HandAction, Hands
from app.rotations import angle_between
from app.senses.items import Percept, Sensor
from app.senses.registry import senses
from app.senses.touch import TOUCH, TouchPercept
from app.senses.vision import VISUAL, LineOfSight, VisualPercept
from app.world.body import Creature
from app.world.state import WorldState


@dataclass(frozen=True)
class Thought:
    """One tick of the creature's inner life; `percepts` holds every registered sense's percept,
    kind -> percept, in the registry's order."""

    t: float
    percepts: Mapping[str, Percept]
    attention: AttentionState
    decision: Decision
    gaze: GazeCommand
    motion: MotionReport
    gaze_error_deg: float | None  # angle from the eyes' gaze to the focus
    mood: Mood = CALM             # how it feels: the face (lids, blink) and breathing read this

    @property
    def visual(self) -> VisualPercept:
        """What it saw (Eq. 1)."""
        return seen_and_felt(self.percepts)[0]

    @property
    def touch(self) -> TouchPercept:
        """What it felt (Eq. 2)."""
        return seen_and_felt(self.percepts)[1]


def seen_and_felt(percepts: Mapping[str, Percept]) -> tuple[VisualPercept, TouchPercept]:
    """The percepts of vision and touch, the senses the creature's eyes, feelings and appetite read."""
    visual, touch = percepts[VISUAL], percepts[TOUCH]
    assert isinstance(visual, VisualPercept) and isinstance(touch, TouchPercept)
    return visual, touch


@dataclass(frozen=True)
class MotorCommand:
    """What the world is told to do until the next tick."""

    torques: list[list[float]]
    eye_angles: np.ndarray  # (4,)
    eye_rates: np.ndarray   # (4,)
    hand_actions: tuple[HandAction, ...] = ()  # grasps, grips, releases, bites for the world


class Agent:
    """Runs the creature's senses, attention, character AI and controllers."""

    def __init__(self, creature: Creature, config: Config, rng: np.random.Generator | None = None,
                 sight: LineOfSight | None = None) -> None:
        self.creature = creature
        self.config = config
        #: kind -> sensor, one per sense registered when the agent is built (`app/senses/registry.py`)
        self.sensors: dict[str, Sensor] = {sense.kind: sense.sensor(creature, config, sight) for sense in senses()}
        self.attention = Attention(config.attention, config.memory, config.scene)
        self.mind = Mind(config.mind, config.attention)
        self.body = BodyController(creature, config, rng)
        self.hands = Hands(creature, config)
        self.appetite = Appetite(config)
        self.feelings = Feelings(config.feelings)

    def reconfigure(self, config: Config) -> None:
        """Take new tuning values; controller state (saccades, reach plans) carries on.
        PD gains stay those of the start (they follow from the body, not from tuning)."""
        self.config = config
        for sensor in self.sensors.values():
            sensor.reconfigure(config)
        self.attention.reconfigure(config.attention, config.memory)
        self.mind = Mind(config.mind, config.attention)
        self.body.config = config
        self.body.gaze.config = config.gaze
        self.body.reach.config = config.reach
        self.hands.config = config
        self.appetite.config = config
        self.feelings.config = config.feelings
        self.body.idle.config = config.idle

    def _feel_in_the_face(self, t: float, mood: Mood) -> None:
        """The mood's asks of idle life: a defensive blink now, lids raised by fright (a narrowing
        is not drawn), breathing quickened."""
        idle = self.body.idle
        if mood.defensive_blink:
            idle.blink(t, defensive=True)
        idle.wide_open = max(mood.lid_bias, 0.0)
        idle.breath_rate = self.config.idle.breath_rate * mood.breath_rate_scale

    def sense(self, state: WorldState) -> dict[str, Percept]:
        """Every sense's percept of the state, kind -> percept, in the registry's order."""
        return {kind: sensor.sense(state) for kind, sensor in self.sensors.items()}

    def tick(self, state: WorldState) -> tuple[Thought, MotorCommand]:
        """Perceive the state, choose a focus and rules, and compute the motor command."""
        percepts = self.sense(state)
        self.appetite.notice(state)
        interests = self.appetite.interests(self.mind.interests, state.t)
        attention = self.attention.update(state.t, percepts, interests)
        visual, touch = seen_and_felt(percepts)
        decision = self.mind.decide(attention)
        mood = self.feelings.update(state, visual, touch, attention)
        if mood.pusher is not None and mood.pusher in visual.names:
            # Frightened: its attention stays on whoever pushed it, and it does not reach for them.
            k = visual.names.index(mood.pusher)
            decision = replace(decision, look=True, reach=False, focus=mood.pusher, focus_kind="visual",
                               focus_part=None, target=visual.pos[k].copy(), target_size=float(visual.radius[k]))
        self.body.set_lean(mood.lean_deg)
        self.body.reach.speed = self.hands.speed = mood.reach_speed
        self._feel_in_the_face(state.t, mood)
        if self.config.hands.grasp:
            decision = self.appetite.offered(decision, visual, self.hands.mouth(state)[0], state.t)
        palms = self.body.reach.palms(state)
        handling = self.hands.update(state.t, state, decision, palms)
        moving = decision
        if handling.item is not None and handling.item == decision.focus:
            moving = replace(decision, reach=False)  # the handling carries it; the free hand stays out
        elif self.hands.put_down_lately(decision.focus, state.t):
            # What it has just put down it leaves be (looked at, not reached for): a paw was held out
            # to it, not taking it, from the release to the end of two_hands_put_down (4 s), and
            # where the paw touched it, it pushed it along the table.
            moving = replace(decision, reach=False)
        # How much it wants what it reaches for: only a strong want gets a hand held out when out of reach.
        wanted = [a for n, a in zip(attention.names, attention.a_top, strict=True) if n == moving.focus]
        self.body.reach.want = float(max(wanted)) if wanted and moving.reach else 0.0
        torques, gaze, report = self.body.update(state.t, state, moving, handling)
        error = None
        if decision.target is not None:
            error = float(np.degrees(angle_between(visual.eyes.gaze, decision.target - visual.eyes.position)))
        thought = Thought(state.t, percepts, attention, decision, gaze, report, error, mood)
        return thought, MotorCommand(torques, gaze.angles, gaze.rates, handling.actions)
