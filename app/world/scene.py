"""The simulated world: the creature on its stand, the table, the apples and the player's hand.

`World` owns every pybullet body.  Inputs reach it as the hand's target (`set_pointer_target`),
grasps, spawns and removals; the motion layer reaches it as joint torques and eye servo
targets.  Once per physics step the runtime calls `before_step`, which applies the hand's
spring-damper coupling and re-applies the held joint torques (pybullet clears them after
each step).  Once per control tick it calls `read_state`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.config import Config, ObjectSpec, SceneConfig
from app.physics import Physics
from app.rotations import quat_to_matrix
from app.world.body import BodySpec, Creature, Shape, build_creature
from app.world.state import ContactReading, WorldState

POINTER = "pointer"
#: Rotational inertia of the hand (kg m^2): an apple of 0.2 kg held 8 cm off its centre turns it
#: by under a degree a second against its angular damping; the hand is a handle, not a ball.
HAND_SPIN_INERTIA = 100.0
#: Width of the table's rim (m): a lip a visitor reads as a tray's edge, narrow enough to keep the top free.
RIM_WIDTH = 0.015


def rim_boxes(scene: SceneConfig) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """(centre (3,), half extents (3,)) of the rim's boxes on the table top's edges: the player's
    (+x) and both ends (+-y), none on the creature's side; [] when `scene.rim_height` is 0."""
    h = scene.rim_height
    if h <= 0.0:
        return []
    (x0, x1), (y0, y1), w = scene.table_x, scene.table_y, RIM_WIDTH
    z = scene.table_top + h / 2.0
    xm, hx = (x0 + x1) / 2.0, (x1 - x0) / 2.0
    return [((x1 - w / 2.0, (y0 + y1) / 2.0, z), (w / 2.0, (y1 - y0) / 2.0, h / 2.0)),
            ((xm, y0 + w / 2.0, z), (hx - w, w / 2.0, h / 2.0)),
            ((xm, y1 - w / 2.0, z), (hx - w, w / 2.0, h / 2.0))]


StepObserver = Callable[[tuple[float, float, float], tuple[float, float, float]], None]
"""Called every physics step with the hand's position and velocity (as `before_step` read them)."""


def no_observer(position: tuple[float, float, float], velocity: tuple[float, float, float]) -> None:
    """The default step observer: nobody needs the hand's state between control ticks."""


class GrabError(Exception):
    """A grasp was asked for that the hand cannot make."""


@dataclass(frozen=True)
class Pick:
    """What a ray from the viewer meets first: an object's or a body part's name, where (3,), how far (m)."""

    name: str
    point: np.ndarray
    distance: float
    part: bool  # a part of the creature's body (else an environment object)


@dataclass(frozen=True)
class Thing:
    """An environment body the creature may sense."""

    name: str
    label: str
    body_id: int
    radius: float
    shape: Shape


class World:
    """Builds the scene in a `Physics` and is the only writer of its bodies."""

    def __init__(self, physics: Physics, config: Config, body: BodySpec,
                 objects: Sequence[ObjectSpec] | None = None) -> None:
        self.physics = physics
        self.config = config
        scene = config.scene
        self._things: list[Thing] = []
        self._by_name: dict[str, Thing] = {}
        self._by_id: dict[int, Thing] = {}
        self.creature: Creature = build_creature(physics, body)
        self._keep_awake(self.creature.body_id)
        # The room: a floor and the creature's stand are scenery, not sensed objects.
        self.floor_id = self._static_box((0.0, 0.0, scene.floor - 0.05), (3.0, 3.0, 0.05))
        waist = body.parts[0]
        stand_top = waist.com()[2] - waist.half_extents[2]
        stand_half = (0.12, 0.14, (stand_top - scene.floor) / 2.0)
        self.stand_id = self._static_box(
            (float(waist.com()[0]), 0.0, scene.floor + stand_half[2]), stand_half)
        self.physics.setCollisionFilterPair(self.stand_id, self.creature.body_id, -1, -1, 0)
        for link in range(self.physics.getNumJoints(self.creature.body_id)):
            self.physics.setCollisionFilterPair(self.stand_id, self.creature.body_id, -1, link, 0)
        x0, x1 = scene.table_x
        y0, y1 = scene.table_y
        half = ((x1 - x0) / 2.0, (y1 - y0) / 2.0, scene.table_thickness / 2.0)
        center = ((x0 + x1) / 2.0, (y0 + y1) / 2.0, scene.table_top - half[2])
        self.table = self._add_thing("table", "table", self._static_box(center, half), 0.0, half)
        self.rim_ids = [self._static_box(c, h) for c, h in rim_boxes(scene)]  # scenery, like the stand
        pc = config.pointer
        shape = physics.createCollisionShape(physics.GEOM_SPHERE, radius=pc.radius)
        pointer_id = physics.createMultiBody(pc.mass, shape, -1, list(pc.start))
        physics.changeDynamics(pointer_id, -1, lateralFriction=1.0, linearDamping=0.0,
                               angularDamping=0.0, restitution=0.0)
        self._keep_awake(pointer_id)
        self.pointer = self._add_thing(POINTER, POINTER, pointer_id, pc.radius)
        # The hand stays upright through strong angular damping inside the physics step, and a
        # rotational inertia far above a fist's: an apple held a few centimetres off its centre
        # would otherwise swing it round and hang below it, not stay where the visitor holds it.
        physics.changeDynamics(pointer_id, -1, angularDamping=pc.rot_damping,
                               localInertiaDiagonal=[HAND_SPIN_INERTIA] * 3)
        self._stiffness = pc.stiffness
        self._max_force = pc.max_force
        self._world_frame = physics.WORLD_FRAME
        self._torque_mode = physics.TORQUE_CONTROL
        self._lift = -physics.gravity * pc.mass
        self._damping = 2.0 * pc.damping_ratio * math.sqrt(pc.stiffness * pc.mass)
        self._target = list(pc.start)
        self._target_vel = [0.0, 0.0, 0.0]
        self._force = (0.0, 0.0, 0.0)
        #: Sees the hand's state every physics step (a device loop's coupling); a no-op by default.
        self.step_observer: StepObserver = no_observer
        self._held: Thing | None = None
        self._grasp: int | None = None
        self._solid = True  # the hand collides with the apples (see set_pointer_solid)
        body_joints = [j for j in self.creature.joints if j.kind != "eye"]
        self._torques: list[list[float]] = [[0.0] * (3 if j.kind == "ball" else 1) for j in body_joints]
        self._torque_links = [j.links[0] for j in body_joints]
        # Joint state rows, read in one call per tick: all joints' links in DOF order.
        self._joint_links = list(self.creature.motor_links)
        row_of = {link: i for i, link in enumerate(self._joint_links)}
        self._ball_rows = [row_of[j.links[0]] for j in self.creature.joints if j.kind == "ball"]
        self._hinge_rows = [row_of[j.links[0]] for j in self.creature.joints if j.kind == "hinge"]
        self._eye_rows = [row_of[link] for j in self.creature.joints if j.kind == "eye" for link in j.links]
        for spec in objects if objects is not None else scene.objects:
            self.spawn(spec.label, spec.position, spec.velocity, spec.name)

    # -- building ---------------------------------------------------------------------------
    def _keep_awake(self, body_id: int) -> None:
        for link in range(-1, self.physics.getNumJoints(body_id)):
            self.physics.changeDynamics(body_id, link,
                                        activationState=self.physics.ACTIVATION_STATE_DISABLE_SLEEPING)

    def _static_box(self, center: Sequence[float], half: Sequence[float]) -> int:
        shape = self.physics.createCollisionShape(self.physics.GEOM_BOX, halfExtents=list(half))
        body = self.physics.createMultiBody(0.0, shape, -1, list(center))
        self.physics.changeDynamics(body, -1, lateralFriction=0.8, restitution=0.1)
        return body

    def _add_thing(self, name: str, label: str, body_id: int, radius: float,
                   half_extents: Sequence[float] | None = None) -> Thing:
        kind = "box" if half_extents is not None else "sphere"
        extents = tuple(half_extents) if half_extents is not None else (0.0, 0.0, 0.0)
        shape = Shape(kind, radius, extents, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))  # type: ignore[arg-type]
        thing = Thing(name, label, body_id, radius, shape)
        self._things.append(thing)
        self._by_name[name] = thing
        self._by_id[body_id] = thing
        return thing

    def unique_name(self, label: str) -> str:
        """`label` if free, else `label-2`, `label-3`, ..."""
        if label not in self._by_name:
            return label
        n = 2
        while f"{label}-{n}" in self._by_name:
            n += 1
        return f"{label}-{n}"

    def spawn(self, label: str, position: Sequence[float],
              velocity: Sequence[float] = (0.0, 0.0, 0.0), name: str | None = None) -> str:
        """Add an object of a configured kind; returns its unique name."""
        kinds = self.config.scene.kinds
        if label not in kinds:
            raise KeyError(f"unknown label {label!r}; known: {', '.join(kinds)}")
        if name is not None and name in self._by_name:
            raise KeyError(f"an object named {name!r} already exists")
        kind = kinds[label]
        name = name or self.unique_name(label)
        shape = self.physics.createCollisionShape(self.physics.GEOM_SPHERE, radius=kind.radius)
        body = self.physics.createMultiBody(kind.mass, shape, -1, list(position))
        self.physics.changeDynamics(body, -1, lateralFriction=kind.friction,
                                    rollingFriction=kind.rolling_friction,
                                    spinningFriction=kind.rolling_friction, restitution=0.2)
        self.physics.resetBaseVelocity(body, list(velocity), [0.0, 0.0, 0.0])
        self._keep_awake(body)
        self._add_thing(name, label, body, kind.radius)
        if not self._solid:
            self.physics.setCollisionFilterPair(self.pointer.body_id, body, -1, -1, 0)
        return name

    def remove(self, name: str) -> None:
        """Take an object out of the world (releasing it first if the hand holds it)."""
        thing = self._by_name.get(name)
        if thing is None or thing.label in (POINTER, "table"):
            raise KeyError(f"no removable object named {name!r}")
        if self._held is thing:
            self.release()
        self.physics.removeBody(thing.body_id)
        self._things.remove(thing)
        del self._by_name[name], self._by_id[thing.body_id]

    # -- inputs ----------------------------------------------------------------------------
    @property
    def object_names(self) -> tuple[str, ...]:
        """Names of the sensed environment bodies, in row order."""
        return tuple(t.name for t in self._things)

    def thing(self, name: str) -> Thing:
        """The named environment body."""
        return self._by_name[name]

    def set_pointer_target(self, position: Sequence[float],
                           velocity: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Where the input wants the hand (and how fast that point moves)."""
        self._target = [float(v) for v in position]
        self._target_vel = [float(v) for v in velocity]

    def place_pointer(self, position: Sequence[float]) -> None:
        """Put the hand at `position` (3,) at rest, its target there too: a press that picked
        something takes the hand to it along the viewer's ray at once (on screen it stays under
        the cursor; only its depth changes)."""
        self.physics.resetBasePositionAndOrientation(self.pointer.body_id, [float(v) for v in position],
                                                     [0.0, 0.0, 0.0, 1.0])
        self.physics.resetBaseVelocity(self.pointer.body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.set_pointer_target(position)

    @property
    def pointer_target(self) -> tuple[float, ...]:
        """Where the input wants the hand now."""
        return tuple(self._target)

    def gap(self, name: str) -> float:
        """Distance between the surfaces of the hand and the named object (m)."""
        thing = self._by_name[name]
        a = np.asarray(self.physics.getBasePositionAndOrientation(self.pointer.body_id)[0])
        b = np.asarray(self.physics.getBasePositionAndOrientation(thing.body_id)[0])
        return float(np.linalg.norm(a - b) - self.pointer.radius - thing.radius)

    def grab(self, name: str) -> None:
        """Grasp an object within `pointer.grab_gap` of the hand, holding it where it is."""
        thing = self._by_name.get(name)
        if thing is None or thing.label in (POINTER, "table"):
            raise GrabError(f"there is no object named {name!r} to grab")
        gap = self.gap(name)
        if gap > self.config.pointer.grab_gap:
            raise GrabError(f"{name!r} is {gap:.3f} m from the hand; a grasp needs at most "
                            f"{self.config.pointer.grab_gap:.3f} m")
        self.release()
        ph = self.physics
        hand_pos, hand_orn = ph.getBasePositionAndOrientation(self.pointer.body_id)
        obj_pos, obj_orn = ph.getBasePositionAndOrientation(thing.body_id)
        inv_pos, inv_orn = ph.invertTransform(hand_pos, hand_orn)
        rel_pos, rel_orn = ph.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
        self._grasp = ph.createConstraint(self.pointer.body_id, -1, thing.body_id, -1,
                                          ph.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                                          parentFrameOrientation=rel_orn)
        ph.changeConstraint(self._grasp, maxForce=self.config.pointer.grab_max_force)
        ph.setCollisionFilterPair(self.pointer.body_id, thing.body_id, -1, -1, 0)
        self._held = thing
        self._lift = -ph.gravity * (self.config.pointer.mass + self.config.scene.kinds[thing.label].mass)

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Let go of whatever the hand holds; it keeps its velocity (a throw), or leaves with
        `velocity` (3,) m/s where the input says how it was moving."""
        if self._grasp is not None and self._held is not None:
            self.physics.removeConstraint(self._grasp)
            self.physics.setCollisionFilterPair(self.pointer.body_id, self._held.body_id, -1, -1, int(self._solid))
            if velocity is not None:
                _, spin = self.physics.getBaseVelocity(self._held.body_id)
                self.physics.resetBaseVelocity(self._held.body_id, [float(v) for v in velocity], spin)
        self._grasp, self._held = None, None
        self._lift = -self.physics.gravity * self.config.pointer.mass

    def set_pointer_solid(self, solid: bool) -> None:
        """Whether the hand bumps into the apples (every spawned object but the one it holds) or
        passes through them: a mouse's hand moving with no button down must not push away the
        apple a visitor is about to take.  The creature it always touches."""
        self._solid = bool(solid)
        for thing in self._things:
            if thing.label in self.config.scene.kinds and thing is not self._held:
                self.physics.setCollisionFilterPair(self.pointer.body_id, thing.body_id, -1, -1, int(solid))

    @property
    def held(self) -> str | None:
        """Name of the object in the hand, if any."""
        return self._held.name if self._held else None

    def pick(self, origin: Sequence[float], direction: Sequence[float], slack: float = 0.0,
             length: float = 5.0) -> Pick | None:
        """The apple (any spawned object) or body part a viewer's ray (origin (3,), unit direction
        (3,)) meets first, by pybullet's ray test; None when it meets the table, the room or nothing.
        The hand itself is looked through: it is what does the picking.  An apple the ray passes
        within `slack` metres of, in front of what it meets, counts as met (a finger's imprecision)."""
        o = np.asarray(origin, dtype=float)
        d = np.asarray(direction, dtype=float)
        d = d / max(float(np.linalg.norm(d)), 1e-12)
        hit = self._ray_hit(o, d, length)
        if slack <= 0.0 or (hit is not None and not hit.part):
            return hit
        best = hit
        for thing in self._things:
            if thing.label not in self.config.scene.kinds:
                continue
            centre = np.asarray(self.physics.getBasePositionAndOrientation(thing.body_id)[0])
            along = float((centre - o) @ d)
            nearest = o + d * along
            off = float(np.linalg.norm(centre - nearest))
            if along <= 0.0 or off > thing.radius + slack or (best is not None and along >= best.distance):
                continue
            toward = (nearest - centre) / off if off > 1e-9 else -d
            best = Pick(thing.name, centre + toward * min(off, thing.radius), along, False)
        return best

    def _ray_hit(self, o: np.ndarray, d: np.ndarray, length: float) -> Pick | None:
        """What pybullet's ray test meets first along o + s d (s in [0, length]), the hand looked through."""
        travelled = 0.0
        for _ in range(4):  # at most a few hands' worth of looking through
            start = o + d * travelled
            body, link, fraction, point, _ = self.physics.rayTest(list(start), list(start + d * length))[0]
            if body < 0:
                return None
            at = travelled + fraction * length
            if body == self.pointer.body_id:
                travelled = at + 1e-4
                continue
            if body == self.creature.body_id:
                return Pick(self.creature.link_part.get(link, "waist"), np.asarray(point), at, True)
            thing = self._by_id.get(body)
            if thing is None or thing.label not in self.config.scene.kinds:
                return None
            return Pick(thing.name, np.asarray(point), at, False)
        return None

    def pose_like(self, state: WorldState) -> None:
        """Put this world's objects and creature where `state` (N objects) has them, without
        stepping: a window's mirror of the simulation, for picking.  Objects the state does not
        name are left out of reach (far below the floor); ones it names that are unknown here
        are spawned."""
        ph = self.physics
        present = set(state.names)
        for i, name in enumerate(state.names):
            thing = self._by_name.get(name)
            if thing is None:
                if state.labels[i] not in self.config.scene.kinds:
                    continue
                self.spawn(state.labels[i], state.obj_pos[i], name=name)
                thing = self._by_name[name]
            ph.resetBasePositionAndOrientation(thing.body_id, list(state.obj_pos[i]), list(state.obj_orn[i]))
        for thing in self._things:
            if thing.name not in present:
                ph.resetBasePositionAndOrientation(thing.body_id, [0.0, 0.0, -50.0], [0.0, 0.0, 0.0, 1.0])
        body = self.creature.body_id
        balls = [j for j in self.creature.joints if j.kind == "ball"]
        hinges = [j for j in self.creature.joints if j.kind == "hinge"]
        for joint, q in zip(balls, state.ball_q, strict=False):
            ph.resetJointStateMultiDof(body, joint.links[0], [float(v) for v in q])
        for joint, q in zip(hinges, state.hinge_q, strict=False):
            ph.resetJointState(body, joint.links[0], float(q))
        eye_links = [link for j in self.creature.joints if j.kind == "eye" for link in j.links]
        for link, q in zip(eye_links, state.eye_q, strict=False):
            ph.resetJointState(body, link, float(q))

    # -- motion outputs --------------------------------------------------------------------
    def set_torques(self, torques: list[list[float]]) -> None:
        """Joint torques held until the next call: one list per body joint (eyes are servoed)."""
        self._torques = torques

    def set_joint_damping(self, damping: dict[int, float]) -> None:
        """Joint damping (N m s/rad) per pybullet joint, applied by pybullet every step."""
        for link, value in damping.items():
            self.physics.changeDynamics(self.creature.body_id, link, jointDamping=value)

    def set_eye_targets(self, angles: Sequence[float], rates: Sequence[float]) -> None:
        """Servo the four eye hinges (yaw_l, pitch_l, yaw_r, pitch_r) to angles (rad)."""
        gaze = self.config.gaze
        links = [link for j in self.creature.joints if j.kind == "eye" for link in j.links]
        self.physics.setJointMotorControlArray(
            self.creature.body_id, links, self.physics.POSITION_CONTROL,
            targetPositions=list(angles), targetVelocities=list(rates),
            positionGains=[gaze.eye_motor_gain] * 4, velocityGains=[1.0] * 4,
            forces=[gaze.eye_motor_force] * 4)

    # -- per physics step ------------------------------------------------------------------
    def before_step(self) -> None:
        """Apply the hand's coupling force and the held joint torques for the coming step.

        This runs every physics step, so it is written for speed: plain floats, four calls.  The
        hand's state it reads is handed to `step_observer` too, so no one reads it again."""
        ph = self.physics
        pid = self.pointer.body_id
        position, _ = ph.getBasePositionAndOrientation(pid)
        velocity, _ = ph.getBaseVelocity(pid)
        self.step_observer(position, velocity)
        px, py, pz = position
        vx, vy, vz = velocity
        k, c = self._stiffness, self._damping
        t, tv = self._target, self._target_vel
        fx = k * (t[0] - px) + c * (tv[0] - vx)
        fy = k * (t[1] - py) + c * (tv[1] - vy)
        fz = k * (t[2] - pz) + c * (tv[2] - vz)
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > self._max_force:
            s = self._max_force / norm
            fx, fy, fz = fx * s, fy * s, fz * s
        self._force = (fx, fy, fz)
        ph.applyExternalForce(pid, -1, (fx, fy, fz + self._lift), (px, py, pz), self._world_frame)
        ph.setJointMotorControlMultiDofArray(self.creature.body_id, self._torque_links,
                                             self._torque_mode, forces=self._torques)

    # -- per control tick ------------------------------------------------------------------
    def read_state(self, t: float, step: int) -> WorldState:
        """Everything senses, motion and rendering need, read from the simulation once."""
        ph = self.physics
        cr = self.creature
        things = self._things
        n = len(things)
        pos = np.empty((n, 3))
        orn = np.empty((n, 4))
        vel = np.empty((n, 3))
        ang = np.empty((n, 3))
        for i, thing in enumerate(things):
            p, o = ph.getBasePositionAndOrientation(thing.body_id)
            v, w = ph.getBaseVelocity(thing.body_id)
            pos[i], orn[i], vel[i], ang[i] = p, o, v, w
        nl = len(cr.link_parent)
        links = ph.getLinkStates(cr.body_id, list(range(nl)), computeLinkVelocity=1,
                                 computeForwardKinematics=1)
        base_pos, base_orn = ph.getBasePositionAndOrientation(cr.body_id)
        com = np.empty((nl + 1, 3))
        frame = np.empty((nl + 1, 3))
        quat = np.empty((nl + 1, 4))
        lin = np.zeros((nl + 1, 3))
        angv = np.zeros((nl + 1, 3))
        com[0], frame[0], quat[0] = base_pos, base_pos, base_orn
        for i, ls in enumerate(links, start=1):
            com[i], quat[i], frame[i], lin[i], angv[i] = ls[0], ls[5], ls[4], ls[6], ls[7]
        joint_states = ph.getJointStatesMultiDof(cr.body_id, self._joint_links)
        ball = [joint_states[i] for i in self._ball_rows]
        hinge = [joint_states[i] for i in self._hinge_rows]
        eyes = [joint_states[i] for i in self._eye_rows]
        contacts = []
        min_force = self.config.touch.min_force
        for c in ph.getContactPoints(bodyA=cr.body_id):
            other = self._by_id.get(c[2])
            if other is None or c[9] < min_force:
                continue
            link = c[3]
            contacts.append(ContactReading(
                part=cr.link_part.get(link, "waist"), link=link, other=other.name,
                label=other.label, position=np.asarray(c[5]),
                normal=np.asarray(c[7]), force=float(c[9]),
                other_position=np.asarray(c[6])))
        return WorldState(
            t=t, step=step,
            names=tuple(th.name for th in things), labels=tuple(th.label for th in things),
            obj_pos=pos, obj_orn=orn, obj_vel=vel, obj_angvel=ang,
            obj_radius=np.asarray([th.radius for th in things]),
            obj_shapes=tuple(th.shape for th in things),
            link_com=com, frame_pos=frame, frame_rot=quat_to_matrix(quat),
            lin_vel=lin, ang_vel=angv,
            ball_q=np.asarray([s[0] for s in ball]), ball_w=np.asarray([s[1] for s in ball]),
            hinge_q=np.asarray([s[0][0] for s in hinge]), hinge_w=np.asarray([s[1][0] for s in hinge]),
            eye_q=np.asarray([s[0][0] for s in eyes]), eye_w=np.asarray([s[1][0] for s in eyes]),
            contacts=tuple(contacts),
            pointer_target=np.asarray(self._target), pointer_force=np.asarray(self._force),
            held=self.held,
        )
