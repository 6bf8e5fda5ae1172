"""The one owner of time: fixed physics steps, control ticks every `control_steps` steps.

`Runtime` builds the physics client, the world and the agent, and is the only caller of
`physics.step()`.  Inputs (a scenario, a mouse, a device) are `Driver`s called once per
control tick before the physics advances; everyone else reads `snapshot`.  `advance` turns
wall time into whole control ticks with a catch-up cap, for windows; `advance_steps` turns it
into single physics steps (the same steps and ticks, in finer chunks), for a device loop that
needs the hand's state fresh every millisecond.  Whoever must see every tick (a study's
log) adds a callable to `on_tick`; it gets each new snapshot, however the ticks were run.
Stopping is the runtime's own state: after `halt` (a protocol's end, a quit, an error in a
tick) no further step runs, whichever of `step`, `tick`, `advance` or `advance_steps` is asked.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from app.agent import Agent, MotorCommand, Thought
from app.config import Config, ObjectSpec
from app.physics import Physics
from app.world.body import BodySpec, load_body_spec
from app.world.restock import Restock
from app.world.scene import World
from app.world.sight import RayCaster
from app.world.state import WorldState


class Clock:
    """Simulated time as a whole number of physics steps (never the wall clock)."""

    def __init__(self, dt: float, control_steps: int) -> None:
        if control_steps < 1 or int(control_steps) != control_steps:
            raise ValueError("the control period must be a whole number of physics steps")
        self.dt = dt
        self.control_steps = control_steps
        self.step = 0

    @property
    def t(self) -> float:
        """Seconds since the start."""
        return self.step * self.dt

    @property
    def control_dt(self) -> float:
        """Seconds per control tick."""
        return self.dt * self.control_steps


class Driver(Protocol):
    """Feeds input into the world once per control tick, at simulated time t."""

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Move the hand, apply due events; return dotted config keys to change now."""
        ...


class NoInput:
    """The null driver: nobody is at the exhibit."""

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Do nothing."""
        return {}


@dataclass(frozen=True)
class Snapshot:
    """The latest world state and what the creature made of it: what renderers read."""

    state: WorldState
    thought: Thought


class Runtime:
    """Physics, world and agent, advanced in fixed steps by one clock."""

    def __init__(self, config: Config, objects: Sequence[ObjectSpec] | None = None,
                 driver: Driver | None = None, body: BodySpec | None = None) -> None:
        self.config = config
        self.clock = Clock(config.physics.dt, config.physics.control_steps)
        self.rng = np.random.default_rng(config.seed)
        self.physics = Physics(config.physics.dt, config.physics.solver_iterations)
        self.world = World(self.physics, config, body or load_body_spec(), objects)
        # Idle life draws from a child of the one generator: seeded by it, without taking
        # numbers from the stream the input drivers draw from.
        self.agent = Agent(self.world.creature, config, self.rng.spawn(1)[0],
                           RayCaster(self.physics, self.world))
        self.restock = Restock(self.world)
        self.world.set_joint_damping(self.agent.body.joint_damping())
        self.world.set_joint_limits(self.agent.body.joint_limits(config.physics.dt))
        self.driver: Driver = driver or NoInput()
        self.on_tick: list[Callable[[Snapshot], None]] = []
        self._wall_debt = 0.0
        self._period_open = False  # the driver has run for the control period under way
        self.halted: str | None = None  # why the runtime stopped for good, once it has
        self.snapshot = self._think()

    def halt(self, reason: str) -> None:
        """Stop for good: no physics step runs after this (the first reason is kept)."""
        if self.halted is None:
            self.halted = reason

    def _think(self) -> Snapshot:
        self.restock.update(self.clock.t, self.world)
        self.world.settle_tug(self.clock.control_dt)
        self.world.settle_collisions()
        state = self.world.read_state(self.clock.t, self.clock.step)
        if self.world.remove_strays(state):  # objects that left the world are not sensed or logged
            state = self.world.read_state(self.clock.t, self.clock.step)
        thought, command = self.agent.tick(state)
        self.world.set_torques(command.torques)
        self.world.set_eye_targets(command.eye_angles, command.eye_rates)
        self._act(command)
        return Snapshot(state, thought)

    def _act(self, command: MotorCommand) -> None:
        """Carry out the hands' actions (grasps, grips, releases, bites) in the world."""
        world = self.world
        for action in command.hand_actions:
            if action.kind == "grasp" and action.hand and action.name:
                world.hand_grasp(action.hand, action.name, action.value)
            elif action.kind == "grip" and action.hand:
                world.hand_grip(action.hand, action.value)
            elif action.kind == "release" and action.hand:
                world.hand_release(action.hand)
            elif action.kind == "bite" and action.name in world.object_names:
                world.bite(action.name, action.value)
            elif action.kind == "eat" and action.name in world.object_names:
                world.eat(action.name)

    def tick(self) -> Snapshot:
        """One control period: input, `control_steps` physics steps, then senses to motion
        (after `step` calls, the rest of the period under way); nothing once halted."""
        while self.halted is None and not self.step():
            pass
        return self.snapshot

    def step(self) -> bool:
        """One physics step: the driver first when a control period starts, senses to motion when
        it ends.  Any mix of `step` and `tick` runs the same sequence; True when a tick completed.
        Once halted it does nothing and returns False; an error in a step halts the runtime."""
        if self.halted is not None:
            return False
        try:
            return self._step()
        except BaseException as error:
            self.halt(f"error: {type(error).__name__}: {error}")
            raise

    def _step(self) -> bool:
        clock = self.clock
        if not self._period_open:
            changes = self.driver.before_tick(clock.t, self.world, self.rng)
            if changes:
                self.reconfigure(changes, f"setting at t={clock.t:.3f}")
            self._period_open = True
        self.world.before_step()
        self.physics.step()
        clock.step += 1
        if clock.step % clock.control_steps:
            return False
        self._period_open = False
        self.snapshot = self._think()
        for observer in self.on_tick:
            observer(self.snapshot)
        return True

    def reconfigure(self, changes: Mapping[str, Any], source: str) -> None:
        """Change tuning keys live (attention, mind, gaze, reach, vision, touch)."""
        self.config = self.config.with_overrides(changes, source)
        self.world.config = self.config
        self.agent.reconfigure(self.config)

    def advance(self, wall_seconds: float) -> int:
        """Run as many control ticks as `wall_seconds` of real time owe, at most the cap;
        returns how many ran.  Time beyond the cap is dropped, not run in slow motion later."""
        self._wall_debt += max(wall_seconds, 0.0)
        cap = max(1, self.config.physics.max_catch_up_steps // self.clock.control_steps)
        ticks = min(int(self._wall_debt / self.clock.control_dt), cap)
        self._wall_debt = min(self._wall_debt - ticks * self.clock.control_dt, self.clock.control_dt)
        done = 0
        for _ in range(ticks):
            if self.halted is not None:
                break
            self.tick()
            done += 1
        return done

    def advance_steps(self, wall_seconds: float) -> int:
        """Run the physics steps `wall_seconds` of real time owe, one `step` at a time, with the
        catch-up cap of `advance` (in steps); returns the control ticks completed.  Called every
        fraction of a millisecond, it keeps simulated time within a step of the wall clock."""
        clock = self.clock
        self._wall_debt += max(wall_seconds, 0.0)
        cap = max(clock.control_steps, self.config.physics.max_catch_up_steps)
        steps = min(int(self._wall_debt / clock.dt + 1e-9), cap)
        self._wall_debt = min(self._wall_debt - steps * clock.dt, clock.control_dt)
        ticks = 0
        for _ in range(steps):
            if self.halted is not None:
                break
            ticks += self.step()
        return ticks

    def next_step_in(self, steps: int = 1) -> float:
        """Wall seconds until `advance_steps` owes `steps` physics steps (the next chunk to run)."""
        return max(steps * self.clock.dt - self._wall_debt, 0.0)

    def close(self) -> None:
        """Release the physics client."""
        self.physics.close()
