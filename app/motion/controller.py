"""The body controller: gaze, reaching and posture together, through one IK and PD torques.

Each control tick: the controllers give end-effector targets (palm positions, the head's
angular velocity, the eyes' angles); damped least squares IK over the creature's own
Jacobian turns them into joint velocities, with a null-space pull of the joint reference
towards the rest pose (posture); the reference integrates those velocities; PD torques with
gravity feed-forward pull the body towards the reference.  Because the reference is
separate from the measured pose, a push bends the body and the PD spring brings it back.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from app.config import Config
from app.mind import Decision
from app.motion.ball_kernels import advance_reference, reference_error, rotvecs
from app.motion.clearance import EdgeClearance
from app.motion.damped_least_squares import dls_velocities
from app.motion.gaze import Gaze, GazeCommand
from app.motion.grasp import Handling
from app.motion.idle import Idle
from app.motion.kinematics import dof_axes, dof_table, gravity_torques, linear_jacobian, rotational_jacobian
from app.motion.reach import Reach
from app.physics import GRAVITY
from app.rotations import dot, norm
from app.world.body import Creature
from app.world.limits import LimitSpec
from app.world.state import WorldState

ARM_PARTS = ("upper_arm", "lower_arm", "hand")
TRUNK_PARTS = ("abdomen", "chest")
HEAD_PARTS = ("neck", "head")
#: rad: the eyes' command moving less than this in a tick (0.3 deg) counts as still (fixational drift may start)
STILL_STEP = float(np.radians(0.3))


def limb_rows(creature: Creature, part: str) -> np.ndarray:
    """Link rows (into masses (L+1,), the waist at 0) of the limb `part` belongs to: from the
    first part off the trunk (waist, abdomen, chest) on its way to the waist, with every part
    beyond it; none for a trunk part.  Taking the creature by the hand holds the whole arm."""
    trunk = {"waist", *TRUNK_PARTS}
    link = creature.part_link.get(part, -1)
    if part in trunk or link < 0:
        return np.zeros(0, dtype=int)
    parent = creature.link_parent
    while creature.link_part.get(int(parent[link]), "waist") not in trunk:
        link = int(parent[link])
    rows = [link]
    for child in range(len(parent)):
        up = child
        while up >= 0 and up != link:
            up = int(parent[up])
        if up == link and child != link:
            rows.append(child)
    return np.asarray(sorted(rows), dtype=int) + 1


@dataclass(frozen=True)
class MotionReport:
    """What the controllers are doing, for traces, visual aids and the creature's look.

    eyelid: how closed the eyelids are, 0 open .. 1 closed (blinks).
    grip: how closed the (left, right) hands are: -1 fingers stretched open (a hand held out
    towards what it cannot reach) .. 0 relaxed .. 1 closed (grasps).
    """

    gaze_mode: str
    gaze_target: np.ndarray | None
    reach_targets: dict[str, np.ndarray]
    palms: dict[str, np.ndarray]
    eyelid: float = 0.0  # both eyes' lids: 0 open .. 1 closed
    grip: tuple[float, float] = (0.0, 0.0)  # (left, right) hand closing: -1 stretched, 0 relaxed .. 1 closed


def _group(name: str) -> str:
    """Joint group of a part name: 'upper_arm_left' -> 'upper_arm'."""
    return name.removesuffix("_left").removesuffix("_right")


class BodyController:
    """Holds the joint reference and the controllers' state; outputs torques and eye targets."""

    def __init__(self, creature: Creature, config: Config, rng: np.random.Generator | None = None) -> None:
        self.creature = creature
        self.config = config
        self.dt = config.physics.control_dt
        self.table = dof_table(creature)
        self.gaze = Gaze(creature, config.gaze, self.dt)
        #: Breathing, blinks, drift and weight shifts; `idle.blink(now)`, `idle.wide_open` and
        #: `idle.breath_rate` are for other code (a startle) to use.
        self.idle = Idle(config.idle, self.dt, rng if rng is not None else np.random.default_rng(config.seed))
        self.reach = Reach(creature, config.reach, tuple(config.scene.kinds), config.scene.table_top)
        self.edge = EdgeClearance(creature, config.scene, config.ik)
        self.body_joints = [j for j in creature.joints if j.kind != "eye"]
        self.ball = [j for j in self.body_joints if j.kind == "ball"]
        self.hinge = [j for j in self.body_joints if j.kind == "hinge"]
        self.ball_dofs = np.asarray([np.arange(j.dof.start, j.dof.stop) for j in self.ball])   # (B, 3)
        self.hinge_dofs = np.asarray([j.dof.start for j in self.hinge])                       # (H,)
        self.ball_ref = np.tile([0.0, 0.0, 0.0, 1.0], (len(self.ball), 1))                    # (B, 4)
        self.hinge_ref = np.zeros(len(self.hinge))                                            # (H,)
        ball_index = {j.name: i for i, j in enumerate(self.ball)}
        self.chest_index, self.abdomen_index = ball_index["chest"], ball_index["abdomen"]
        self._posture = (0.0, 0.0)
        hinge_index = {j.name: i for i, j in enumerate(self.hinge)}
        self.output_order = [(j.kind == "ball", ball_index.get(j.name, hinge_index.get(j.name, 0)))
                             for j in self.body_joints]
        self.masses = np.concatenate([[0.0], creature.link_mass])
        self.inertia = np.zeros(creature.ndof)  # (D,) each DOF's child link's own inertia about its axis
        self.kp, self.kd = self._gains()
        by_name = {p.name: p for p in creature.parts}
        self.ball_swing = np.radians([by_name[j.name].swing_deg for j in self.ball])
        self.ball_twist = np.radians([by_name[j.name].twist_deg for j in self.ball])
        twist_axes = np.asarray([by_name[j.name].twist_axis for j in self.ball], dtype=float)
        self.twist_axes = twist_axes / np.linalg.norm(twist_axes, axis=1, keepdims=True)
        self.hinge_range = np.radians([by_name[j.name].range_deg for j in self.hinge]).reshape(-1, 2)
        ndof = creature.ndof
        self.eye_dofs = np.zeros(ndof, dtype=bool)
        for j in creature.joints:
            if j.kind == "eye":
                self.eye_dofs[j.dof] = True
        self.arm_weight = {h: self._weights(h) for h in ("left", "right")}
        #: A palm carrying something moves by its arm alone: the trunk bending back to bring an
        #: apple to the mouth would carry the mouth away with it.
        self.arm_only = {h: self._mask(lambda n, h=h: _group(n) in ARM_PARTS and n.endswith(h))
                         for h in ("left", "right")}
        #: Extra reference rotation (B, 3) rotation vectors per ball joint, held over the IK's
        #: reference (the feelings' drawing back); not integrated, so it goes when set to zero.
        self.lean = np.zeros((len(self.ball), 3))
        self.lean_rows = [i for i, j in enumerate(self.ball) if _group(j.name) in (*TRUNK_PARTS, "neck")]
        #: The trunk's lean towards a target out of reach that a hand is held out to (rotation
        #: vectors (B, 3), on top of `lean`), eased in and out with the fingers' opening.
        self.toward = np.zeros((len(self.ball), 3))
        self.trunk_rows = [i for i, j in enumerate(self.ball) if _group(j.name) in TRUNK_PARTS]
        self.head_mask = self._mask(lambda name: _group(name) in HEAD_PARTS)
        self.head_row = creature.part_link["head"] + 1
        self._head_rows = np.asarray([self.head_row])
        #: Per body part, the link rows of its limb (`limb_rows`): the weight a held limb relaxes.
        self.limbs = {p.name: limb_rows(creature, p.name) for p in creature.parts}

    def _mask(self, pick: object) -> np.ndarray:
        mask = np.zeros(self.creature.ndof)
        for j in self.body_joints:
            if pick(j.name):  # type: ignore[operator]
                mask[j.dof] = 1.0
        return mask

    def _weights(self, hand: str) -> np.ndarray:
        """IK column weights (D,) of a reaching palm: its arm's DOFs 1, the trunk's bend
        `ik.trunk_weight`, the trunk's turn about its long axis (its twist axis) `ik.trunk_twist_weight`."""
        ik = self.config.ik
        weights = self._mask(lambda n: _group(n) in ARM_PARTS and n.endswith(hand))
        twist_axis = {p.name: np.asarray(p.twist_axis, dtype=float) for p in self.creature.parts}
        for j in self.body_joints:
            if _group(j.name) in TRUNK_PARTS:
                along = twist_axis[j.name] / norm(twist_axis[j.name])
                for k, axis in enumerate(j.axes):
                    share = float(dot(axis, along)) ** 2  # 1 for the DOF about the long axis, 0 across
                    weights[j.dof.start + k] = ik.trunk_weight + share * (ik.trunk_twist_weight - ik.trunk_weight)
        return weights

    def _gains(self) -> tuple[np.ndarray, np.ndarray]:
        """PD gains per DOF: each DOF's rest inertia about its own axis (subtree as one rigid
        body) times its joint's natural frequency squared, so every joint rings alike; the damping
        of a joint `actuation.damp_at_largest` names is its largest DOF's for all three."""
        cr, act = self.creature, self.config.actuation
        com = np.zeros((len(self.masses), 3))
        inertia = np.zeros((len(self.masses), 3))
        inertia[1:] = cr.link_inertia
        for part in cr.parts:
            com[cr.part_link[part.name] + 1] = part.com()
        at = {p.name: np.asarray(p.at) for p in cr.parts}
        kp = np.zeros(cr.ndof)
        kd = np.zeros(cr.ndof)
        for j in self.body_joints:
            omega = 2.0 * np.pi * act.frequency_hz[_group(j.name)]
            for k, axis in enumerate(j.axes):
                d = j.dof.start + k
                moved = self.table.moves[:, d]
                lever = com[moved] - at[j.name]
                off_axis = np.sum(lever**2, axis=1) - dot(lever, axis) ** 2
                about = float(np.sum(self.masses[moved] * off_axis + dot(inertia[moved], axis**2)))
                own = self.table.row[d]  # the child link alone: what a limit spring may meet when
                self.inertia[d] = float(  # the joints beyond it are free (articulated inertia)
                    self.masses[own] * off_axis[np.flatnonzero(moved) == own][0] + dot(inertia[own], axis**2))
                kp[d] = about * omega**2
                kd[d] = 2.0 * act.damping_ratio * about * omega
            if _group(j.name) in act.damp_at_largest:  # pybullet damps a ball joint's three DOFs alike
                kd[j.dof] = np.max(kd[j.dof])
        return kp, kd

    # ------------------------------------------------------------------------------------
    def update(self, t: float, state: WorldState, decision: Decision,
               handling: Handling | None = None) -> tuple[list[list[float]], GazeCommand, MotionReport]:
        """One control tick: torques per pybullet joint, the eye command, and a report.
        `handling` (the grasp controller's) overrides the gaze target and the holding palms' paths."""
        axes, origins = dof_axes(state, self.table)
        look_at = decision.target if decision.look else None
        if handling is not None and handling.look is not None:
            look_at = handling.look
        gaze = self.gaze.update(t, state, look_at)
        still = float(np.abs(gaze.rates).max()) * self.dt < STILL_STEP
        idle = self.idle.update(t, self.gaze.started_deg, gaze.mode == "pursuit" and still)
        gaze = replace(gaze, angles=gaze.angles + idle.eye_offset)
        self._posture = (idle.breath, idle.sway)
        reaching = self.reach.update(t, state, decision.target if decision.reach else None,
                                     decision.target_size)
        # The hands on their way to what it reaches for (or held out towards it): the ones whose
        # forearm swings forward over the table's edge.  Hands resting, carrying or led are left be.
        outward = tuple(h for h in reaching if handling is None or h not in handling.goals)
        if handling is not None and handling.goals:
            reaching = {**reaching, **handling.goals}
        palms = self.reach.palms(state)

        rows: list[np.ndarray] = []
        errors: list[np.ndarray] = []
        # A reaching arm's segments near the table's edge are lifted over it by the arm's own joints
        # (app/motion/clearance.py); while one is, its palm moves by its arm alone too, faded with the
        # lift: a palm free to use the trunk would lean it in, carrying the forearm back onto the edge
        # or twisting the trunk.
        edge = self.edge.rows(state, outward)
        lifting = {h: max((w for e, w in zip(edge.hands, edge.weight, strict=True) if e == h), default=0.0)
                   for h in ("left", "right")}
        if len(edge.rows):
            lin = linear_jacobian(self.table, edge.rows, edge.points, axes, origins)
            masks = np.asarray([self.arm_only[h] for h in edge.hands])
            rows.append(edge.weight[:, None] * np.einsum("pi,pid->pd", edge.away, lin) * masks)
            errors.append(edge.weight * edge.speed)
        if reaching:
            hand_rows = np.asarray([self.reach.palm_rows[h] for h in reaching])
            points = np.asarray([palms[h] for h in reaching])
            lin = linear_jacobian(self.table, hand_rows, points, axes, origins)
            for k, hand in enumerate(reaching):
                want, velocity, _ = reaching[hand]
                # A palm carrying something, or held out towards what it cannot reach, moves by its
                # arm alone (a held-out hand would otherwise bend the trunk further and further).
                carried = (handling is not None and hand in handling.goals) or hand in self.reach.gesturing
                alone = 1.0 if carried else lifting[hand]
                weights = self.arm_only[hand] * alone + self.arm_weight[hand] * (1.0 - alone)
                rows.append(lin[k] * weights)
                errors.append(velocity + self.config.ik.task_gain * (want - palms[hand]))
        if gaze.head_omega is not None:
            rot = rotational_jacobian(self.table, self._head_rows, axes)
            rows.append(rot[0] * self.head_mask)
            errors.append(gaze.head_omega)
        rest_pull = self._rest_error() * -self.config.ik.null_space_gain
        if rows:
            jac = np.concatenate(rows, axis=0)
            err = np.concatenate(errors)
            qdot = dls_velocities(jac, err, rest_pull, self.config.ik.damping**2)
        else:
            qdot = rest_pull
        qdot[self.eye_dofs] = 0.0
        step = qdot * self.dt
        limit = np.radians(self.config.ik.max_step_deg)
        biggest = float(np.abs(step).max()) if len(step) else 0.0
        if biggest > limit:
            step *= limit / biggest
        self._integrate(step, state)
        torques = self._torques(state, step / self.dt, axes, origins)
        grip = handling.grip if handling is not None else (0.0, 0.0)
        stretched = self.reach.open_hands(t)  # a hand held out towards what it cannot reach opens
        self._lean_towards(max(stretched.values()))
        grip = tuple(g if g > 0.0 or stretched[h] <= 0.0 else -stretched[h]  # type: ignore[assignment]
                     for g, h in zip(grip, ("left", "right"), strict=True))
        report = MotionReport(gaze.mode, look_at, {h: reaching[h][2] for h in reaching}, palms,
                              eyelid=idle.eyelid, grip=grip)
        return torques, gaze, report

    def _lean_towards(self, share: float) -> None:
        """Lean the trunk (abdomen and chest) forwards by `reach.gesture_lean_deg` each, times
        `share` (0..1: how far the hand held out has opened), towards the side of the hand held out."""
        self.toward[:] = 0.0
        if share <= 0.0 or not self.reach.gesturing:
            return
        side = 1.0 if "left" in self.reach.gesturing else -1.0
        angle = np.radians(self.config.reach.gesture_lean_deg) * share
        self.toward[self.trunk_rows, 1] = angle           # forwards (+x)
        self.toward[self.trunk_rows, 0] = -0.5 * side * angle  # and a little to that side (+y for the left)

    def set_lean(self, degrees: float) -> None:
        """Draw trunk and neck back (towards -x) by `degrees` each; 0 stands straight again."""
        self.lean[:] = 0.0
        self.lean[self.lean_rows, 1] = -np.radians(degrees)

    def joint_damping(self) -> dict[int, float]:
        """Per pybullet joint, the PD's damping (N m s/rad), which pybullet applies inside
        every physics step: damping held over a 20 ms control tick would be unstable.  pybullet
        takes one value for all three DOFs of a ball joint: the smallest of their rates, or for the
        joints `actuation.damp_at_largest` names the largest (`_gains` then gives every DOF of
        the joint that rate, so the reference velocity's feed-forward meets the damping it cancels)."""
        return {j.links[0]: float(np.min(self.kd[j.dof])) for j in self.body_joints}

    def joint_limits(self, physics_dt: float) -> LimitSpec:
        """The limit springs of every body joint: `actuation.limit_stiffness`, capped per joint
        at the stiffness its smallest inertia holds stably with the torque held for
        `limit_every_steps` steps (natural frequency times that time below 0.3), damped at
        `limit_damping_ratio`."""
        act = self.config.actuation
        held = physics_dt * act.limit_every_steps
        def spring(dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            inertia = self.inertia[dofs].reshape(len(dofs), -1).min(axis=1)
            stiffness = np.minimum(act.limit_stiffness, inertia * (0.3 / held) ** 2)
            return stiffness, 2.0 * act.limit_damping_ratio * np.sqrt(stiffness * inertia)
        ball_k, ball_c = spring(self.ball_dofs)
        hinge_k, hinge_c = spring(self.hinge_dofs)
        return LimitSpec(self.twist_axes, self.ball_swing, self.ball_twist, ball_k, ball_c,
                         self.hinge_range[:, 0].copy(), self.hinge_range[:, 1].copy(), hinge_k, hinge_c,
                         float(np.radians(act.limit_soft_deg)))

    def _carried(self, state: WorldState) -> np.ndarray:
        """The link masses (L+1,) the joints hold up: all of them, but of a limb the visitor holds
        (`WorldState.held` a body part) only 1 - `hands.led_relax` of each: it relaxes into the
        visitor's hand, which bears the rest (a haptic device's user feels it)."""
        rows = self.limbs.get(state.held or "")
        relax = self.config.hands.led_relax
        if rows is None or not len(rows) or relax <= 0.0:
            return self.masses
        masses = self.masses.copy()
        masses[rows] *= 1.0 - relax
        return masses

    def _rest_error(self) -> np.ndarray:
        """Per-DOF displacement of the reference from rest (rotation vectors, angles)."""
        err = np.zeros(self.creature.ndof)
        err[self.ball_dofs] = rotvecs(self.ball_ref)
        err[self.hinge_dofs] = self.hinge_ref
        return err

    def _integrate(self, step: np.ndarray, state: WorldState) -> None:
        """Advance the reference by the IK step, within joint limits and near the measured pose."""
        max_lead = np.radians(self.config.ik.max_lead_deg)
        self.ball_ref = advance_reference(self.ball_ref, step[self.ball_dofs], state.ball_q, self.twist_axes,
                                          self.ball_swing, self.ball_twist, float(max_lead))
        hinge = np.clip(self.hinge_ref + step[self.hinge_dofs], self.hinge_range[:, 0], self.hinge_range[:, 1])
        self.hinge_ref = np.clip(hinge, state.hinge_q - max_lead, state.hinge_q + max_lead)

    def _torques(self, state: WorldState, qdot_ref: np.ndarray, axes: np.ndarray,
                 origins: np.ndarray) -> list[list[float]]:
        """PD spring towards the reference, the reference velocity's damping feed-forward and
        gravity feed-forward, per body joint (the -kd * qdot part acts inside the physics step)."""
        act = self.config.actuation
        feed = self.kd * qdot_ref
        feed += act.gravity_compensation * gravity_torques(state, self.table, self._carried(state), GRAVITY,
                                                           axes, origins)
        b, h = self.ball_dofs, self.hinge_dofs
        lean = self.lean + self.toward
        ball_error = reference_error(state.ball_q, self.ball_ref, lean, bool(lean.any()))
        breath, sway = self._posture  # idle life: the chest lifts with a breath, the weight shifts
        ball_error[self.chest_index, 1] -= breath
        ball_error[self.abdomen_index, 1] += 0.5 * breath
        ball_error[self.abdomen_index, 0] += sway
        ball = np.clip(self.kp[b] * ball_error + feed[b], -act.max_torque, act.max_torque).tolist()
        hinge = np.clip(self.kp[h] * (self.hinge_ref - state.hinge_q) + feed[h],
                        -act.max_torque, act.max_torque).tolist()
        return [ball[i] if is_ball else [hinge[i]] for is_ball, i in self.output_order]
