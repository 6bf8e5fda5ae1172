"""Device profiles: one TOML file under config/devices/ describes a HID device entirely.

A profile names the device (vendor and product id), its kind ("spacemouse": 6-DOF input
without force; "haptic": a device that takes force), where each value sits in its input
reports (report id, byte offset, binary type, scale, sign), where force and torque go in its
output reports, and its limits, which become the device's `DeviceSpec`; a 3Dconnexion profile
names its `layout` instead of listing the axes (app/devices/layouts.py), and any profile may say
what its buttons do ([buttons]) and how its frame sits in the exhibit ([workspace]).  Offsets count from
the first byte of the buffer hidapi reads or writes: for numbered reports byte 0 is the
report id; report 0 means the device does not number its reports.  Loading goes through
app/settings.py, so a bad profile gives one message naming the file, the key and what is
allowed.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field, replace
from pathlib import Path

from app.devices.base import DeviceSpec
from app.devices.layouts import LAYOUTS, expand_layout
from app.settings import SettingsError, build, read_toml, rule, to_plain

PROFILE_DIR = Path(__file__).resolve().parents[2] / "config" / "devices"

#: Binary field types and their struct formats (little/big endian as the name says).
TYPES: dict[str, str] = {
    "uint8": "<B", "int8": "<b", "int16le": "<h", "int16be": ">h", "uint16le": "<H",
    "int32le": "<i", "uint32le": "<I", "float32le": "<f",
}
INTEGER_TYPES = tuple(name for name in TYPES if name != "float32le")


def type_size(name: str) -> int:
    """Bytes taken by a field of this type."""
    return struct.calcsize(TYPES[name])


@dataclass(frozen=True)
class FieldLayout:
    """One input value: raw = the `type` at `offset` of report `report`; value = raw*scale*sign."""

    report: int = field(metadata=rule(0, 255))
    offset: int = field(metadata=rule(0, 1023))
    type: str = field(metadata=rule(choices=tuple(TYPES)))
    scale: float = field(default=1.0, metadata=rule(-1e9, 1e9))
    sign: int = field(default=1, metadata=rule(-1, 1))


@dataclass(frozen=True)
class AxesLayout:
    """Three values along the device's x (right), y (away from the user) and z (up) axes."""

    x: FieldLayout
    y: FieldLayout
    z: FieldLayout


@dataclass(frozen=True)
class QuaternionLayout:
    """An orientation quaternion (x, y, z, w); the parsed value is normalised."""

    x: FieldLayout
    y: FieldLayout
    z: FieldLayout
    w: FieldLayout


@dataclass(frozen=True)
class ButtonsLayout:
    """The button bitmask: an integer field whose bit i is button i."""

    report: int = field(metadata=rule(0, 255))
    offset: int = field(metadata=rule(0, 1023))
    type: str = field(default="uint8", metadata=rule(choices=INTEGER_TYPES))


@dataclass(frozen=True)
class ReportLength:
    """The exact length (bytes, id included) a report must have; others are dropped."""

    report: int = field(metadata=rule(0, 255))
    length: int = field(metadata=rule(1, 1024))


@dataclass(frozen=True)
class InputLayout:
    """Where the device reports its pose and buttons.

    `rotation` is three axes: for a SpaceMouse the cap's twist (rate or position, see
    [spacemouse]); for a haptic device a rotation vector in rad.  `orientation` is a quaternion.
    `lengths` pins reports to an exact length (a report of another model, sharing the id but
    not the layout, is then dropped); a report without one needs only to hold its fields.
    `battery` is the charge in percent (a wireless model's report 0x17); `known` lists other
    input report ids the device sends that carry nothing used here (recognised, not dropped).
    """

    position: AxesLayout | None = None
    rotation: AxesLayout | None = None
    orientation: QuaternionLayout | None = None
    buttons: ButtonsLayout | None = None
    battery: ButtonsLayout | None = None
    known: tuple[int, ...] = field(default=(), metadata=rule(0, 255))
    lengths: tuple[ReportLength, ...] = ()


@dataclass(frozen=True)
class WrenchLayout:
    """One output vector: value*scale written as `type` at three offsets of report `report`."""

    report: int = field(metadata=rule(0, 255))
    length: int = field(metadata=rule(1, 1024))
    offsets: tuple[int, ...] = field(metadata=rule(0, 1023, length=3))
    type: str = field(metadata=rule(choices=tuple(TYPES)))
    scale: float = field(metadata=rule(-1e9, 1e9))


@dataclass(frozen=True)
class OutputLayout:
    """Where force (N) and torque (N m) go; absent: the device takes no force or torque."""

    force: WrenchLayout | None = None
    torque: WrenchLayout | None = None


@dataclass(frozen=True)
class Limits:
    """The device's safe limits: what the safety filter and the coupling gain respect."""

    max_force: float = field(default=0.0, metadata=rule(0.0, 100.0))
    max_stiffness: float = field(default=0.0, metadata=rule(0.0, 1e5))
    max_damping: float = field(default=0.0, metadata=rule(0.0, 1e3))
    workspace_radius: float = field(default=0.1, metadata=rule(0.0, 10.0, low_open=True))
    max_torque: float = field(default=0.0, metadata=rule(0.0, 10.0))


@dataclass(frozen=True)
class SpaceMouseSettings:
    """How a SpaceMouse cap's deflection (scaled so full deflection is about 1) becomes a pose.

    "rate": deflection is velocity (speed m/s, turn_speed rad/s at full deflection), integrated
    and kept inside the workspace radius; "position": deflection is position (full deflection at
    the workspace radius, max_angle rad of rotation).
    `deadband` is ignored around the rest position, `curve` the exponent of the response past it
    (1: linear; 2: half deflection gives a quarter of the speed, for fine moves near rest).  In
    rate mode a cap that stops reporting for `stale_periods` report periods (`report_period`
    s: a deflected cap reports every period, a wireless one out of range stops) counts as released.
    """

    mode: str = field(metadata=rule(choices=("rate", "position")))
    speed: float = field(default=0.3, metadata=rule(0.0, 10.0))
    turn_speed: float = field(default=1.5, metadata=rule(0.0, 50.0))
    max_angle: float = field(default=0.8, metadata=rule(0.0, 3.14159))
    deadband: float = field(default=0.03, metadata=rule(0.0, 0.9))
    curve: float = field(default=1.0, metadata=rule(1.0, 4.0))
    report_period: float = field(default=0.008, metadata=rule(0.0005, 1.0))
    stale_periods: float = field(default=3.0, metadata=rule(0.0, 100.0))  # 0: never stale


@dataclass(frozen=True)
class ButtonActions:
    """What the device's buttons do: button `grab` (bit index; -1: none) grasps the apple in
    reach; "hold" lets go when it comes up, "toggle" on the next press."""

    grab: int = field(default=0, metadata=rule(-1, 63))
    mode: str = field(default="hold", metadata=rule(choices=("hold", "toggle")))


@dataclass(frozen=True)
class WorkspaceMapping:
    """How the device frame sits in the exhibit, on top of the exhibit's own mapping (the
    visitor facing the creature): `scale` world metres per device metre (0: the device's
    workspace radius spans the exhibit's reach), `offset` metres added to the exhibit's centre
    (world frame), `rotation` a rotation vector in degrees turning the device frame (world frame,
    e.g. [0, 0, 90] for a device placed sideways)."""

    scale: float = field(default=0.0, metadata=rule(0.0, 1000.0))
    offset: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(-10.0, 10.0, length=3))
    rotation: tuple[float, ...] = field(default=(0.0, 0.0, 0.0), metadata=rule(-360.0, 360.0, length=3))


@dataclass(frozen=True)
class Profile:
    """A HID device described by one TOML file."""

    name: str
    vendor_id: int = field(metadata=rule(0, 0xFFFF))
    product_id: int = field(metadata=rule(0, 0xFFFF))
    kind: str = field(metadata=rule(choices=("spacemouse", "haptic")))
    input: InputLayout
    limits: Limits
    title: str = ""
    example: bool = False
    output: OutputLayout = OutputLayout()
    spacemouse: SpaceMouseSettings | None = None
    buttons: ButtonActions = ButtonActions()
    workspace: WorkspaceMapping = WorkspaceMapping()
    source: str = ""

    @property
    def spec(self) -> DeviceSpec:
        """The DeviceSpec this profile declares: inputs and force from its layouts, its limits."""
        lim = self.limits
        return DeviceSpec(
            name=self.name,
            has_position=self.input.position is not None,
            has_rotation=self.input.rotation is not None or self.input.orientation is not None,
            has_force=self.output.force is not None,
            max_force=lim.max_force, max_stiffness=lim.max_stiffness, max_damping=lim.max_damping,
            workspace_radius=lim.workspace_radius,
            max_torque=lim.max_torque if self.output.torque is not None else 0.0,
        )

    def matches(self, vendor_id: int, product_id: int) -> bool:
        """Whether a connected device with these ids is the one this profile describes."""
        return self.vendor_id == vendor_id and self.product_id == product_id

    @property
    def ids(self) -> str:
        """The ids as lsusb shows them: 'vvvv:pppp'."""
        return f"{self.vendor_id:04x}:{self.product_id:04x}"


def input_fields(layout: InputLayout) -> list[tuple[str, FieldLayout | ButtonsLayout]]:
    fields: list[tuple[str, FieldLayout | ButtonsLayout]] = []
    for group in ("position", "rotation", "orientation"):
        axes = getattr(layout, group)
        if axes is not None:
            names = ("x", "y", "z", "w") if group == "orientation" else ("x", "y", "z")
            fields += [(f"input.{group}.{n}", getattr(axes, n)) for n in names]
    if layout.buttons is not None:
        fields.append(("input.buttons", layout.buttons))
    if layout.battery is not None:
        fields.append(("input.battery", layout.battery))
    return fields


def _check(profile: Profile, source: str) -> None:
    """Rules across keys that a single field's metadata cannot say."""
    inp, out = profile.input, profile.output
    fields = input_fields(inp)
    for key, spec in fields:
        if isinstance(spec, FieldLayout) and spec.sign not in (-1, 1):
            raise SettingsError(source, f"{key}.sign", f"expected 1 or -1, got {spec.sign!r}")
        if spec.report != 0 and spec.offset < 1:
            raise SettingsError(source, f"{key}.offset",
                                f"byte 0 of report {spec.report} is the report id; expected >= 1")
    reports = {spec.report for _, spec in fields}
    for i, report in enumerate(inp.known):
        if report in reports:
            raise SettingsError(source, f"input.known[{i}]",
                                f"report {report} carries input fields; list only reports that carry none")
    if 0 in reports and len(reports) > 1:
        raise SettingsError(source, "input", "report 0 (unnumbered reports) cannot be mixed with "
                            f"numbered reports, got reports {sorted(reports)}")
    for i, pinned in enumerate(inp.lengths):
        sizes = [s.offset + type_size(s.type) for _, s in fields if s.report == pinned.report]
        need = max(sizes, default=None)
        if need is None:
            raise SettingsError(source, f"input.lengths[{i}].report",
                                f"no input field is in report {pinned.report}")
        if pinned.length < need:
            raise SettingsError(source, f"input.lengths[{i}].length",
                                f"report {pinned.report}'s fields need {need} bytes, got {pinned.length}")
    if inp.position is None and inp.rotation is None and inp.orientation is None:
        raise SettingsError(source, "input", "expected at least one of position, rotation, orientation")
    if inp.rotation is not None and inp.orientation is not None:
        raise SettingsError(source, "input.orientation", "give rotation or orientation, not both")
    if profile.kind == "spacemouse":
        if profile.spacemouse is None:
            raise SettingsError(source, "spacemouse", "is missing (a spacemouse profile needs its mode)")
        if inp.orientation is not None:
            raise SettingsError(source, "input.orientation", "a spacemouse reports rotation, not orientation")
        if out.force is not None or out.torque is not None:
            raise SettingsError(source, "output", "a spacemouse takes no force; remove the output table")
    elif profile.spacemouse is not None:
        raise SettingsError(source, "spacemouse", "only a spacemouse profile has this table")
    for name in ("force", "torque"):
        wrench = getattr(out, name)
        if wrench is None:
            continue
        size = type_size(wrench.type)
        first = 1  # byte 0 is the report id (0 for unnumbered reports, as hidapi writes it)
        for i, offset in enumerate(wrench.offsets):
            if offset < first or offset + size > wrench.length:
                raise SettingsError(source, f"output.{name}.offsets[{i}]",
                                    f"expected {first} to {wrench.length - size} for type {wrench.type} "
                                    f"in a {wrench.length}-byte report, got {offset}")
    if out.force is not None:
        if profile.limits.max_force <= 0 or profile.limits.max_stiffness <= 0:
            raise SettingsError(source, "limits", "a device that takes force needs max_force > 0 "
                                "and max_stiffness > 0")
    if out.force is not None and out.torque is not None and out.force.report == out.torque.report:
        if out.force.length != out.torque.length:
            raise SettingsError(source, "output.torque.length",
                                f"shares report {out.force.report} with force, so expected "
                                f"{out.force.length}, got {out.torque.length}")
    if out.torque is not None and profile.limits.max_torque <= 0:
        raise SettingsError(source, "limits.max_torque", "a device that takes torque needs max_torque > 0")


def load_profile(path: Path) -> Profile:
    """Read and validate one profile file (SettingsError naming file and key if it is bad)."""
    source = str(path)
    data = read_toml(path)
    if "source" in data:
        raise SettingsError(source, "source", "is set by the loader, not by the file")
    data = expand_layout(data, source)
    profile = build(Profile, data, source)
    _check(profile, source)
    return replace(profile, source=source)


def with_layout(profile: Profile, name: str) -> Profile:
    """The profile read with layout `name` instead of its own (buttons, battery, known kept)."""
    own = {key: to_plain(getattr(profile.input, key)) for key in ("buttons", "battery", "known")
           if getattr(profile.input, key)}
    return replace(profile, input=build(InputLayout, {**LAYOUTS[name], **own}, profile.source or profile.name))


def load_profiles(directory: Path = PROFILE_DIR) -> tuple[Profile, ...]:
    """Every profile in a directory (*.toml, sorted by file name); names must be unique."""
    profiles: list[Profile] = []
    seen: dict[str, str] = {}
    for path in sorted(directory.glob("*.toml")):
        profile = load_profile(path)
        if profile.name in seen:
            raise SettingsError(str(path), "name",
                                f"{profile.name!r} is already used by {seen[profile.name]}")
        seen[profile.name] = str(path)
        profiles.append(profile)
    return tuple(profiles)


def find_profile(name: str, profiles: tuple[Profile, ...]) -> Profile | None:
    """The profile with this name (or whose ids 'vvvv:pppp' are given), if any."""
    for profile in profiles:
        if name in (profile.name, profile.ids):
            return profile
    return None


def match_profile(vendor_id: int, product_id: int, profiles: tuple[Profile, ...]) -> Profile | None:
    """The profile describing a connected device with these ids, if any."""
    return next((p for p in profiles if p.matches(vendor_id, product_id)), None)
