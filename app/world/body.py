"""The creature's body: its data file (assets/creature.toml) and its pybullet multibody.

The body is data: `load_body_spec` reads and validates the part list; `build_creature`
turns it into one pybullet multibody with a fixed waist and returns a `Creature`, the
index tables (links, joints, degrees of freedom) that senses and motion use.

Conventions.  Every link frame is aligned with the creature frame at rest and sits at its
joint, so the rest pose is the identity at every joint.  Ball joints have 3 DOF, expressed
in the child link's frame (as pybullet reports and takes them); hinges 1 DOF; an eye is a
yaw hinge (about z) carrying a pitch hinge (about y) whose link is the eyeball, looking
along its local +x.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.physics import Physics
from app.rotations import dot, norm
from app.settings import SettingsError, build, read_toml, rule

ASSET = Path(__file__).resolve().parents[2] / "assets" / "creature.toml"

#: Mass of the massless-looking gimbal link between an eye's yaw and pitch hinges (kg).
#: Small against the eyeball (12 g) so the eye's dynamics are the eyeball's.
GIMBAL_MASS = 1e-3


@dataclass(frozen=True)
class PartSpec:
    """One rigid body of the creature and the joint that joins it to its parent."""

    name: str
    shape: str = field(metadata=rule(choices=("sphere", "capsule", "box")))
    mass: float = field(metadata=rule(0.0, 1.0, low_open=True))
    color: tuple[float, ...] = field(metadata=rule(0.0, 1.0, length=3))
    parent: str | None = None
    joint: str | None = field(default=None, metadata=rule(choices=("ball", "hinge", "eye")))
    at: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(length=3))
    radius: float = field(default=0.0, metadata=rule(0.0, 1.0))
    half_extents: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(0, 1, length=3))
    center: tuple[float, ...] | None = field(default=None, metadata=rule(length=3))
    end: tuple[float, ...] | None = field(default=None, metadata=rule(length=3))
    twist_axis: tuple[float, ...] = field(default=(0.0, 0.0, 1.0), metadata=rule(length=3))
    swing_deg: float = field(default=0.0, metadata=rule(0.0, 180.0))
    twist_deg: float = field(default=0.0, metadata=rule(0.0, 180.0))
    axis: tuple[float, ...] = field(default=(0.0, 1.0, 0.0), metadata=rule(length=3))
    range_deg: tuple[float, ...] = field(default=(0.0, 0.0), metadata=rule(-180, 180, length=2))
    yaw_deg: float = field(default=0.0, metadata=rule(0.0, 90.0))
    pitch_deg: float = field(default=0.0, metadata=rule(0.0, 90.0))

    def com(self) -> np.ndarray:
        """Centre of mass at rest, creature frame, shape (3,)."""
        if self.shape == "capsule" and self.end is not None:
            return (np.asarray(self.at) + np.asarray(self.end)) / 2.0
        return np.asarray(self.center if self.center is not None else self.at, dtype=float)


@dataclass(frozen=True)
class BodySpec:
    """The whole body file."""

    total_mass: float = field(metadata=rule(0.1, 1000.0))
    edge_radius: float = field(metadata=rule(1e-4, 0.1))
    skin_modulus: float = field(metadata=rule(1e3, 1e10))
    parts: tuple[PartSpec, ...] = ()


def load_body_spec(path: Path = ASSET) -> BodySpec:
    """Read and validate the body file; parents must come before their children."""
    data = read_toml(path)
    raw_parts = data.get("parts", [])
    if not isinstance(raw_parts, list):
        raise SettingsError(str(path), "parts", "expected an array of tables [[parts]]")
    parts = tuple(build(PartSpec, p, str(path), f"parts[{i}]") for i, p in enumerate(raw_parts))
    spec = build(BodySpec, {**data, "parts": ()}, str(path))
    seen: set[str] = set()
    for i, part in enumerate(parts):
        key = f"parts[{i}]"
        if part.name in seen:
            raise SettingsError(str(path), f"{key}.name", f"duplicate part name {part.name!r}")
        if i == 0 and (part.parent is not None or part.joint is not None):
            raise SettingsError(str(path), key, "the first part is the fixed base: no parent")
        if i > 0 and (part.parent not in seen or part.joint is None):
            raise SettingsError(
                str(path), f"{key}.parent", "needs a joint and a parent listed before it"
            )
        if part.shape == "capsule" and part.end is None:
            raise SettingsError(str(path), f"{key}.end", "a capsule needs an end point")
        seen.add(part.name)
    return dataclasses.replace(spec, parts=parts)


def _quat_z_to(direction: np.ndarray) -> list[float]:
    """Quaternion (x, y, z, w) turning +z onto `direction`."""
    d = direction / norm(direction)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = norm(axis)
    if s < 1e-9:
        return [0.0, 0.0, 0.0, 1.0] if d[2] > 0 else [1.0, 0.0, 0.0, 0.0]
    angle = np.arctan2(s, float(dot(z, d)))
    axis = axis / s * np.sin(angle / 2.0)
    return [float(axis[0]), float(axis[1]), float(axis[2]), float(np.cos(angle / 2.0))]


@dataclass(frozen=True)
class Shape:
    """A collision shape in its link's frame (what rendering and touch need to know)."""

    kind: str
    radius: float
    half_extents: tuple[float, float, float]
    length: float
    offset: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


def _shape_of(part: PartSpec) -> Shape:
    com = part.com()
    offset = com - np.asarray(part.at)
    if part.shape == "capsule":
        assert part.end is not None
        span = np.asarray(part.end) - np.asarray(part.at)
        length = max(float(norm(span)) - 2.0 * part.radius, 1e-3)
        orientation = tuple(_quat_z_to(span))
        return Shape("capsule", part.radius, (0.0, 0.0, 0.0), length, tuple(offset), orientation)  # type: ignore[arg-type]
    return Shape(part.shape, part.radius, part.half_extents, 0.0, tuple(offset), (0.0, 0.0, 0.0, 1.0))  # type: ignore[arg-type]


def _collision_shape(physics: Physics, shape: Shape) -> int:
    common = {"collisionFramePosition": list(shape.offset),
              "collisionFrameOrientation": list(shape.orientation)}
    if shape.kind == "sphere":
        return physics.createCollisionShape(physics.GEOM_SPHERE, radius=shape.radius, **common)
    if shape.kind == "capsule":
        return physics.createCollisionShape(
            physics.GEOM_CAPSULE, radius=shape.radius, height=shape.length, **common
        )
    return physics.createCollisionShape(
        physics.GEOM_BOX, halfExtents=list(shape.half_extents), **common
    )


@dataclass(frozen=True)
class Joint:
    """One of the 16 body joints or the 2 eye joints, as the controllers see it."""

    name: str             # the child part's name
    kind: str             # "ball", "hinge" or "eye"
    links: tuple[int, ...]  # pybullet joint/link indices: one, or (yaw, pitch) for an eye
    dof: slice            # where its DOFs sit in the 44-vector
    axes: np.ndarray      # (ndof, 3) DOF axes in the child link frame at rest


@dataclass(frozen=True)
class Creature:
    """The creature in the simulation: ids and index tables, no state.

    Links are pybullet link indices; -1 is the fixed waist.  `part_link[name]` is the link
    of each of the 19 rigid bodies a person sees (an eye's is its pitch link).
    """

    body_id: int
    spec: BodySpec
    parts: tuple[PartSpec, ...]
    part_link: dict[str, int]
    link_part: dict[int, str]
    shapes: dict[str, Shape]
    joints: tuple[Joint, ...]
    ndof: int
    link_parent: np.ndarray      # (nlinks,) parent link index, -1 for the waist
    link_mass: np.ndarray        # (nlinks,) kg
    link_inertia: np.ndarray     # (nlinks, 3) principal moments in the link's inertial frame, kg m^2
    motor_links: tuple[int, ...]  # pybullet joint indices taking torques, in DOF order

    @functools.cached_property
    def bend_order(self) -> np.ndarray:
        """(n body joints,) where each body joint (not the eyes, in the body's order) sits among the
        world state's joint angles: the ball joints' first, then the hinges'."""
        held = [j.name for j in self.joints if j.kind == "ball"] + [j.name for j in self.joints if j.kind == "hinge"]
        return np.array([held.index(name) for name in self.body_joint_names], dtype=np.intp)

    @functools.cached_property
    def body_joint_names(self) -> tuple[str, ...]:
        """The body joints (not the eyes) in the body's own order."""
        return tuple(j.name for j in self.joints if j.kind != "eye")

    def joint(self, name: str) -> Joint:
        """The joint whose child part is `name`."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(name)


def build_creature(physics: Physics, spec: BodySpec) -> Creature:
    """Create the creature as one multibody with its waist fixed to the world."""
    parts = spec.parts
    base = parts[0]
    frame_origin: dict[str, np.ndarray] = {base.name: base.com()}
    link_index: dict[str, int] = {base.name: -1}
    shapes: dict[str, Shape] = {}
    masses, cols, positions, inertial, inertial_orn, parents, types_, axes = ([] for _ in range(8))
    joints: list[Joint] = []
    dof = 0
    motor_links: list[int] = []

    base_shape = _shape_of(dataclasses.replace(base, at=tuple(base.com())))
    shapes[base.name] = base_shape

    def add_link(mass: float, col: int, pos: np.ndarray, com: np.ndarray, parent: int,
                 jtype: int, axis: tuple[float, ...]) -> int:
        masses.append(mass)
        cols.append(col)
        positions.append(list(pos))
        inertial.append(list(com))
        inertial_orn.append([0.0, 0.0, 0.0, 1.0])
        parents.append(parent + 1)  # pybullet counts the base as 0 here
        types_.append(jtype)
        axes.append(list(axis))
        return len(masses) - 1

    for part in parts[1:]:
        assert part.parent is not None
        parent_link = link_index[part.parent]
        rel = np.asarray(part.at) - frame_origin[part.parent]
        shape = _shape_of(part)
        shapes[part.name] = shape
        mass = part.mass * spec.total_mass
        com = np.asarray(shape.offset)
        if part.joint == "eye":
            gimbal_col = physics.createCollisionShape(physics.GEOM_SPHERE, radius=part.radius * 0.5)
            yaw = add_link(GIMBAL_MASS, gimbal_col, rel, np.zeros(3), parent_link,
                           physics.JOINT_REVOLUTE, (0.0, 0.0, 1.0))
            pitch = add_link(mass, _collision_shape(physics, shape), np.zeros(3), com, yaw,
                             physics.JOINT_REVOLUTE, (0.0, 1.0, 0.0))
            link_index[part.name] = pitch
            joints.append(Joint(part.name, "eye", (yaw, pitch), slice(dof, dof + 2),
                                np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])))
            motor_links += [yaw, pitch]
            dof += 2
        elif part.joint == "hinge":
            axis = np.asarray(part.axis, dtype=float)
            axis /= norm(axis)
            idx = add_link(mass, _collision_shape(physics, shape), rel, com, parent_link,
                           physics.JOINT_REVOLUTE, tuple(axis))
            link_index[part.name] = idx
            joints.append(Joint(part.name, "hinge", (idx,), slice(dof, dof + 1), axis[None, :]))
            motor_links.append(idx)
            dof += 1
        else:
            idx = add_link(mass, _collision_shape(physics, shape), rel, com, parent_link,
                           physics.JOINT_SPHERICAL, (0.0, 0.0, 1.0))
            link_index[part.name] = idx
            joints.append(Joint(part.name, "ball", (idx,), slice(dof, dof + 3), np.eye(3)))
            motor_links.append(idx)
            dof += 3
        frame_origin[part.name] = np.asarray(part.at, dtype=float)

    body_id = physics.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=_collision_shape(physics, dataclasses.replace(base_shape, offset=(0.0, 0.0, 0.0))),
        baseVisualShapeIndex=-1,
        basePosition=list(frame_origin[base.name]),
        baseOrientation=[0.0, 0.0, 0.0, 1.0],
        linkMasses=masses,
        linkCollisionShapeIndices=cols,
        linkVisualShapeIndices=[-1] * len(masses),
        linkPositions=positions,
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * len(masses),
        linkInertialFramePositions=inertial,
        linkInertialFrameOrientations=inertial_orn,
        linkParentIndices=parents,
        linkJointTypes=types_,
        linkJointAxis=axes,
    )
    if body_id < 0:
        raise RuntimeError("pybullet refused the creature's body")
    nlinks = len(masses)
    for link in range(-1, nlinks):
        physics.changeDynamics(body_id, link, linearDamping=0.0, angularDamping=0.0,
                               lateralFriction=0.9, restitution=0.0, jointDamping=0.0)
    for joint in joints:
        if joint.kind == "eye":  # eyes sit inside the head and never collide
            for link in joint.links:
                physics.setCollisionFilterGroupMask(body_id, link, 0, 0)
    # Free every joint from its default locking motor so torques act (REFERENCE.md section 4).
    for joint in joints:
        for link in joint.links:
            if joint.kind == "ball":
                physics.setJointMotorControlMultiDof(
                    body_id, link, physics.POSITION_CONTROL, targetPosition=[0, 0, 0, 1],
                    targetVelocity=[0, 0, 0], force=[0, 0, 0])
            else:
                physics.setJointMotorControl2(body_id, link, physics.VELOCITY_CONTROL, force=0.0)
    link_part = {v: k for k, v in link_index.items()}
    return Creature(
        body_id=body_id,
        spec=spec,
        parts=parts,
        part_link=link_index,
        link_part=link_part,
        shapes=shapes,
        joints=tuple(joints),
        ndof=dof,
        link_parent=np.asarray([p - 1 for p in parents], dtype=int),
        link_mass=np.asarray(masses, dtype=float),
        link_inertia=np.asarray([physics.getDynamicsInfo(body_id, i)[2] for i in range(nlinks)]),
        motor_links=tuple(motor_links),
    )
