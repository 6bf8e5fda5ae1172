"""Self-repair: spotting a simulation that has gone wrong before a visitor sees garbage.

`InstabilityGuard.check` looks at each snapshot for non-finite numbers, creature parts far
from their rest places, joints spinning faster than any movement can, and apples or the hand
that have left the room.  A broken simulation is rebuilt (a fresh Runtime); an object that
merely left the room is brought back by a scene reset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.kiosk.kiosk_config import StabilityConfig
from app.kiosk.reset import InitialScene
from app.world.scene import POINTER
from app.world.state import WorldState

#: Arrays of a WorldState that must hold only finite numbers.
CHECKED = ("obj_pos", "obj_orn", "obj_vel", "obj_angvel", "link_com", "frame_pos", "lin_vel", "ang_vel",
           "ball_q", "ball_w", "hinge_q", "hinge_w", "eye_q", "pointer_target", "pointer_force")


@dataclass(frozen=True)
class Trouble:
    """What went wrong and how to repair it: 'rebuild' the runtime or 'reset' the scene."""

    kind: str    # 'non-finite', 'flung', 'joint-speed', 'object-lost'
    detail: str
    action: str  # 'rebuild' or 'reset'


class InstabilityGuard:
    """Checks snapshots against the configured bounds."""

    def __init__(self, config: StabilityConfig, initial: InitialScene) -> None:
        self.config = config
        self.initial = initial
        self._fast_ticks = 0

    def check(self, state: WorldState, resetting: bool = False) -> Trouble | None:
        """The first problem found in `state`, or None when it looks sound (while `resetting`,
        objects far away are on their way home and are not a problem)."""
        cfg = self.config
        if cfg.check_finite:
            for name in CHECKED:
                values = np.asarray(getattr(state, name), dtype=float)
                if values.size and not np.isfinite(values).all():
                    return Trouble("non-finite", f"{name} holds NaN or infinity", "rebuild")
            if any(not np.isfinite(c.force) for c in state.contacts):
                return Trouble("non-finite", "a contact force is NaN or infinite", "rebuild")
        if state.link_com.shape == self.initial.link_com.shape:
            far = float(np.max(np.linalg.norm(state.link_com - self.initial.link_com, axis=1)))
            if far > cfg.max_link_distance:
                return Trouble("flung", f"a creature part is {far:.2f} m from its rest place", "rebuild")
        speeds = [np.abs(state.hinge_w).ravel(), np.linalg.norm(state.ball_w, axis=-1).ravel()]
        fastest = float(max((np.max(s) for s in speeds if s.size), default=0.0))
        self._fast_ticks = self._fast_ticks + 1 if fastest > cfg.max_joint_speed else 0
        if self._fast_ticks >= cfg.speed_grace_ticks:
            self._fast_ticks = 0
            return Trouble("joint-speed", f"a joint turns at {fastest:.0f} rad/s", "rebuild")
        if resetting:
            return None
        for i, (name, label) in enumerate(zip(state.names, state.labels, strict=True)):
            if label == "table":
                continue
            home = self.initial.pointer if label == POINTER else self.initial.positions.get(name, self.initial.pointer)
            away = float(np.linalg.norm(state.obj_pos[i] - home))
            if away > cfg.max_object_distance:
                return Trouble("object-lost", f"{name} is {away:.1f} m from its start", "reset")
        return None

    def forget(self) -> None:
        """Clear the per-tick memory (after a repair)."""
        self._fast_ticks = 0
