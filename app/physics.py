"""The one owner of the pybullet client: a DIRECT-mode connection wrapped in a small object.

Whoever needs the simulation is handed a `Physics`; nothing reaches pybullet through a global
client.  pybullet's functions are reached as methods (``physics.getBasePositionAndOrientation``)
with this client's id bound, so code reads like pybullet's own documentation.
"""

from __future__ import annotations

import functools
import itertools
import os
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np


def _quiet_import() -> ModuleType:
    """Import pybullet without the build-time banner it writes to stderr on import."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet as module
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return module


pybullet = _quiet_import()

#: Gravity along z (m/s^2); the creature's gravity compensation uses the same number.
GRAVITY = -9.81


class Physics:
    """A pybullet DIRECT client with a fixed time step.

    Functions are bound once on first use and cached, so a call costs what pybullet's own
    call costs plus one attribute lookup.
    """

    def __init__(self, dt: float, solver_iterations: int, gravity: float = GRAVITY) -> None:
        self.dt = dt
        self.client = pybullet.connect(pybullet.DIRECT)
        if self.client < 0:
            raise RuntimeError("pybullet could not start a DIRECT-mode simulation")
        self.setPhysicsEngineParameter(
            fixedTimeStep=dt, numSolverIterations=solver_iterations, numSubSteps=0,
            deterministicOverlappingPairs=1,
        )
        self.setGravity(0.0, 0.0, gravity)
        self.gravity = gravity

    def __getattr__(self, name: str) -> Any:
        function = getattr(pybullet, name)
        if callable(function):
            function = functools.partial(function, physicsClientId=self.__dict__["client"])
        self.__dict__[name] = function
        return function

    def base_states(self, body_ids: Sequence[int]) -> np.ndarray:
        """Position (3), orientation (4, x y z w), velocity (3) and spin (3) of each body's base,
        (N, 13).  Read every control tick for every object, so written for speed: pybullet's
        own functions with the client's id passed by position, one array made from all."""
        pose, move, client = pybullet.getBasePositionAndOrientation, pybullet.getBaseVelocity, self.client
        rows = [(*pose(body, client), *move(body, client)) for body in body_ids]
        flat = itertools.chain.from_iterable(itertools.chain.from_iterable(rows))
        return np.fromiter(flat, dtype=float, count=13 * len(rows)).reshape(len(rows), 13)

    def raw(self, name: str) -> Any:
        """pybullet's own function `name`, unbound: called with this client's id (`client`) last
        by position.  For the calls of every physics step, where the keyword a bound function
        passes costs up to half a microsecond more than the call itself."""
        return getattr(pybullet, name)

    def step(self) -> None:
        """Advance the simulation by one fixed step of `dt` seconds."""
        pybullet.stepSimulation(self.client)

    def close(self) -> None:
        """Disconnect; safe to call twice."""
        if self.__dict__.get("client", -1) >= 0:
            pybullet.disconnect(physicsClientId=self.client)
            self.__dict__["client"] = -1

    def __enter__(self) -> Physics:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
