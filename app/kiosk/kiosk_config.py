"""Kiosk settings: one typed, validated, frozen tree read from config/kiosk.toml.

A site may lay its own file over the shipped one (`--kiosk-config PATH` or the
VCREATURE_KIOSK_CONFIG variable); like profiles it may only hold keys that kiosk.toml has.
Every error is a `SettingsError` naming the file and the dotted key, which the CLI prints
as one line before exiting with code 2.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from app.config import CONFIG_DIR
from app.kiosk.pin import PinFormatError, parse_hash
from app.settings import SettingsError, build, merge, read_toml, rule

KIOSK_PROFILE = CONFIG_DIR / "kiosk.toml"
OVERLAY_ENV = "VCREATURE_KIOSK_CONFIG"
MODIFIERS = ("ctrl", "shift", "alt", "super")


@dataclass(frozen=True)
class DisplayConfig:
    """Where the exhibit window goes."""

    monitor: int = field(metadata=rule(0, 16))
    fullscreen: bool = True


@dataclass(frozen=True)
class IdleConfig:
    """When nobody is there: idle behaviour, then a smooth reset to the initial scene."""

    behaviour_after: float = field(metadata=rule(0.0, 3600.0))
    reset_after: float = field(metadata=rule(1.0, 86400.0))
    blend: float = field(metadata=rule(0.1, 30.0))
    settle: float = field(metadata=rule(0.0, 30.0))
    session_gap: float = field(metadata=rule(1.0, 86400.0))
    attention_gain: float = field(metadata=rule(1.0, 20.0))
    park_duration: float = field(metadata=rule(0.1, 30.0))
    move_speed: float = field(metadata=rule(0.0, 10.0))
    throw_speed: float = field(metadata=rule(0.0, 50.0))
    object_tolerance: float = field(metadata=rule(0.0, 1.0, low_open=True))
    joint_tolerance_deg: float = field(metadata=rule(0.0, 90.0, low_open=True))


@dataclass(frozen=True)
class AttractConfig:
    """The caption shown to passers-by while the exhibit is idle."""

    enabled: bool
    caption: str
    after: float = field(metadata=rule(0.0, 3600.0))


@dataclass(frozen=True)
class OperatorConfig:
    """The hidden operator menu: a key chord, then the PIN (stored hashed)."""

    chord: str
    pin_hash: str
    pin_timeout: float = field(metadata=rule(1.0, 600.0))
    menu_timeout: float = field(metadata=rule(5.0, 3600.0))
    max_attempts: int = field(metadata=rule(1, 100))
    lockout: float = field(metadata=rule(0.0, 86400.0))


@dataclass(frozen=True)
class StabilityConfig:
    """Bounds past which the simulation is considered broken and is repaired."""

    check_finite: bool
    max_joint_speed: float = field(metadata=rule(0.0, 1e4, low_open=True))
    speed_grace_ticks: int = field(metadata=rule(1, 1000))
    max_link_distance: float = field(metadata=rule(0.0, 100.0, low_open=True))
    max_object_distance: float = field(metadata=rule(0.0, 1000.0, low_open=True))


@dataclass(frozen=True)
class CountersConfig:
    """Anonymous operation counters in SQLite, aggregated per hour."""

    db: str
    flush_every: float = field(metadata=rule(1.0, 3600.0))
    retention_days: int = field(metadata=rule(1, 3650))


@dataclass(frozen=True)
class LogConfig:
    """Rotating log files: disk use is at most max_bytes * (backups + 1)."""

    dir: str
    max_bytes: int = field(metadata=rule(1024, 1 << 30))
    backups: int = field(metadata=rule(0, 100))


@dataclass(frozen=True)
class WatchdogConfig:
    """How often the frame loop tells systemd it is alive."""

    interval: float = field(metadata=rule(0.05, 600.0))


@dataclass(frozen=True)
class InputConfig:
    """What the operator menu switches between: input devices and creature profiles (the first
    of each at start)."""

    devices: tuple[str, ...]
    profiles: tuple[str, ...]


@dataclass(frozen=True)
class KioskConfig:
    """All kiosk settings."""

    display: DisplayConfig
    idle: IdleConfig
    attract: AttractConfig
    operator: OperatorConfig
    stability: StabilityConfig
    counters: CountersConfig
    logs: LogConfig
    watchdog: WatchdogConfig
    input: InputConfig
    source: str = ""

    @property
    def counters_path(self) -> Path:
        """The counters database, with ~ and $VARS expanded."""
        return expand(self.counters.db)

    @property
    def log_dir(self) -> Path:
        """The log folder, with ~ and $VARS expanded."""
        return expand(self.logs.dir)


def expand(path: str) -> Path:
    """A configured path with `~` and `$VAR` expanded."""
    return Path(os.path.expandvars(os.path.expanduser(path)))


def parse_chord(text: str) -> tuple[frozenset[str], str]:
    """'ctrl+shift+o' to ({'ctrl', 'shift'}, 'o'); ValueError saying what is allowed."""
    parts = [p.strip().lower() for p in text.split("+")]
    if len(parts) < 2 or any(not p for p in parts):
        raise ValueError("expected modifiers and a key joined by '+', e.g. 'ctrl+shift+o'")
    *mods, key = parts
    bad = [m for m in mods if m not in MODIFIERS]
    if bad:
        raise ValueError(f"unknown modifier {bad[0]!r}; allowed: {', '.join(MODIFIERS)}")
    if len(set(mods)) != len(mods):
        raise ValueError("a modifier is repeated")
    function_key = key.startswith("f") and key[1:].isdigit() and 1 <= int(key[1:]) <= 12
    if not ((len(key) == 1 and key.isascii() and key.isalnum()) or function_key):
        raise ValueError(f"the key must be a letter, a digit or f1..f12, got {key!r}")
    if "ctrl" not in mods and "alt" not in mods and "super" not in mods:
        raise ValueError("needs ctrl, alt or super, so that a visitor's typing cannot hit it")
    return frozenset(mods), key


def _check(config: KioskConfig, source: str) -> KioskConfig:
    """Rules that span keys or parse strings."""
    try:
        parse_chord(config.operator.chord)
    except ValueError as error:
        raise SettingsError(source, "operator.chord", str(error)) from None
    if config.operator.pin_hash:
        try:
            parse_hash(config.operator.pin_hash)
        except PinFormatError as error:
            raise SettingsError(source, "operator.pin_hash", str(error)) from None
    idle = config.idle
    if idle.reset_after <= idle.behaviour_after:
        raise SettingsError(source, "idle.reset_after",
                            f"must be longer than idle.behaviour_after ({idle.behaviour_after})")
    if not config.counters.db.strip():
        raise SettingsError(source, "counters.db", "expected a file path")
    if not config.logs.dir.strip():
        raise SettingsError(source, "logs.dir", "expected a folder path")
    _check_input(config.input, source)
    return config


#: Input device names besides the HID profiles in config/devices.
BUILT_IN_DEVICES = ("mouse", "simulated", "auto")


def _check_input(inputs: InputConfig, source: str) -> None:
    """Every device a known one, every profile one that loads."""
    from app.config import load_config
    from app.devices.profiles import load_profiles

    if not inputs.devices:
        raise SettingsError(source, "input.devices", "expected at least one device, e.g. [\"mouse\"]")
    known = BUILT_IN_DEVICES + tuple(p.name for p in load_profiles())
    for i, name in enumerate(inputs.devices):
        if name not in known:
            raise SettingsError(source, f"input.devices[{i}]", f"unknown device {name!r}; allowed: {', '.join(known)}")
    if not inputs.profiles:
        raise SettingsError(source, "input.profiles", "expected at least one profile, e.g. [\"default\"]")
    for i, name in enumerate(inputs.profiles):
        try:
            load_config(name)
        except SettingsError as error:
            raise SettingsError(source, f"input.profiles[{i}]", f"profile {name!r} does not load ({error})") from None


def kiosk_from_dict(data: Mapping[str, Any], source: str) -> KioskConfig:
    """Validate a whole kiosk tree."""
    return _check(build(KioskConfig, {**data, "source": source}, source), source)


def _check_overlay(base: Mapping[str, Any], overlay: Mapping[str, Any], source: str, prefix: str = "") -> None:
    for key, value in overlay.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if key not in base:
            raise SettingsError(source, dotted, f"unknown key; allowed here: {', '.join(sorted(base))}")
        if isinstance(value, Mapping) and isinstance(base[key], Mapping):
            _check_overlay(base[key], value, source, dotted)


def load_kiosk_config(overlay: str | Path | None = None, base: Path = KIOSK_PROFILE) -> KioskConfig:
    """config/kiosk.toml with an optional site file laid over it (argument, else $VCREATURE_KIOSK_CONFIG)."""
    data = read_toml(base)
    source = str(base)
    chosen = overlay if overlay is not None else os.environ.get(OVERLAY_ENV) or None
    if chosen is not None:
        path = Path(chosen)
        extra = read_toml(path)
        _check_overlay(data, extra, str(path))
        data = merge(data, extra)
        source = str(path)
    return kiosk_from_dict(data, source)


def with_kiosk_overrides(config: KioskConfig, **sections: Mapping[str, Any]) -> KioskConfig:
    """A copy with some keys of some sections replaced (for tests and the soak run)."""
    updated = config
    for name, values in sections.items():
        updated = replace(updated, **{name: replace(getattr(updated, name), **values)})
    return _check(updated, config.source)
