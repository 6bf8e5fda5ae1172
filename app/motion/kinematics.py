"""Geometric Jacobians of the creature from its link frames (pybullet's refuses ball joints).

Every DOF is a rotation about an axis through its joint: a ball joint's three DOFs are the
child link's frame axes (pybullet's spherical joint velocities are in that frame), a hinge's
its axis, an eye's its yaw and pitch axes.  The column of DOF d for a point p on a link that
d moves is [axis_d x (p - joint_d); axis_d]; zero for links d does not move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.rotations import cross
from app.world.body import Creature
from app.world.state import WorldState


@dataclass(frozen=True)
class DofTable:
    """Per-DOF constants: the row of the link whose frame holds the axis, the axis in that
    frame, and which link rows each DOF moves.

    row (D,) link row (pybullet index + 1); axis_local (D, 3); moves (L+1, D) bool.
    """

    row: np.ndarray
    axis_local: np.ndarray
    moves: np.ndarray


def dof_table(creature: Creature) -> DofTable:
    """Build the table once per creature."""
    rows, axes = [], []
    for joint in creature.joints:
        if joint.kind == "eye":
            for link, axis in zip(joint.links, joint.axes, strict=True):
                rows.append(link + 1)
                axes.append(axis)
        else:
            for axis in joint.axes:
                rows.append(joint.links[0] + 1)
                axes.append(axis)
    nrows = len(creature.link_parent) + 1
    moves = np.zeros((nrows, len(rows)), dtype=bool)
    parent = np.concatenate([[-1], creature.link_parent + 1])  # parent row of each row
    for d, row in enumerate(rows):
        for r in range(nrows):
            a = r
            while a > 0:
                if a == row:
                    moves[r, d] = True
                    break
                a = parent[a]
    return DofTable(np.asarray(rows), np.asarray(axes, dtype=float), moves)


def dof_axes(state: WorldState, table: DofTable) -> tuple[np.ndarray, np.ndarray]:
    """World axes (D, 3) and joint positions (D, 3) of every DOF in this state."""
    rot = state.frame_rot[table.row]
    axes = np.einsum("dij,dj->di", rot, table.axis_local)
    return axes, state.frame_pos[table.row]


def jacobian(state: WorldState, table: DofTable, rows: np.ndarray, points: np.ndarray,
             axes: np.ndarray, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positional (P, 3, D) and rotational (P, 3, D) Jacobians of points (P, 3) on link rows (P,)."""
    return linear_jacobian(table, rows, points, axes, origins), rotational_jacobian(table, rows, axes)


def linear_jacobian(table: DofTable, rows: np.ndarray, points: np.ndarray, axes: np.ndarray,
                    origins: np.ndarray) -> np.ndarray:
    """Positional Jacobians (P, 3, D) of points (P, 3) on link rows (P,) (`jacobian`'s first
    half, for callers that need no rotation: the reaching palms, the limbs' weight)."""
    lever = points[:, None, :] - origins[None, :, :]            # (P, D, 3)
    lin = cross(axes[None, :, :], lever)                         # (P, D, 3)
    mask = table.moves[rows][:, :, None]                          # (P, D, 1)
    return np.where(mask, lin, 0.0).transpose(0, 2, 1)


def rotational_jacobian(table: DofTable, rows: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Rotational Jacobians (P, 3, D) of link rows (P,) (`jacobian`'s second half: the head)."""
    mask = table.moves[rows][:, :, None]                          # (P, D, 1)
    return np.where(mask, axes[None, :, :], 0.0).transpose(0, 2, 1)


def gravity_torques(state: WorldState, table: DofTable, masses: np.ndarray, g: float,
                    axes: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """Joint torques (D,) that hold every link's weight: sum over links of J_com^T m g_up.

    masses (L+1,) with the fixed waist's row at 0 (it needs no holding).  The weight is along z
    alone, so only the z row of each link's positional Jacobian is made: (axis x lever)_z."""
    lever = state.link_com[:, None, :] - origins[None, :, :]                  # (L+1, D, 3)
    lin_z = axes[None, :, 0] * lever[:, :, 1] - axes[None, :, 1] * lever[:, :, 0]
    lin_z = np.where(table.moves, lin_z, 0.0)                                 # (L+1, D)
    return (lin_z * (-g * masses)[:, None]).sum(axis=0)


def joint_velocities(state: WorldState, creature: Creature) -> np.ndarray:
    """The 44 DOF velocities (D,) in DOF order: ball joints' child-frame angular velocities,
    hinge rates, eye rates."""
    qdot = np.zeros(creature.ndof)
    balls = iter(state.ball_w)
    hinges = iter(state.hinge_w)
    eyes = iter(state.eye_w)
    for joint in creature.joints:
        source = {"ball": balls, "hinge": hinges}.get(joint.kind)
        if source is not None:
            qdot[joint.dof] = next(source)
        else:
            qdot[joint.dof] = [next(eyes), next(eyes)]
    return qdot
