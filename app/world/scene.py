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

from app.bounds import BELOW_FLOOR, OVERLAP_TOLERANCE, RESERVED_NAMES, WORLD_RADIUS
from app.config import Config, ObjectSpec, SceneConfig, unique_name
from app.physics import Physics
from app.rotations import dot, norm, quat_to_matrix
from app.world.body import BodySpec, Creature, Shape, build_creature
from app.world.limits import JointLimits, LimitSpec
from app.world.state import ContactReading, WorldState

POINTER = "pointer"
#: m: the least height of the creature's stand (floor to seat) that still holds it up.
MIN_STAND = 0.05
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


#: rad/s: natural frequency of the hand's rotational spring towards a 6-DOF device's orientation,
#: so a held apple follows a twist of the cap within about 50 ms and turns against its friction
#: on the table (at 20 rad/s an apple dragged on the table lagged 0.16 rad); a physics step
#: (0.5 ms) stays far inside what the explicit integration takes (c dt / I = 2 * 40 * 0.0005).
TURN_NATURAL = 40.0


def turn_torque(orientation: Sequence[float], spin: Sequence[float], target: Sequence[float],
                stiffness: float, damping: float) -> tuple[float, float, float]:
    """World torque (N m) turning a body at `orientation` (quaternion x, y, z, w) spinning at `spin`
    (rad/s) towards `target`: stiffness * the rotation vector of the error - damping * spin.
    Plain floats: it runs every physics step."""
    x1, y1, z1, w1 = target
    x2, y2, z2, w2 = -orientation[0], -orientation[1], -orientation[2], orientation[3]
    ex = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    ey = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    ez = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    ew = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    if ew < 0.0:  # the short way round
        ex, ey, ez, ew = -ex, -ey, -ez, -ew
    norm = math.sqrt(ex * ex + ey * ey + ez * ez)
    scale = 2.0 * math.atan2(norm, ew) / norm if norm > 1e-12 else 2.0
    return (stiffness * scale * ex - damping * spin[0], stiffness * scale * ey - damping * spin[1],
            stiffness * scale * ez - damping * spin[2])


def no_observer(position: tuple[float, float, float], velocity: tuple[float, float, float]) -> None:
    """The default step observer: nobody needs the hand's state between control ticks."""


class GrabError(Exception):
    """A grasp was asked for that the hand cannot make."""


class SpawnError(Exception):
    """An object was asked for where it cannot be: inside another body, or a name taken.

    `index` is the object's place in the starting objects (None for a spawn during the run)."""

    def __init__(self, message: str, index: int | None = None) -> None:
        super().__init__(message)
        self.index = index


@dataclass(frozen=True)
class Pick:
    """What a ray from the viewer meets first: an object's or a body part's name, where (3,), how
    far (m), and an object's lowest point (its centre's height less its radius, m; None for a body
    part): the hand that takes it keeps above that, so set down it is the object that meets the table."""

    name: str
    point: np.ndarray
    distance: float
    part: bool  # a part of the creature's body (else an environment object)
    bottom: float | None = None


@dataclass(frozen=True)
class Thing:
    """An environment body the creature may sense."""

    name: str
    label: str
    body_id: int
    radius: float
    shape: Shape


@dataclass(frozen=True)
class Listing:
    """What `read_state` reports of the objects that stays while they stay the same (the same
    `Thing`s in the same order): names, labels, body_ids, radius (N,), shapes (N,)."""

    things: list[Thing]
    names: tuple[str, ...]
    labels: tuple[str, ...]
    body_ids: list[int]
    radius: np.ndarray
    shapes: tuple[Shape, ...]


class World:
    """Builds the scene in a `Physics` and is the only writer of its bodies."""

    def __init__(self, physics: Physics, config: Config, body: BodySpec,
                 objects: Sequence[ObjectSpec] | None = None) -> None:
        self.physics = physics
        self.config = config
        scene = config.scene
        self._things: list[Thing] = []
        self._listed: Listing | None = None  # the objects' fixed columns (see `_listing`)
        self._by_name: dict[str, Thing] = {}
        self._by_id: dict[int, Thing] = {}
        self.creature: Creature = build_creature(physics, body)
        self._keep_awake(self.creature.body_id)
        # The room: a floor and the creature's stand are scenery, not sensed objects.
        self.floor_id = self._static_box((0.0, 0.0, scene.floor - 0.05), (3.0, 3.0, 0.05))
        waist = body.parts[0]
        stand_top = waist.com()[2] - waist.half_extents[2]
        if scene.floor > stand_top - MIN_STAND:
            raise SpawnError(f"scene.floor = {scene.floor} m is not below the creature's seat "
                             f"({stand_top:.3f} m, at least {MIN_STAND} m of stand needed)")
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
        self._turn: tuple[tuple[float, ...], float, float] | None = None  # orientation, k, c
        self._force = (0.0, 0.0, 0.0)
        #: Sees the hand's state every physics step (a device loop's coupling); a no-op by default.
        self.step_observer: StepObserver = no_observer
        self._held: Thing | None = None
        self._grasp: int | None = None
        self._held_part: str | None = None  # a body part the hand holds instead of an object
        #: The creature's own grasps: hand ("left"/"right") -> (the object, its constraint).
        self._hand_holds: dict[str, tuple[Thing, int]] = {}
        #: (object, creature link) pairs a release left without collisions until they are apart.
        self._unfiltered: list[tuple[Thing, int]] = []
        self._tug_for = 0.0                   # s both the hand and the creature have held one object
        self._tug = (0.0, 0.0, 0.0)           # N: the creature's pull on the player's hand
        self._events: list[tuple[str, str | None, dict]] = []
        self._solid = True  # the hand collides with the apples (see set_pointer_solid)
        #: Objects something else holds in place (a scene reset gliding them home): not to be taken.
        self.held_still: set[str] = set()
        body_joints = [j for j in self.creature.joints if j.kind != "eye"]
        self._torques: list[list[float]] = [[0.0] * (3 if j.kind == "ball" else 1) for j in body_joints]
        self._torque_links = [j.links[0] for j in body_joints]
        balls, hinges = iter(range(len(body_joints))), iter(range(len(body_joints)))
        #: per body joint: its index among the ball joints, or -1 - its index among the hinges
        self._limit_kind = [next(balls) if j.kind == "ball" else -1 - next(hinges) for j in body_joints]
        self._limits: JointLimits | None = None
        #: Touch over the whole tick: contacts are read every `touch.every_steps` steps (offset by
        #: one from the limit springs' reads) and each pair's peak is kept until `read_state`.
        self._peaks: dict[tuple[int, int], tuple[float, list]] = {}
        self._touch_every = config.touch.every_steps
        self._touch_count = 0
        self._min_force = config.touch.min_force
        self._limit_every = 1
        self._limit_count = 0
        self._limit_forces: list[list[float]] = self._torques
        self._limit_gate: list[float] = []  # per body joint: |w| (ball) or |angle| margin (hinge)
        self._limit_low: list[float] = []
        self._limit_high: list[float] = []
        self._ball_limits: list[tuple[int, int, float]] = []
        self._hinge_limits: list[tuple[int, int, float, float]] = []
        # The calls of every physics step, unbound (`Physics.raw`), with the client's id by position.
        self._client = physics.client
        self._base_pose = physics.raw("getBasePositionAndOrientation")
        self._base_velocity = physics.raw("getBaseVelocity")
        self._push = physics.raw("applyExternalForce")
        self._joint_states = physics.raw("getJointStatesMultiDof")
        self._contact_points = physics.raw("getContactPoints")
        self._motor_array = physics.raw("setJointMotorControlMultiDofArray")
        # Joint state rows, read in one call per tick: all joints' links in DOF order.
        self._joint_links = list(self.creature.motor_links)
        row_of = {link: i for i, link in enumerate(self._joint_links)}
        self._ball_rows = [row_of[j.links[0]] for j in self.creature.joints if j.kind == "ball"]
        self._hinge_rows = [row_of[j.links[0]] for j in self.creature.joints if j.kind == "hinge"]
        self._eye_links = [link for j in self.creature.joints if j.kind == "eye" for link in j.links]
        self._eye_rows = [row_of[link] for link in self._eye_links]
        self.strays_removed = 0  #: objects taken out because they left the world (`remove_strays`)
        for i, spec in enumerate(objects if objects is not None else scene.objects):
            try:
                self.spawn(spec.label, spec.position, spec.velocity, spec.name)
            except (SpawnError, KeyError) as error:
                raise SpawnError(str(error.args[0] if error.args else error), i) from None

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
        return unique_name(label, set(self._by_name))

    def spawn(self, label: str, position: Sequence[float],
              velocity: Sequence[float] = (0.0, 0.0, 0.0), name: str | None = None, clear: bool = True) -> str:
        """Add an object of a configured kind; returns its unique name.  With `clear` (the default)
        a SpawnError refuses one that would start inside another body (the solver would throw it
        metres); a scene reset that glides objects home with collisions off passes False."""
        kinds = self.config.scene.kinds
        if label not in kinds:
            raise KeyError(f"unknown label {label!r}; known: {', '.join(kinds)}")
        if name is not None and name in self._by_name:
            raise KeyError(f"an object named {name!r} already exists")
        kind = kinds[label]
        name = name or self.unique_name(label)
        if name in RESERVED_NAMES:
            raise SpawnError(f"the name {name!r} is reserved for the world's own bodies")
        shape = self.physics.createCollisionShape(self.physics.GEOM_SPHERE, radius=kind.radius)
        body = self.physics.createMultiBody(kind.mass, shape, -1, list(position))
        inside = self._inside(body) if clear else None
        if inside is not None:
            self.physics.removeBody(body)
            raise SpawnError(f"{name!r} at {[round(float(v), 4) for v in position]} would start "
                             f"{inside[1]:.3f} m inside {inside[0]}; place it clear")
        self.physics.changeDynamics(body, -1, lateralFriction=kind.friction,
                                    rollingFriction=kind.rolling_friction,
                                    spinningFriction=kind.rolling_friction, restitution=0.2)
        self.physics.resetBaseVelocity(body, list(velocity), [0.0, 0.0, 0.0])
        self._keep_awake(body)
        self._add_thing(name, label, body, kind.radius)
        if not self._solid:
            self.physics.setCollisionFilterPair(self.pointer.body_id, body, -1, -1, 0)
        return name

    def _inside(self, body: int) -> tuple[str, float] | None:
        """The first body a new one starts inside (beyond OVERLAP_TOLERANCE), and how deep."""
        others = [(self.creature.body_id, "the creature"), (self.stand_id, "the creature's stand"),
                  (self.floor_id, "the floor")] + [(t.body_id, repr(t.name)) for t in self._things]
        for other, what in others:
            points = self.physics.getClosestPoints(body, other, 0.0)
            depth = -min((p[8] for p in points), default=0.0)
            if depth > OVERLAP_TOLERANCE:
                return what, depth
        return None

    def remove_strays(self, state: WorldState) -> list[str]:
        """Take out objects that `state` shows have left the world (non-finite, more than BELOW_FLOOR
        under the floor, or beyond WORLD_RADIUS of the eyes) and count them; returns their names.  A
        safety net: nothing that fell out of the room or blew up keeps being simulated, sensed and logged."""
        floor = self.config.scene.floor - BELOW_FLOOR
        gone = []
        for name, label, position in zip(state.names, state.labels, state.obj_pos, strict=True):
            if label in (POINTER, "table"):
                continue
            x, y, z = (float(v) for v in position)
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) or z < floor or \
                    math.sqrt(x * x + y * y + z * z) > WORLD_RADIUS:
                self.remove(name)
                gone.append(name)
        self.strays_removed += len(gone)
        return gone

    def remove(self, name: str) -> None:
        """Take an object out of the world (releasing it first if the hand holds it)."""
        thing = self._by_name.get(name)
        if thing is None or thing.label in (POINTER, "table"):
            raise KeyError(f"no removable object named {name!r}")
        if self._held is thing:
            self.release()
        for hand in [h for h, (held, _) in self._hand_holds.items() if held is thing]:
            self.hand_release(hand)
        self.physics.removeBody(thing.body_id)
        self._things.remove(thing)
        del self._by_name[name], self._by_id[thing.body_id]

    # -- inputs ----------------------------------------------------------------------------
    def strike(self, name: str, velocity: Sequence[float], angular: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Set an object's velocity and spin at once, as if struck (KeyError: no such object)."""
        thing = self._by_name.get(name)
        if thing is None or thing.label == "table":
            raise KeyError(f"no object named {name!r} to strike")
        self.physics.resetBaseVelocity(thing.body_id, [float(v) for v in velocity], [float(w) for w in angular])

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

    def set_pointer_orientation(self, orientation: Sequence[float] | None) -> None:
        """Where a 6-DOF input wants the hand turned (world quaternion x, y, z, w; None: left free,
        as with the mouse).  A rotational spring-damper turns the hand, and the apple it holds,
        there: critically damped at TURN_NATURAL rad/s for what the hand carries now (the spring's
        damping replaces pybullet's angular damping of the hand meanwhile, which would stall it)."""
        pc = self.config.pointer
        if (orientation is None) != (self._turn is None):
            damping = pc.rot_damping if orientation is None else 0.0
            self.physics.changeDynamics(self.pointer.body_id, -1, angularDamping=damping)
        if orientation is None:
            self._turn = None
            return
        inertia = HAND_SPIN_INERTIA  # the hand's own (see World.__init__), not a solid sphere's
        if self._held is not None:
            kind = self.config.scene.kinds[self._held.label]
            hand = self.physics.getBasePositionAndOrientation(self.pointer.body_id)[0]
            held = self.physics.getBasePositionAndOrientation(self._held.body_id)[0]
            inertia += 0.4 * kind.mass * kind.radius**2 + kind.mass * math.dist(hand, held) ** 2
        self._turn = (tuple(float(v) for v in orientation), inertia * TURN_NATURAL**2,
                      2.0 * inertia * TURN_NATURAL)

    def place_pointer(self, position: Sequence[float]) -> None:
        """Put the hand at `position` (3,) at rest, its target there too: a press that picked
        something takes the hand to it along the viewer's ray at once (on screen it stays under
        the cursor; only its depth changes)."""
        self.physics.resetBasePositionAndOrientation(self.pointer.body_id, [float(v) for v in position],
                                                     [0.0, 0.0, 0.0, 1.0])
        self.physics.resetBaseVelocity(self.pointer.body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.set_pointer_target(position)

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Where the named environment body (an object, the hand) is now: position (3,) and
        orientation (4,), a quaternion x, y, z, w."""
        position, orientation = self.physics.getBasePositionAndOrientation(self._by_name[name].body_id)
        return np.asarray(position, dtype=float), np.asarray(orientation, dtype=float)

    def hand_position(self) -> np.ndarray:
        """Where the hand is now (3,) (it trails its target by a spring's lag)."""
        return self.pose(self.pointer.name)[0]

    def move(self, name: str, position: Sequence[float], orientation: Sequence[float],
             velocity: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Put the named body at a pose, moving at `velocity` (3,) without spin: a glide the
        caller leads step by step (the kiosk's scene reset)."""
        body = self._by_name[name].body_id
        self.physics.resetBasePositionAndOrientation(body, [float(v) for v in position],
                                                     [float(v) for v in orientation])
        self.physics.resetBaseVelocity(body, [float(v) for v in velocity], [0.0, 0.0, 0.0])

    def stop(self, name: str) -> None:
        """The named body stands still where it is (no velocity, no spin)."""
        self.physics.resetBaseVelocity(self._by_name[name].body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def set_collisions(self, name: str, enable: bool, scenery: bool = True, creature: bool = True) -> None:
        """Turn collisions of the named body with the other bodies and the room (`scenery`) and/or
        with the creature off or back on (a body gliding home passes through them)."""
        body = self._by_name[name].body_id
        ph = self.physics
        if scenery:
            for other in [t.body_id for t in self._things] + [self.floor_id, self.stand_id, *self.rim_ids]:
                if other != body:
                    ph.setCollisionFilterPair(body, other, -1, -1, int(enable))
        if creature:
            cid = self.creature.body_id
            for link in range(-1, ph.getNumJoints(cid)):
                ph.setCollisionFilterPair(body, cid, -1, link, int(enable))

    def set_creature_table_collisions(self, enable: bool) -> None:
        """Turn collisions between the creature and the table off or back on (a hand caught under
        the table's edge could not otherwise come home; the rest pose clears the table)."""
        ph = self.physics
        creature, table = self.creature.body_id, self.table.body_id
        for link in range(-1, ph.getNumJoints(creature)):
            ph.setCollisionFilterPair(creature, table, link, -1, int(enable))

    @property
    def pointer_target(self) -> tuple[float, ...]:
        """Where the input wants the hand now."""
        return tuple(self._target)

    def gap(self, name: str) -> float:
        """Distance between the surfaces of the hand and the named object (m)."""
        thing = self._by_name[name]
        a = np.asarray(self.physics.getBasePositionAndOrientation(self.pointer.body_id)[0])
        b = np.asarray(self.physics.getBasePositionAndOrientation(thing.body_id)[0])
        return float(norm(a - b) - self.pointer.radius - thing.radius)

    def part_gap(self, part: str) -> float:
        """Distance between the surfaces of the hand and the named body part (m; < 0 pressing in)."""
        link = self.creature.part_link[part] if part != "waist" else -1
        reach = self.config.pointer.grab_gap + 1.0
        points = self.physics.getClosestPoints(self.pointer.body_id, self.creature.body_id, reach,
                                               -1, link)
        return min((float(p[8]) for p in points), default=math.inf)

    def nearest_part(self) -> tuple[str, float] | None:
        """The body part whose surface is nearest the hand's within `pointer.grab_gap`, and that
        gap (m), or None: what a device's grab button takes when no apple is nearer."""
        points = self.physics.getClosestPoints(self.pointer.body_id, self.creature.body_id,
                                               self.config.pointer.grab_gap)
        if not points:
            return None
        nearest = min(points, key=lambda p: p[8])
        return self.creature.link_part.get(nearest[4], "waist"), float(nearest[8])

    def grab(self, name: str) -> None:
        """Grasp an object, or a body part of the creature (`hand_left`, `head`, ...), within
        `pointer.grab_gap` of the hand, holding it where it is."""
        if name in self.creature.part_link or name == "waist":
            self._grab_part(name)
            return
        thing = self._by_name.get(name)
        if thing is None or thing.label in (POINTER, "table"):
            raise GrabError(f"there is no object or body part named {name!r} to grab")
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

    def _grab_part(self, part: str) -> None:
        """Take the creature by a body part: a force-limited constraint from the hand to the part,
        so the part follows the hand compliantly while the joints' springs and limits resist."""
        gap = self.part_gap(part)
        if gap > self.config.pointer.grab_gap:
            raise GrabError(f"{part!r} is {gap:.3f} m from the hand; a grasp needs at most "
                            f"{self.config.pointer.grab_gap:.3f} m")
        self.release()
        ph, cr = self.physics, self.creature
        link = cr.part_link[part] if part != "waist" else -1
        hand_pos, hand_orn = ph.getBasePositionAndOrientation(self.pointer.body_id)
        if link >= 0:
            ls = ph.getLinkState(cr.body_id, link, computeForwardKinematics=1)
            part_pos, part_orn = ls[0], ls[1]
        else:
            part_pos, part_orn = ph.getBasePositionAndOrientation(cr.body_id)
        # The grip is where the hand meets the part (the part's surface point nearest it), so a
        # paw taken by its fingertips hangs from them instead of swinging on a lever to its centre.
        points = ph.getClosestPoints(self.pointer.body_id, cr.body_id, self.config.pointer.grab_gap + 0.01,
                                     -1, link)
        grip = min(points, key=lambda p: p[8])[6] if points else part_pos
        inv_pos, inv_orn = ph.invertTransform(hand_pos, hand_orn)
        on_hand, _ = ph.multiplyTransforms(inv_pos, inv_orn, grip, (0.0, 0.0, 0.0, 1.0))
        inv_part, inv_part_orn = ph.invertTransform(part_pos, part_orn)
        on_part, _ = ph.multiplyTransforms(inv_part, inv_part_orn, grip, (0.0, 0.0, 0.0, 1.0))
        self._grasp = ph.createConstraint(self.pointer.body_id, -1, cr.body_id, link,
                                          ph.JOINT_POINT2POINT, [0, 0, 0], on_hand, on_part)
        ph.changeConstraint(self._grasp, maxForce=self.config.pointer.grab_max_force)
        ph.setCollisionFilterPair(self.pointer.body_id, cr.body_id, -1, link, 0)
        self._held_part = part

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Let go of whatever the hand holds; it keeps its velocity (a throw), or leaves with
        `velocity` (3,) m/s where the input says how it was moving."""
        if self._grasp is not None and self._held is not None:
            self.physics.removeConstraint(self._grasp)
            self.physics.setCollisionFilterPair(self.pointer.body_id, self._held.body_id, -1, -1, int(self._solid))
            if velocity is not None:
                _, spin = self.physics.getBaseVelocity(self._held.body_id)
                self.physics.resetBaseVelocity(self._held.body_id, [float(v) for v in velocity], spin)
        if self._grasp is not None and self._held_part is not None:
            self.physics.removeConstraint(self._grasp)
            part = self._held_part
            link = self.creature.part_link[part] if part != "waist" else -1
            self.physics.setCollisionFilterPair(self.pointer.body_id, self.creature.body_id, -1, link, 1)
        self._grasp, self._held, self._held_part = None, None, None
        self._lift = -self.physics.gravity * self.config.pointer.mass

    def set_pointer_solid(self, solid: bool) -> None:
        """Whether the hand bumps into the apples (every spawned object but the one it holds) or
        passes through them: a mouse's hand moving with no button down must not push away the
        apple a visitor is about to take.  The creature it always touches.  Nothing is done when
        nothing changes: pybullet drops the hand's contact manifolds on every filter change, so
        setting the same filter each tick would change the hand's contacts (and a replay's)."""
        if bool(solid) == self._solid:
            return
        self._solid = bool(solid)
        for thing in self._things:
            if thing.label in self.config.scene.kinds and thing is not self._held:
                self.physics.setCollisionFilterPair(self.pointer.body_id, thing.body_id, -1, -1, int(solid))

    @property
    def held(self) -> str | None:
        """Name of the object, or the body part, in the player's hand, if any."""
        return self._held.name if self._held else self._held_part

    # -- the creature's own hands ----------------------------------------------------------
    @property
    def holding(self) -> dict[str, str | None]:
        """What each of the creature's hands holds: {"left": name or None, "right": ...}."""
        return {h: (self._hand_holds[h][0].name if h in self._hand_holds else None) for h in ("left", "right")}

    def hand_grasp(self, hand: str, name: str, max_force: float) -> None:
        """Close the creature's `hand` on an object where it is: a fixed constraint from the palm
        with a force limit (the grip), and no collisions between the palm and what it holds.  One
        farther from the palm's centre than a reach puts the palm (`reach.grasp_offset` from its
        surface: a paw that closed where its fingers touched it, or on arriving within
        `hands.arrive_gap`) is held there: the grip draws it against the palm as the fingers
        close, rather than holding it in the air beside the fist."""
        thing = self._by_name.get(name)
        if thing is None or thing.label in (POINTER, "table") or hand in self._hand_holds or name in self.held_still:
            return
        ph, cr = self.physics, self.creature
        link = cr.part_link[f"hand_{hand}"]
        ls = ph.getLinkState(cr.body_id, link, computeForwardKinematics=1)
        obj_pos, obj_orn = ph.getBasePositionAndOrientation(thing.body_id)
        inv_pos, inv_orn = ph.invertTransform(ls[0], ls[1])
        rel_pos, rel_orn = ph.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
        distance = float(norm(rel_pos))
        if distance > thing.radius + self.config.reach.grasp_offset:
            rel_pos = tuple(float(x) * (thing.radius + self.config.reach.grasp_offset) / distance for x in rel_pos)
        cid = ph.createConstraint(cr.body_id, link, thing.body_id, -1, ph.JOINT_FIXED, [0, 0, 0],
                                  rel_pos, [0, 0, 0], parentFrameOrientation=rel_orn)
        ph.changeConstraint(cid, maxForce=max(max_force, 1e-3))
        for part in self._arm_links(hand):
            ph.setCollisionFilterPair(cr.body_id, thing.body_id, part, -1, 0)
        if not any(held is thing for held, _ in self._hand_holds.values()):
            ph.changeDynamics(thing.body_id, -1, mass=self._mass(thing) * self.config.hands.held_mass_share)
        self._hand_holds[hand] = (thing, cid)
        self._events.append(("grasp", name, {"hand": hand}))

    def _mass(self, thing: Thing) -> float:
        """An object's own mass: its kind's, scaled by what is left of it after bites."""
        kind = self.config.scene.kinds[thing.label]
        return kind.mass * (thing.radius / kind.radius) ** 3

    def _arm_links(self, hand: str) -> list[int]:
        """The links a held object does not collide with: the holding arm (it rests in that palm,
        against that forearm) and both hands (two hands may share it)."""
        names = (f"upper_arm_{hand}", f"lower_arm_{hand}", "hand_left", "hand_right")
        return [self.creature.part_link[n] for n in names]

    def hand_grip(self, hand: str, max_force: float) -> None:
        """Change the force limit of a hand's grasp (the fingers closing or opening)."""
        if hand in self._hand_holds:
            self.physics.changeConstraint(self._hand_holds[hand][1], maxForce=max(max_force, 1e-3))

    def hand_release(self, hand: str, why: str = "open") -> None:
        """Open the creature's hand: the object keeps its velocity."""
        held = self._hand_holds.pop(hand, None)
        if held is None:
            return
        thing, cid = held
        self.physics.removeConstraint(cid)
        still = {link for h, (other, _) in self._hand_holds.items() if other is thing for link in self._arm_links(h)}
        self._unfiltered += [(thing, link) for link in self._arm_links(hand) if link not in still]
        self.settle_collisions()
        if not any(held is thing for held, _ in self._hand_holds.values()):
            self.physics.changeDynamics(thing.body_id, -1, mass=self._mass(thing))
        self._events.append(("let_go", thing.name, {"hand": hand, "why": why}))

    def settle_collisions(self) -> None:
        """Let the creature's links and the objects its hands let go of collide again, each pair
        once they no longer overlap: a palm still inside a released apple (two hands held it)
        would otherwise throw it across the room.  Called on a release and once per control tick."""
        if not self._unfiltered:
            return
        ph, body = self.physics, self.creature.body_id
        waiting = []
        for thing, link in self._unfiltered:
            if self._by_name.get(thing.name) is not thing:
                continue  # eaten, removed or rebuilt (a bite): nothing to restore
            if any(held is thing and link in self._arm_links(h) for h, (held, _) in self._hand_holds.items()):
                continue  # held again: the grasp keeps it filtered
            if min((p[8] for p in ph.getClosestPoints(body, thing.body_id, 0.0, link, -1)), default=1.0) < 0.0:
                waiting.append((thing, link))
            else:
                ph.setCollisionFilterPair(body, thing.body_id, link, -1, 1)
        self._unfiltered = waiting

    def bite(self, name: str, radius: float) -> None:
        """Shrink an object to `radius` (a bite), keeping its pose, velocity and whoever holds it.
        A collision shape cannot be resized, so the body is rebuilt at once."""
        thing = self._by_name[name]
        ph = self.physics
        pos, orn = ph.getBasePositionAndOrientation(thing.body_id)
        vel, ang = ph.getBaseVelocity(thing.body_id)
        hands = [h for h, (held, _) in self._hand_holds.items() if held is thing]
        grips = {h: ph.getConstraintInfo(self._hand_holds[h][1])[10] for h in hands}
        player = self._held is thing
        for hand in hands:
            cid = self._hand_holds.pop(hand)[1]
            ph.removeConstraint(cid)
        if player:
            ph.removeConstraint(self._grasp)
            self._grasp, self._held = None, None
        kind = self.config.scene.kinds[thing.label]
        mass = kind.mass * (radius / kind.radius) ** 3
        if hands:
            mass *= self.config.hands.held_mass_share
        shape = ph.createCollisionShape(ph.GEOM_SPHERE, radius=radius)
        body = ph.createMultiBody(mass, shape, -1, list(pos), list(orn))
        ph.changeDynamics(body, -1, lateralFriction=kind.friction, rollingFriction=kind.rolling_friction,
                          spinningFriction=kind.rolling_friction, restitution=0.2)
        ph.resetBaseVelocity(body, list(vel), list(ang))
        self._keep_awake(body)
        ph.removeBody(thing.body_id)
        new = Thing(thing.name, thing.label, body, radius,
                    Shape("sphere", radius, (0.0, 0.0, 0.0), 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
        self._things[self._things.index(thing)] = new
        self._by_name[name] = new
        del self._by_id[thing.body_id]
        self._by_id[body] = new
        for hand in hands:
            self._hand_holds_quiet(hand, new, grips[hand])
        if player:
            self._regrab(new)
        self._events.append(("bite", name, {"radius": round(radius, 4)}))

    def _hand_holds_quiet(self, hand: str, thing: Thing, max_force: float) -> None:
        """Re-make a hand's grasp on a rebuilt body (no event: the grasp never opened)."""
        n = len(self._events)
        self.hand_grasp(hand, thing.name, max_force)
        del self._events[n:]

    def _regrab(self, thing: Thing) -> None:
        """Re-make the player's grasp on a rebuilt body."""
        ph = self.physics
        hand_pos, hand_orn = ph.getBasePositionAndOrientation(self.pointer.body_id)
        obj_pos, obj_orn = ph.getBasePositionAndOrientation(thing.body_id)
        inv_pos, inv_orn = ph.invertTransform(hand_pos, hand_orn)
        rel_pos, rel_orn = ph.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
        self._grasp = ph.createConstraint(self.pointer.body_id, -1, thing.body_id, -1, ph.JOINT_FIXED,
                                          [0, 0, 0], rel_pos, [0, 0, 0], parentFrameOrientation=rel_orn)
        ph.changeConstraint(self._grasp, maxForce=self.config.pointer.grab_max_force)
        ph.setCollisionFilterPair(self.pointer.body_id, thing.body_id, -1, -1, 0)
        self._held = thing

    def eat(self, name: str) -> None:
        """The last bite: the object is gone from the world."""
        label = self._by_name[name].label
        hands = [h for h, (held, _) in self._hand_holds.items() if held.name == name]
        for hand in hands:
            self.hand_release(hand, "eaten")
        self.remove(name)
        self._events.append(("eat", name, {"label": label}))

    def note(self, kind: str, subject: str | None, detail: dict) -> None:
        """Record an event that happened in the world this tick (it reaches the next state)."""
        self._events.append((kind, subject, detail))

    def settle_tug(self, dt: float) -> None:
        """Once per control tick: when the player and the creature hold one object, both feel the
        pull (a force on the player's hand towards the creature's palm, and the coupling's answer
        on the creature's arm through the object); after `hands.tug_time` the stronger grip keeps it.
        The creature's strength is its grips' force limits; the player's the offering grip plus
        how hard their hand pulls away (the coupling force, beyond the creature's own pull)."""
        hands = [h for h, (held, _) in self._hand_holds.items() if self._held is not None and held is self._held]
        if not hands:
            self._tug_for, self._tug = 0.0, (0.0, 0.0, 0.0)
            return
        ph, cr, hc = self.physics, self.creature, self.config.hands
        pointer = np.asarray(ph.getBasePositionAndOrientation(self.pointer.body_id)[0])
        palm = np.mean([ph.getLinkState(cr.body_id, cr.part_link[f"hand_{h}"])[0] for h in hands], axis=0)
        towards = palm - pointer
        towards /= max(float(norm(towards)), 1e-9)
        self._tug = tuple(float(v) for v in towards * hc.tug_pull)
        self._tug_for += dt
        if self._tug_for < hc.tug_time:
            return
        creature = sum(ph.getConstraintInfo(self._hand_holds[h][1])[10] for h in hands)
        away = -float(dot(self._force, towards)) - hc.tug_pull
        player = hc.offered_grip + max(away, 0.0)
        name = self._held.name
        if creature > player:
            self.release()
            self._events.append(("taken", name, {"from": POINTER, "hands": hands,
                                                 "creature_n": round(creature, 2), "player_n": round(player, 2)}))
        else:
            for hand in hands:
                self.hand_release(hand, "pulled away")
        self._tug_for, self._tug = 0.0, (0.0, 0.0, 0.0)

    def pick(self, origin: Sequence[float], direction: Sequence[float], slack: float = 0.0,
             length: float = 5.0) -> Pick | None:
        """The apple (any spawned object) or body part a viewer's ray (origin (3,), unit direction
        (3,)) meets first, by pybullet's ray test; None when it meets the table, the room or nothing.
        The hand itself is looked through: it is what does the picking.  An apple the ray passes
        within `slack` metres of, in front of what it meets, counts as met (a finger's imprecision)."""
        o = np.asarray(origin, dtype=float)
        d = np.asarray(direction, dtype=float)
        d = d / max(float(norm(d)), 1e-12)
        hit = self._ray_hit(o, d, length)
        if slack <= 0.0 or (hit is not None and not hit.part):
            return hit
        best = hit
        for thing in self._things:
            if thing.label not in self.config.scene.kinds:
                continue
            centre = np.asarray(self.physics.getBasePositionAndOrientation(thing.body_id)[0])
            along = float(dot(centre - o, d))
            nearest = o + d * along
            off = float(norm(centre - nearest))
            if along <= 0.0 or off > thing.radius + slack or (best is not None and along >= best.distance):
                continue
            toward = (nearest - centre) / off if off > 1e-9 else -d
            best = Pick(thing.name, centre + toward * min(off, thing.radius), along, False,
                        float(centre[2]) - thing.radius)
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
            centre_z = float(self.physics.getBasePositionAndOrientation(thing.body_id)[0][2])
            return Pick(thing.name, np.asarray(point), at, False, centre_z - thing.radius)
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
        self._limit_count = 0  # the limit springs are added to the new torques at the next step

    def set_joint_damping(self, damping: dict[int, float]) -> None:
        """Joint damping (N m s/rad) per pybullet joint, applied by pybullet every step.

        pybullet applies it explicitly, so in one step it takes dt * c / I of a link's own spin,
        where c sums the damping of the joints at the link's two ends: a light link between two
        strongly damped joints (the abdomen, between waist and chest) would swing back further
        than it came.  Such a link gets added rotational inertia (as MuJoCo's joint armature)
        until that share is at most `physics.damping_share`; its mass, shape and the PD gains stay."""
        ph, cr, dt = self.physics, self.creature, self.config.physics.dt
        for link, value in damping.items():
            ph.changeDynamics(cr.body_id, link, jointDamping=value)
        ends = dict.fromkeys(range(len(cr.link_parent)), 0.0)
        for link, value in damping.items():
            ends[link] += value
            parent = int(cr.link_parent[link])
            if parent >= 0:
                ends[parent] += value
        share = self.config.physics.damping_share
        for link, c in ends.items():
            least = dt * c / share
            inertia = cr.link_inertia[link]
            if float(np.min(inertia)) < least:
                ph.changeDynamics(cr.body_id, link, localInertiaDiagonal=[max(float(i), least) for i in inertia])

    def set_joint_limits(self, spec: LimitSpec) -> None:
        """Hold every body joint within its limits from now on: the hinges get pybullet's own
        limit constraint as the hard stop, and `before_step` adds the limit springs of
        `app.world.limits` in every physics step where some joint is in its soft zone."""
        self._limits = JointLimits(spec)
        self._limit_every = self.config.actuation.limit_every_steps
        hinges = [j for j in self.creature.joints if j.kind == "hinge"]
        for joint, low, high in zip(hinges, spec.hinge_low, spec.hinge_high, strict=True):
            self.physics.changeDynamics(self.creature.body_id, joint.links[0], jointLowerLimit=float(low),
                                        jointUpperLimit=float(high), jointLimitForce=1e4)
        # A ball joint's whole rotation angle bounds both its swing and its twist, so while
        # cos(angle / 2) = |w| stays above cos((smaller limit - soft) / 2) no limit acts.
        ball = iter(np.cos(np.maximum(np.minimum(spec.ball_swing, spec.ball_twist) - spec.soft, 0.0) / 2.0))
        low = iter(spec.hinge_low + spec.soft)
        high = iter(spec.hinge_high - spec.soft)
        self._limit_gate, self._limit_low, self._limit_high = [], [], []
        for kind in self._limit_kind:
            if kind >= 0:
                self._limit_gate.append(float(next(ball)))
                self._limit_low.append(0.0)
                self._limit_high.append(0.0)
            else:
                self._limit_gate.append(0.0)
                self._limit_low.append(float(next(low)))
                self._limit_high.append(float(next(high)))
        #: per ball joint: (its row among the body joints, its index among the balls, its gate);
        #: per hinge: (its row, its index among the hinges, its free range low, high)
        rows = list(zip(self._limit_kind, self._limit_gate, self._limit_low, self._limit_high, strict=True))
        self._ball_limits = [(k, kind, gate) for k, (kind, gate, _, _) in enumerate(rows) if kind >= 0]
        self._hinge_limits = [(k, -1 - kind, low, high) for k, (kind, _, low, high) in enumerate(rows) if kind < 0]

    def _limit_torques(self) -> list[list[float]]:
        """The held torques plus the limit springs, from the joints' state now: a cheap test per
        joint, the springs only for joints in a soft zone."""
        limits = self._limits
        assert limits is not None
        states = self._joint_states(self.creature.body_id, self._torque_links, self._client)
        held = self._torques
        out = held
        for k, i, gate in self._ball_limits:
            state = states[k]
            pos = state[0]
            if abs(pos[3]) >= gate:
                continue
            tx, ty, tz = limits.ball_torque(i, pos, state[1])
            if tx == 0.0 and ty == 0.0 and tz == 0.0:
                continue
            if out is held:
                out = list(held)
            torque = out[k]
            out[k] = [torque[0] + tx, torque[1] + ty, torque[2] + tz]
        for k, i, low, high in self._hinge_limits:
            state = states[k]
            angle = state[0][0]
            if low < angle < high:
                continue
            if out is held:
                out = list(held)
            out[k] = [out[k][0] + limits.hinge_torque(i, angle, state[1][0])]
        return out

    def set_eye_targets(self, angles: Sequence[float], rates: Sequence[float]) -> None:
        """Servo the four eye hinges (yaw_l, pitch_l, yaw_r, pitch_r) to angles (rad)."""
        gaze = self.config.gaze
        self.physics.setJointMotorControlArray(
            self.creature.body_id, self._eye_links, self.physics.POSITION_CONTROL,
            targetPositions=list(angles), targetVelocities=list(rates),
            positionGains=[gaze.eye_motor_gain] * 4, velocityGains=[1.0] * 4,
            forces=[gaze.eye_motor_force] * 4)

    # -- per physics step ------------------------------------------------------------------
    def _gather_contacts(self) -> None:
        """Keep, for each (creature link, other body) pair, the contact points of the step in
        which the pair pressed hardest since the last `read_state` (the peak of the tick)."""
        points = self._contact_points(self.creature.body_id, -1, -2, -2, self._client)  # bodyA: any B, any links
        if not points:
            return
        min_force = self._min_force
        step: dict[tuple[int, int], list] = {}
        for c in points:
            force = c[9]
            if force < min_force:
                continue
            key = (c[3], c[2])
            group = step.get(key)
            if group is None:
                step[key] = [force, [c]]
            else:
                group[0] += force
                group[1].append(c)
        peaks = self._peaks
        for key, (total, group_points) in step.items():
            old = peaks.get(key)
            if old is None or total > old[0]:
                peaks[key] = (total, group_points)

    def before_step(self) -> None:
        """Apply the hand's coupling force and the held joint torques for the coming step.

        This runs every physics step, so it is written for speed: plain floats, pybullet's own
        functions called with the client's id by position.  The
        hand's state it reads is handed to `step_observer` too, so no one reads it again."""
        client = self._client
        pid = self.pointer.body_id
        position, orientation = self._base_pose(pid, client)
        velocity, spin = self._base_velocity(pid, client)
        self.step_observer(position, velocity)
        if self._turn is not None:
            self.physics.applyExternalTorque(pid, -1, turn_torque(orientation, spin, *self._turn), self._world_frame)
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
        gx, gy, gz = self._tug
        self._push(pid, -1, (fx + gx, fy + gy, fz + gz + self._lift), (px, py, pz), self._world_frame, client)
        self._touch_count += 1
        if self._touch_count >= self._touch_every:
            self._touch_count = 0
            self._gather_contacts()
        forces = self._torques
        if self._limits is not None:
            if self._limit_count % self._limit_every == 0:
                self._limit_forces = self._limit_torques()
            self._limit_count += 1
            forces = self._limit_forces
        self._motor_array(self.creature.body_id, self._torque_links, self._torque_mode, forces=forces,
                          physicsClientId=client)

    # -- per control tick ------------------------------------------------------------------
    def _listing(self) -> Listing:
        """The objects' fixed columns, made again only when an object comes, goes or changes."""
        things = self._things
        listing = self._listed
        if listing is None or listing.things != things:
            listing = self._listed = Listing(
                list(things), tuple(th.name for th in things), tuple(th.label for th in things),
                [th.body_id for th in things], np.asarray([th.radius for th in things], dtype=float),
                tuple(th.shape for th in things))
        return listing

    def read_state(self, t: float, step: int) -> WorldState:
        """Everything senses, motion and rendering need, read from the simulation once."""
        ph = self.physics
        cr = self.creature
        listing = self._listing()
        bases = ph.base_states(listing.body_ids)
        pos, orn = bases[:, 0:3].copy(), bases[:, 3:7].copy()
        vel, ang = bases[:, 7:10].copy(), bases[:, 10:13].copy()
        nl = len(cr.link_parent)
        links = ph.getLinkStates(cr.body_id, list(range(nl)), computeLinkVelocity=1,
                                 computeForwardKinematics=1)
        base_pos, base_orn = ph.getBasePositionAndOrientation(cr.body_id)
        zero = (0.0, 0.0, 0.0)
        com = np.array([base_pos, *(ls[0] for ls in links)], dtype=float)
        frame = np.array([base_pos, *(ls[4] for ls in links)], dtype=float)
        quat = np.array([base_orn, *(ls[5] for ls in links)], dtype=float)
        lin = np.array([zero, *(ls[6] for ls in links)], dtype=float)
        angv = np.array([zero, *(ls[7] for ls in links)], dtype=float)
        joint_states = ph.getJointStatesMultiDof(cr.body_id, self._joint_links)
        ball = [joint_states[i] for i in self._ball_rows]
        hinge = [joint_states[i] for i in self._hinge_rows]
        eyes = [joint_states[i] for i in self._eye_rows]
        self._gather_contacts()
        contacts = []
        # In pair order, not in the order pybullet lists its contact manifolds: that order
        # depends on when each manifold was made (a collision filter toggled at start-up makes
        # them anew), and a replay must list the same touches in the same order.
        for (link, body), (_, points) in sorted(self._peaks.items(), key=lambda pair: pair[0]):
            other = self._by_id.get(body)
            if other is None:
                continue
            for c in points:
                contacts.append(ContactReading(
                    part=cr.link_part.get(link, "waist"), link=link, other=other.name,
                    label=other.label, position=np.asarray(c[5]),
                    normal=np.asarray(c[7]), force=float(c[9]),
                    other_position=np.asarray(c[6])))
        self._peaks = {}
        self._touch_count = 0
        if self._held_part is not None:
            contacts.append(self._held_part_touch())
        events, self._events = tuple(self._events), []
        return WorldState(
            t=t, step=step,
            names=listing.names, labels=listing.labels,
            obj_pos=pos, obj_orn=orn, obj_vel=vel, obj_angvel=ang,
            obj_radius=listing.radius.copy(), obj_shapes=listing.shapes,
            link_com=com, frame_pos=frame, frame_rot=quat_to_matrix(quat),
            lin_vel=lin, ang_vel=angv,
            ball_q=np.asarray([s[0] for s in ball]), ball_w=np.asarray([s[1] for s in ball]),
            hinge_q=np.asarray([s[0][0] for s in hinge]), hinge_w=np.asarray([s[1][0] for s in hinge]),
            eye_q=np.asarray([s[0][0] for s in eyes]), eye_w=np.asarray([s[1][0] for s in eyes]),
            contacts=tuple(contacts),
            pointer_target=np.asarray(self._target), pointer_force=np.asarray(self._force),
            held=self.held,
            holding=self.holding,
            events=events,
        )

    def _held_part_touch(self) -> ContactReading:
        """The player's grip on a body part, felt as a contact there: at the grip point, pressing
        with the constraint's force (at least `touch.min_force`, a grip is never unfelt)."""
        ph, cr = self.physics, self.creature
        part = self._held_part or "waist"
        link = cr.part_link[part] if part != "waist" else -1
        hand = np.asarray(ph.getBasePositionAndOrientation(self.pointer.body_id)[0])
        centre = (np.asarray(ph.getLinkState(cr.body_id, link)[0]) if link >= 0
                  else np.asarray(ph.getBasePositionAndOrientation(cr.body_id)[0]))
        normal = centre - hand
        normal /= max(float(norm(normal)), 1e-9)
        force = float(norm(ph.getConstraintState(self._grasp)[:3])) if self._grasp is not None else 0.0
        return ContactReading(part=part, link=link, other=POINTER, label=POINTER,
                              position=hand + normal * self.pointer.radius, normal=normal,
                              force=max(force, self.config.touch.min_force), other_position=hand,
                              gripped=True)
