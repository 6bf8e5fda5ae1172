"""The creature's configuration: one typed, validated, frozen tree loaded from TOML profiles.

`config/default.toml` holds every key with a line on why it has its value; any other
profile (`config/paper.toml`, a saved profile, a path) is laid over it and may hold only
keys that default.toml has.  The dotted keys (`attention.k_T`, `attention.top_down.redapple`,
`mind.t_look`, `vision.fov_deg`, ...) are what scenarios, the overlay and studies set.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from app.settings import SettingsError, build, merge, read_toml, rule, set_dotted, to_plain

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
DEFAULT_PROFILE = CONFIG_DIR / "default.toml"


@dataclass(frozen=True)
class PhysicsConfig:
    """Fixed-step simulation: time step, control period in whole steps, solver."""

    dt: float = field(metadata=rule(1e-4, 0.002))
    control_steps: int = field(metadata=rule(1, 1000))
    solver_iterations: int = field(metadata=rule(1, 500))
    max_catch_up_steps: int = field(metadata=rule(1, 100000))

    @property
    def control_dt(self) -> float:
        """The control period in seconds: a whole multiple of the physics step."""
        return self.dt * self.control_steps


@dataclass(frozen=True)
class VisionConfig:
    """Eq. 1 and 3: what the eyes can see."""

    fov_deg: float = field(metadata=rule(0.0, 360.0, low_open=True))
    max_range: float = field(metadata=rule(0.0, 100.0, low_open=True))


@dataclass(frozen=True)
class TouchConfig:
    """Eq. 2: contacts on the creature's bodies and their pressure (Hertz contact)."""

    min_force: float = field(metadata=rule(0.0, 100.0))
    object_modulus: float = field(metadata=rule(1e3, 1e12))


@dataclass(frozen=True)
class AttentionConfig:
    """Eq. 4 to 7: bottom-up gains and the character's top-down interest per label."""

    k_T: float = field(metadata=rule(0.0, 1e6))
    k_S: float = field(metadata=rule(0.0, 1e6))
    k_R: float = field(metadata=rule(0.0, 1e6))
    k_P: float = field(metadata=rule(0.0, 1e6))
    top_down: Mapping[str, float] = field(metadata=rule(-1e6, 1e6))
    focus_hysteresis: float = field(metadata=rule(0.0, 10.0))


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
class ReachConfig:
    """Reaching movement controller: minimum-jerk hand trajectories."""

    max_distance: float = field(metadata=rule(0.0, 10.0))
    duration_min: float = field(metadata=rule(0.05, 10.0))
    duration_per_m: float = field(metadata=rule(0.0, 100.0))
    replan_distance: float = field(metadata=rule(0.0, 1.0))
    wait_speed: float = field(metadata=rule(0.0, 100.0))
    grasp_offset: float = field(metadata=rule(0.0, 1.0))


@dataclass(frozen=True)
class IKConfig:
    """Damped least squares IK: J^T (J J^T + lambda^2 I)^-1 e."""

    damping: float = field(metadata=rule(0.0, 10.0))
    max_step_deg: float = field(metadata=rule(0.1, 45.0))
    null_space_gain: float = field(metadata=rule(0.0, 100.0))
    task_gain: float = field(metadata=rule(0.0, 1000.0))
    max_lead_deg: float = field(metadata=rule(0.0, 180.0))


@dataclass(frozen=True)
class ActuationConfig:
    """PD torques: stiffness as a natural frequency per joint, a damping ratio, limits."""

    frequency_hz: Mapping[str, float] = field(metadata=rule(0.01, 100.0))
    damping_ratio: float = field(metadata=rule(0.0, 5.0))
    max_torque: float = field(metadata=rule(0.0, 10000.0, low_open=True))
    gravity_compensation: float = field(metadata=rule(0.0, 1.5))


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
    start: tuple[float, ...] = field(metadata=rule(length=3))


@dataclass(frozen=True)
class ObjectSpec:
    """An object placed in the scene: a label, an optional unique name, a pose."""

    label: str
    position: tuple[float, ...] = field(metadata=rule(length=3))
    name: str | None = None
    velocity: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(length=3))


@dataclass(frozen=True)
class ObjectKind:
    """What an object of one label is made of."""

    radius: float = field(metadata=rule(0.005, 1.0))
    mass: float = field(metadata=rule(0.001, 100.0))
    color: tuple[float, ...] = field(metadata=rule(0.0, 1.0, length=3))
    friction: float = field(metadata=rule(0.0, 10.0))
    rolling_friction: float = field(metadata=rule(0.0, 1.0))


@dataclass(frozen=True)
class SceneConfig:
    """The table, the stand and the objects present at the start."""

    table_top: float
    table_x: tuple[float, ...] = field(metadata=rule(length=2))
    table_y: tuple[float, ...] = field(metadata=rule(length=2))
    table_thickness: float = field(metadata=rule(0.001, 1.0))
    floor: float = field(metadata=rule(-100.0, 0.0))
    rim_height: float = field(default=0.0, metadata=rule(0.0, 0.2))
    kinds: Mapping[str, ObjectKind] = field(default_factory=dict)
    objects: tuple[ObjectSpec, ...] = ()


@dataclass(frozen=True)
class Config:
    """Everything the creature and its world are tuned by."""

    seed: int = field(metadata=rule(0, 2**63 - 1))
    physics: PhysicsConfig
    vision: VisionConfig
    touch: TouchConfig
    attention: AttentionConfig
    mind: MindConfig
    gaze: GazeConfig
    reach: ReachConfig
    ik: IKConfig
    actuation: ActuationConfig
    pointer: PointerConfig
    scene: SceneConfig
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
        for i, obj in enumerate(built_objects):
            if obj.label not in built_kinds and obj.label != "pointer":
                raise SettingsError(source, f"scene.objects[{i}].label",
                                    f"unknown label {obj.label!r}; known: {', '.join(built_kinds)}")
        data = {**data, "scene": {**scene, "objects": (), "kinds": {}}}
        config = build(Config, {**data, "source": origin or source}, source)
        scene_config = replace(config.scene, objects=built_objects,
                               kinds=MappingProxyType(built_kinds))
        return replace(config, scene=scene_config)
    return build(Config, {**data, "source": origin or source}, source)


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
