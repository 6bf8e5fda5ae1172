"""The creature's configuration: one typed, validated, frozen tree loaded from TOML profiles.

`config/default.toml` holds every key with a line on why it has its value; any other
profile (`config/paper.toml`, a saved profile, a path) is laid over it and may hold only
keys that default.toml has.  The dotted keys (`attention.k_T`, `attention.top_down.redapple`,
`mind.t_look`, `vision.fov_deg`, ...) are what scenarios, the overlay and studies set.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from app.bounds import MAX_SEED, MAX_SPEED, OVERLAP_TOLERANCE, RESERVED_NAMES, WORLD_RADIUS
from app.settings import SettingsError, build, merge, read_toml, rule, set_dotted, to_plain

#: The creature's ball-joint groups, as `actuation.frequency_hz` names them (assets/creature.toml's
#: parts; the elbows and knees are hinges, one DOF each, damped at their own rate already).
BALL_JOINT_GROUPS = ("abdomen", "chest", "neck", "head", "upper_arm", "hand", "upper_leg", "foot")

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
DEFAULT_PROFILE = CONFIG_DIR / "default.toml"


@dataclass(frozen=True)
class PhysicsConfig:
    """Fixed-step simulation: time step, control period in whole steps, solver."""

    dt: float = field(metadata=rule(1e-4, 0.002))
    control_steps: int = field(metadata=rule(1, 1000))
    solver_iterations: int = field(metadata=rule(1, 500))
    max_catch_up_steps: int = field(metadata=rule(1, 100000))
    damping_share: float = field(default=1.5, metadata=rule(0.01, 2.0))

    @property
    def control_dt(self) -> float:
        """The control period in seconds: a whole multiple of the physics step."""
        return self.dt * self.control_steps


@dataclass(frozen=True)
class VisionConfig:
    """Eq. 1 and 3: what the eyes can see."""

    fov_deg: float = field(metadata=rule(0.0, 360.0, low_open=True))
    max_range: float = field(metadata=rule(0.0, 100.0, low_open=True))
    line_of_sight: bool = False
    ray_points: int = field(default=5, metadata=rule(1, 16))
    max_rays: int = field(default=64, metadata=rule(1, 100000))


@dataclass(frozen=True)
class TouchConfig:
    """Eq. 2: contacts on the creature's bodies and their pressure (Hertz contact)."""

    min_force: float = field(metadata=rule(0.0, 100.0))
    object_modulus: float = field(metadata=rule(1e3, 1e12))
    every_steps: int = field(metadata=rule(1, 1000))
    resting_speed: float = field(metadata=rule(0.0, 100.0))


@dataclass(frozen=True)
class AttentionConfig:
    """Eq. 4 to 7: bottom-up gains and the character's top-down interest per label."""

    k_T: float = field(metadata=rule(0.0, 1e6))
    k_S: float = field(metadata=rule(0.0, 1e6))
    k_R: float = field(metadata=rule(0.0, 1e6))
    k_P: float = field(metadata=rule(0.0, 1e6))
    top_down: Mapping[str, float] = field(metadata=rule(-1e6, 1e6))
    focus_hysteresis: float = field(metadata=rule(0.0, 10.0))
    k_U: float = field(default=0.0, metadata=rule(0.0, 1e6))


@dataclass(frozen=True)
class MemoryConfig:
    """Working memory, prediction, habituation, fixations and curiosity (off: the paper's model)."""

    enabled: bool = False
    give_up: float = field(default=3.0, metadata=rule(0.0, 60.0, low_open=True))
    weight: float = field(default=0.8, metadata=rule(0.0, 1.0))
    still_speed: float = field(default=0.05, metadata=rule(0.0, 10.0))
    table_deceleration: float = field(default=0.4, metadata=rule(0.0, 100.0))
    contact_gap: float = field(default=0.02, metadata=rule(0.0, 1.0))
    hand_coast: float = field(default=0.3, metadata=rule(0.0, 10.0))
    expect_time: float = field(default=0.5, metadata=rule(0.001, 100.0))
    surprise_decay: float = field(default=0.3, metadata=rule(0.001, 100.0))
    surprise_cap: float = field(default=0.6, metadata=rule(0.0, 100.0))
    novelty: float = field(default=0.0, metadata=rule(0.0, 100.0))
    novelty_time: float = field(default=2.0, metadata=rule(0.001, 1000.0))
    bore_time: float = field(default=18.0, metadata=rule(0.001, 1e4))
    recover_time: float = field(default=10.0, metadata=rule(0.001, 1e4))
    habituation_depth: float = field(default=0.0, metadata=rule(0.0, 1.0))
    habituation_onset: float = field(default=2.0, metadata=rule(0.5, 10.0))
    change_surprise: float = field(default=0.5, metadata=rule(0.0, 100.0))
    min_dwell: float = field(default=0.0, metadata=rule(0.0, 10.0))
    interrupt_surprise: float = field(default=1.0, metadata=rule(0.0, 100.0))
    retouch: float = field(default=0.0, metadata=rule(0.0, 100.0))
    own_reach: float = field(default=0.0, metadata=rule(0.0, 100.0))
    flow_hold: float = field(default=0.0, metadata=rule(0.0, 100.0))
    touch_adapt: float = field(default=1e4, metadata=rule(0.001, 1e6))
    ior: float = field(default=0.0, metadata=rule(0.0, 100.0))
    ior_time: float = field(default=1.0, metadata=rule(0.001, 100.0))
    curiosity: float = field(default=0.0, metadata=rule(0.0, 100.0))
    patience: float = field(default=6.0, metadata=rule(0.0, 1000.0))
    glance: float = field(default=0.0, metadata=rule(0.0, 100.0))
    quiet: float = field(default=0.1, metadata=rule(0.0, 100.0))
    boredom: float = field(default=0.0, metadata=rule(0.0, 10.0))
    glance_pull: float = field(default=0.0, metadata=rule(0.0, 100.0))


@dataclass(frozen=True)
class RuleSpec:
    """One if-then rule of the character AI: if `signal` of the focus > `above`, use `controller`."""

    name: str
    signal: str = field(metadata=rule(choices=("total", "top_down", "bottom_up")))
    above: str = field(metadata=rule(choices=("t_look", "t_touch")))
    controller: str = field(metadata=rule(choices=("gaze", "reach")))


@dataclass(frozen=True)
class MindConfig:
    """The character AI: its rules (Rules 1 and 2) and their thresholds."""

    t_look: float = field(metadata=rule(-1e6, 1e6))
    t_touch: float = field(metadata=rule(-1e6, 1e6))
    rules: tuple[RuleSpec, ...] = ()


@dataclass(frozen=True)
class GazeConfig:
    """Eye movement controller: saccades, pursuit, head following (REFERENCE.md section 5)."""

    eye_range_deg: float = field(metadata=rule(1.0, 89.0))
    head_join_deg: float = field(metadata=rule(0.0, 90.0))
    head_share: float = field(metadata=rule(0.0, 1.0))
    saccade_latency: float = field(metadata=rule(0.0, 2.0))
    saccade_above_deg: float = field(metadata=rule(0.0, 90.0))
    pursuit_below_deg: float = field(metadata=rule(0.0, 90.0))
    saccade_base: float = field(metadata=rule(0.0, 1.0))
    saccade_per_deg: float = field(metadata=rule(0.0, 0.1))
    peak_speed_deg: float = field(metadata=rule(1.0, 2000.0))
    eye_motor_gain: float = field(metadata=rule(0.0, 1.0, low_open=True))
    eye_motor_force: float = field(metadata=rule(0.0, 100.0, low_open=True))
    head_gain: float = field(metadata=rule(0.0, 100.0))
    rest_after: float = field(metadata=rule(0.0, 1000.0))


@dataclass(frozen=True)
class IdleConfig:
    """Idle life (app/motion/idle.py): breathing, blinks, fixational eye movements, weight shifts."""

    enabled: bool
    breath_rate: float = field(metadata=rule(1.0, 120.0))
    breath_deg: float = field(metadata=rule(0.0, 10.0))
    blink_rate: float = field(metadata=rule(0.1, 120.0))
    blink_duration: tuple[float, ...] = field(metadata=rule(0.02, 2.0, length=2))
    lid_rest: float = field(metadata=rule(0.0, 0.9))
    gaze_blink_above_deg: float = field(metadata=rule(0.0, 180.0))
    gaze_blink_chance: float = field(metadata=rule(0.0, 1.0))
    drift_deg_per_s: float = field(metadata=rule(0.0, 10.0))
    micro_saccade_deg: float = field(metadata=rule(0.0, 5.0))
    micro_saccade_every: float = field(metadata=rule(0.05, 100.0))
    weight_shift_deg: float = field(metadata=rule(0.0, 10.0))
    weight_shift_every: float = field(metadata=rule(0.5, 1000.0))


@dataclass(frozen=True)
class ReachConfig:
    """Reaching movement controller: minimum-jerk hand trajectories."""

    max_distance: float = field(metadata=rule(0.0, 10.0))
    lean_distance: float = field(metadata=rule(0.0, 10.0))
    duration_min: float = field(metadata=rule(0.05, 10.0))
    duration_per_m: float = field(metadata=rule(0.0, 100.0))
    replan_distance: float = field(metadata=rule(0.0, 1.0))
    wait_speed: float = field(metadata=rule(0.0, 100.0))
    grasp_offset: float = field(metadata=rule(0.0, 1.0))
    gesture: bool = False
    gesture_interest: float = field(default=0.8, metadata=rule(-100.0, 100.0))
    gesture_beyond: float = field(default=0.08, metadata=rule(0.0, 10.0))
    gesture_range: float = field(default=1.2, metadata=rule(0.0, 10.0))
    gesture_cone_deg: float = field(default=45.0, metadata=rule(0.0, 180.0))
    gesture_reach: float = field(default=0.58, metadata=rule(0.0, 10.0))
    gesture_open_time: float = field(default=0.6, metadata=rule(0.01, 10.0))
    gesture_lean_deg: float = field(default=0.0, metadata=rule(0.0, 30.0))
    arc_height: float = field(default=0.0, metadata=rule(0.0, 0.5))
    clear_over: float = field(default=0.0, metadata=rule(0.0, 0.5))
    pass_width: float = field(default=0.06, metadata=rule(0.0, 0.5))
    max_arc: float = field(default=0.15, metadata=rule(0.0, 0.5))
    both_hands_width: float = field(default=0.07, metadata=rule(0.0, 1.0))
    both_hands_apart: float = field(default=0.0, metadata=rule(0.0, 0.5))
    both_hands_keep: float = field(default=0.0, metadata=rule(0.0, 1.0))
    keep_beyond: float = field(default=0.0, metadata=rule(0.0, 1.0))
    side_smoothing: float = field(default=0.0, metadata=rule(0.0, 10.0))
    one_hand_on_table: bool = False


@dataclass(frozen=True)
class IKConfig:
    """Damped least squares IK: J^T (J J^T + lambda^2 I)^-1 e."""

    damping: float = field(metadata=rule(0.0, 10.0))
    max_step_deg: float = field(metadata=rule(0.1, 45.0))
    null_space_gain: float = field(metadata=rule(0.0, 100.0))
    task_gain: float = field(metadata=rule(0.0, 1000.0))
    max_lead_deg: float = field(metadata=rule(0.0, 180.0))
    trunk_weight: float = field(default=0.3, metadata=rule(0.0, 10.0))
    trunk_twist_weight: float = field(default=0.3, metadata=rule(0.0, 10.0))
    edge_clearance: float = field(default=0.0, metadata=rule(0.0, 0.5))
    edge_band: float = field(default=0.0, metadata=rule(0.0, 0.5))
    edge_gain: float = field(default=0.0, metadata=rule(0.0, 100.0))


@dataclass(frozen=True)
class ActuationConfig:
    """PD torques: stiffness as a natural frequency per joint, a damping ratio, limits."""

    frequency_hz: Mapping[str, float] = field(metadata=rule(0.01, 100.0))
    damping_ratio: float = field(metadata=rule(0.0, 5.0))
    max_torque: float = field(metadata=rule(0.0, 10000.0, low_open=True))
    gravity_compensation: float = field(metadata=rule(0.0, 1.5))
    limit_soft_deg: float = field(metadata=rule(0.0, 45.0, low_open=True))
    limit_stiffness: float = field(metadata=rule(0.0, 1e5))
    limit_damping_ratio: float = field(metadata=rule(0.0, 5.0))
    limit_every_steps: int = field(metadata=rule(1, 100))
    damp_at_largest: tuple[str, ...] = field(default=(), metadata=rule(choices=BALL_JOINT_GROUPS))


@dataclass(frozen=True)
class PointerConfig:
    """The player's hand: a rigid body pulled to its input by a spring-damper coupling."""

    radius: float = field(metadata=rule(0.005, 0.5))
    mass: float = field(metadata=rule(0.001, 100.0))
    stiffness: float = field(metadata=rule(0.0, 1e6, low_open=True))
    damping_ratio: float = field(metadata=rule(0.0, 10.0))
    max_force: float = field(metadata=rule(0.0, 1e4, low_open=True))
    rot_damping: float = field(metadata=rule(0.0, 1.0))
    grab_gap: float = field(metadata=rule(0.0, 1.0))
    grab_max_force: float = field(metadata=rule(0.0, 1e4, low_open=True))
    start: tuple[float, ...] = field(metadata=rule(-WORLD_RADIUS, WORLD_RADIUS, length=3))


@dataclass(frozen=True)
class ObjectSpec:
    """An object placed in the scene: a label, an optional unique name, a pose (m, m/s)."""

    label: str
    position: tuple[float, ...] = field(metadata=rule(-WORLD_RADIUS, WORLD_RADIUS, length=3))
    name: str | None = None
    velocity: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(-MAX_SPEED, MAX_SPEED, length=3))


@dataclass(frozen=True)
class ObjectKind:
    """What an object of one label is made of."""

    radius: float = field(metadata=rule(0.005, 1.0))
    mass: float = field(metadata=rule(0.001, 100.0))
    color: tuple[float, ...] = field(metadata=rule(0.0, 1.0, length=3))
    friction: float = field(metadata=rule(0.0, 10.0))
    rolling_friction: float = field(metadata=rule(0.0, 1.0))
    edible: bool = False  # the creature eats it when it brings it to its mouth


@dataclass(frozen=True)
class HandsConfig:
    """The creature's hands: grasping what it reaches for, handling it, eating, being fed."""

    grasp: bool
    arrive_gap: float = field(metadata=rule(0.0, 0.5))
    close_time: float = field(metadata=rule(0.01, 5.0))
    grip_force: float = field(metadata=rule(0.0, 1e4, low_open=True))
    held_mass_share: float = field(metadata=rule(0.001, 1.0))
    look_point: tuple[float, ...] = field(metadata=rule(length=3))
    look_time: float = field(metadata=rule(0.0, 60.0))
    mouth_offset: tuple[float, ...] = field(metadata=rule(length=3))
    bites: int = field(metadata=rule(1, 100))
    eat_time: float = field(metadata=rule(0.1, 60.0))
    bite_gap: float = field(metadata=rule(0.0, 0.5))
    put_down_lift: float = field(metadata=rule(0.0, 0.5))
    regrasp_after: float = field(metadata=rule(0.0, 1e4))
    give_up_after: float = field(metadata=rule(0.1, 1e4))
    offer_distance: float = field(metadata=rule(0.0, 2.0))
    tug_time: float = field(metadata=rule(0.0, 10.0))
    tug_pull: float = field(metadata=rule(0.0, 100.0))
    offered_grip: float = field(metadata=rule(0.0, 1e4))
    sated_drop: float = field(metadata=rule(0.0, 100.0))
    sated_recovery: float = field(metadata=rule(0.1, 1e5))
    led_relax: float = field(metadata=rule(0.0, 1.0))
    both_hands_radius: float = field(metadata=rule(0.0, 10.0))
    both_hands_mass: float = field(metadata=rule(0.0, 1e4))
    offer_hold: float = field(default=0.0, metadata=rule(0.0, 2.0))
    touch_gap: float = field(default=0.0, metadata=rule(0.0, 0.5))
    offer_still_speed: float = field(default=0.0, metadata=rule(0.0, 10.0))


@dataclass(frozen=True)
class FeelingsConfig:
    """Startle, fright and mood: what drives them, how they decay, what they do to the body."""

    enabled: bool
    decay: float = field(metadata=rule(0.1, 1e4))
    startle_ttc: float = field(metadata=rule(0.0, 5.0))
    startle_range: float = field(metadata=rule(0.0, 5.0))
    face_radius: float = field(metadata=rule(0.0, 1.0))
    startle_hold: float = field(metadata=rule(0.0, 60.0))
    startle_arousal: float = field(metadata=rule(0.0, 1.0))
    blink_time: float = field(metadata=rule(0.0, 5.0))
    startle_lean_deg: float = field(metadata=rule(0.0, 45.0))
    fright_force: float = field(metadata=rule(0.0, 1e4))
    fright_hold: float = field(metadata=rule(0.0, 600.0))
    fright_lean_deg: float = field(metadata=rule(0.0, 45.0))
    fright_lean_time: float = field(metadata=rule(0.0, 600.0))
    gentle_force: float = field(metadata=rule(0.0, 1e4))
    gentle_valence: float = field(metadata=rule(0.0, 10.0))
    calm_time: float = field(metadata=rule(0.01, 1e4))
    novelty_arousal: float = field(metadata=rule(0.0, 1.0))
    eat_valence: float = field(metadata=rule(0.0, 2.0))
    breath_gain: float = field(metadata=rule(0.0, 10.0))
    reach_hurry: float = field(metadata=rule(0.0, 5.0))
    scared_arousal: float = field(metadata=rule(0.0, 1.0))
    content_valence: float = field(metadata=rule(0.0, 1.0))
    curious_arousal: float = field(metadata=rule(0.0, 1.0))


@dataclass(frozen=True)
class RestockConfig:
    """Apples that were eaten or left the table come back, rolling in from the side."""

    enabled: bool
    after: float = field(metadata=rule(0.0, 1e5))
    off_table_below: float = field(metadata=rule(0.0, 10.0))
    roll_from: float = field(metadata=rule(0.0, 2.0))
    roll_speed: float = field(metadata=rule(0.0, 10.0))


@dataclass(frozen=True)
class SceneConfig:
    """The table, the stand and the objects present at the start."""

    table_top: float = field(metadata=rule(-WORLD_RADIUS, WORLD_RADIUS))
    table_x: tuple[float, ...] = field(metadata=rule(-WORLD_RADIUS, WORLD_RADIUS, length=2))
    table_y: tuple[float, ...] = field(metadata=rule(-WORLD_RADIUS, WORLD_RADIUS, length=2))
    table_thickness: float = field(metadata=rule(0.001, 1.0))
    floor: float = field(metadata=rule(-WORLD_RADIUS, 0.0))
    rim_height: float = field(default=0.0, metadata=rule(0.0, 0.2))
    kinds: Mapping[str, ObjectKind] = field(default_factory=dict)
    objects: tuple[ObjectSpec, ...] = ()


@dataclass(frozen=True)
class Config:
    """Everything the creature and its world are tuned by."""

    seed: int = field(metadata=rule(0, MAX_SEED))
    physics: PhysicsConfig
    vision: VisionConfig
    touch: TouchConfig
    attention: AttentionConfig
    mind: MindConfig
    gaze: GazeConfig
    idle: IdleConfig
    reach: ReachConfig
    ik: IKConfig
    actuation: ActuationConfig
    pointer: PointerConfig
    scene: SceneConfig
    hands: HandsConfig
    restock: RestockConfig
    feelings: FeelingsConfig
    memory: MemoryConfig = field(default_factory=MemoryConfig)
    source: str = ""

    def with_overrides(self, overrides: Mapping[str, Any], source: str) -> Config:
        """A new Config with dotted keys replaced; the result is validated like a file."""
        plain = to_plain(self)
        plain.pop("source")
        for key, value in overrides.items():
            _check_known(plain, key, source)
            plain = set_dotted(plain, key, value)
        return config_from_dict(plain, source, self.source)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (what a saved profile or a session manifest holds)."""
        plain = to_plain(self)
        plain.pop("source")
        return plain


def _check_known(plain: Mapping[str, Any], dotted: str, source: str) -> None:
    """Refuse a dotted key that names nothing; a new label under top_down is allowed."""
    node: Any = plain
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
            continue
        if parts[:i] == ["attention", "top_down"] and i == len(parts) - 1:
            return
        raise SettingsError(source, dotted, "unknown key; see config/default.toml for the keys")


def config_from_dict(data: Mapping[str, Any], source: str, origin: str = "") -> Config:
    """Validate a whole config tree, collapsing scene objects and kinds into their types."""
    if not isinstance(data, Mapping):
        raise SettingsError(source, "", "expected a table")
    scene = data.get("scene")
    if isinstance(scene, Mapping):
        objects = scene.get("objects", [])
        if not isinstance(objects, list):
            raise SettingsError(source, "scene.objects", "expected an array of tables")
        kinds = scene.get("kinds", {})
        if not isinstance(kinds, Mapping):
            raise SettingsError(source, "scene.kinds", "expected a table of labels")
        built_kinds = {
            str(k): build(ObjectKind, v, source, f"scene.kinds.{k}") for k, v in kinds.items()
        }
        built_objects = tuple(
            build(ObjectSpec, o, source, f"scene.objects[{i}]") for i, o in enumerate(objects)
        )
        data = {**data, "scene": {**scene, "objects": (), "kinds": {}}}
        config = build(Config, {**data, "source": origin or source}, source)
        scene_config = replace(config.scene, objects=built_objects,
                               kinds=MappingProxyType(built_kinds))
        check_scene(scene_config, source)
        check_objects([(f"scene.objects[{i}]", o) for i, o in enumerate(built_objects)], scene_config, source)
        return replace(config, scene=scene_config)
    return build(Config, {**data, "source": origin or source}, source)


#: Keys a running simulation cannot take on: they shape the bodies, the clock or the PD gains,
#: which are built once at the start (`Runtime.reconfigure` passes the rest to the creature).
FIXED_WHILE_RUNNING = ("seed", "physics.", "scene.", "pointer.", "actuation.frequency_hz",
                       "actuation.damping_ratio", "actuation.damp_at_largest")


def check_live(keys: Sequence[str], source: str, prefix: str) -> None:
    """Refuse a change during a run of a key that only takes effect at the start."""
    for key in keys:
        if any(key == fixed.rstrip(".") or key.startswith(fixed) for fixed in FIXED_WHILE_RUNNING):
            raise SettingsError(source, f"{prefix}.{key}" if prefix else key,
                                "cannot change while running (it is built into the world or the creature at the "
                                "start); set it in the profile or the scenario's [set] instead; keys that can: "
                                "attention.*, mind.*, vision.*, touch.*, gaze.*, reach.*, ik.*, "
                                "actuation.max_torque, actuation.gravity_compensation")


def check_scene(scene: SceneConfig, source: str) -> None:
    """The table spans from low to high edge and stands above the floor."""
    for axis in ("x", "y"):
        low, high = getattr(scene, f"table_{axis}")
        if not high - low >= 0.05:
            raise SettingsError(source, f"scene.table_{axis}", f"expected [low, high] at least 0.05 m apart "
                                f"(the table's edges in m), got [{low}, {high}]")
    if not scene.floor < scene.table_top - scene.table_thickness:
        raise SettingsError(source, "scene.floor", f"the floor ({scene.floor} m) must be below the table's "
                            f"underside ({scene.table_top - scene.table_thickness:g} m)")


def table_gap(scene: SceneConfig, position: Sequence[float], radius: float) -> float:
    """Distance from a sphere's surface to the table box (negative: the sphere is inside it)."""
    center = [(scene.table_x[0] + scene.table_x[1]) / 2, (scene.table_y[0] + scene.table_y[1]) / 2,
              scene.table_top - scene.table_thickness / 2]
    half = [(scene.table_x[1] - scene.table_x[0]) / 2, (scene.table_y[1] - scene.table_y[0]) / 2,
            scene.table_thickness / 2]
    d = [abs(p - c) - h for p, c, h in zip(position, center, half, strict=True)]
    outside = math.sqrt(sum(max(v, 0.0) ** 2 for v in d))
    return (outside if outside > 0 else max(d)) - radius


def check_objects(objects: Sequence[tuple[str, ObjectSpec]], scene: SceneConfig, source: str,
                  taken: set[str] | None = None, each_other: bool = True) -> set[str]:
    """Known labels; names unique, not reserved; nothing starting inside the table (or, with
    `each_other`, inside another of these objects).  Returns the names given (as the world names them)."""
    names = set(RESERVED_NAMES) if taken is None else taken
    placed: list[tuple[str, str, ObjectSpec]] = []
    for key, obj in objects:
        if obj.label not in scene.kinds:
            raise SettingsError(source, f"{key}.label", f"unknown label {obj.label!r}; known: "
                                f"{', '.join(scene.kinds)}")
        if obj.name is not None and (obj.name in names or not obj.name.strip()):
            why = "is reserved for the world's own bodies" if obj.name in RESERVED_NAMES else "is already taken"
            raise SettingsError(source, f"{key}.name", f"{obj.name!r} {why}; every object needs a name of its own "
                                f"(not {', '.join(RESERVED_NAMES)})")
        name = obj.name or unique_name(obj.label, names)
        names.add(name)
        radius = scene.kinds[obj.label].radius
        gap = table_gap(scene, obj.position, radius)
        if gap < -OVERLAP_TOLERANCE:
            raise SettingsError(source, f"{key}.position", f"{list(obj.position)} puts {name!r} {-gap:.3f} m inside "
                                f"the table; place it clear (e.g. on the top, z = table_top + {radius:g})")
        if each_other:
            for other_key, other, spec in placed:
                apart = math.dist(obj.position, spec.position) - radius - scene.kinds[spec.label].radius
                if apart < -OVERLAP_TOLERANCE:
                    raise SettingsError(source, f"{key}.position", f"{list(obj.position)} puts {name!r} "
                                        f"{-apart:.3f} m inside {other!r} ({other_key}); place it clear")
        placed.append((key, name, obj))
    return names


def unique_name(label: str, taken: set[str]) -> str:
    """`label` if free, else `label-2`, `label-3`, ... (the world names unnamed objects so)."""
    if label not in taken:
        return label
    n = 2
    while f"{label}-{n}" in taken:
        n += 1
    return f"{label}-{n}"


def resolve_profile(name: str) -> Path:
    """A profile name (`paper`) or a path (`my.toml`, `/x/y.toml`) to its file."""
    candidate = Path(name)
    if candidate.suffix == ".toml" or candidate.parent != Path("."):
        return candidate
    return CONFIG_DIR / f"{name}.toml"


def load_config(profile: str | None = None) -> Config:
    """default.toml, with the named profile laid over it, validated and frozen."""
    base = read_toml(DEFAULT_PROFILE)
    source = str(DEFAULT_PROFILE)
    if profile and profile != "default":
        path = resolve_profile(profile)
        overlay = read_toml(path)
        _check_overlay(base, overlay, str(path), "")
        base = merge(base, overlay)
        source = str(path)
    return config_from_dict(base, source)


def _check_overlay(base: Mapping[str, Any], overlay: Mapping[str, Any], source: str, prefix: str) -> None:
    """A profile may only hold keys default.toml has (new top-down labels and kinds aside)."""
    for key, value in overlay.items():
        dotted = f"{prefix}.{key}" if prefix else key
        open_tables = ("attention.top_down", "scene.kinds", "scene.objects")
        if prefix in open_tables or dotted in ("scene.objects",):
            continue
        if key not in base:
            allowed = ", ".join(sorted(base))
            raise SettingsError(source, dotted, f"unknown key; allowed here: {allowed}")
        if isinstance(value, Mapping) and isinstance(base[key], Mapping):
            _check_overlay(base[key], value, source, dotted)
