"""Protocol files (`config/studies/NAME.toml`): profile, duration, timed parameter changes.

A protocol names the config profile a session runs with, how long it lasts, and a schedule
of dotted-key changes: explicit `[[schedule]]` steps, `[[ramp]]`s (a key raised in equal
steps at a fixed interval, as the paper raised the apple's top-down attention every minute),
and optionally `[[conditions]]` counterbalanced by the participant code's number.  Every
change is tried on the profile's config at load time, so a bad key or value is reported
with the protocol file and the key before a participant sits down.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from app.bounds import MAX_DURATION, MAX_SEED
from app.config import CONFIG_DIR, Config, check_live, load_config, resolve_profile
from app.settings import SettingsError, build, flatten_dotted, read_toml, rule

STUDY_DIR = CONFIG_DIR / "studies"
COUNTERBALANCE = ("none", "between", "within")
CODE_PATTERN = re.compile(r"[A-Z]{1,4}[0-9]{1,4}")  # matched whole (fullmatch): no trailing newline
#: The most steps a protocol may expand to: one every second for a day is far more than any study.
MAX_STEPS = 100_000


@dataclass(frozen=True)
class Ramp:
    """A key set to `start`, `start + step`, ... every `every` seconds from `begin` on."""

    key: str
    start: float = field(metadata=rule(-1e6, 1e6))
    step: float = field(metadata=rule(-1e6, 1e6))
    every: float = field(metadata=rule(0.0, MAX_DURATION, low_open=True))
    begin: float = field(default=0.0, metadata=rule(0.0, MAX_DURATION))
    count: int | None = field(default=None, metadata=rule(1, MAX_STEPS))


@dataclass(frozen=True)
class Condition:
    """One counterbalanced condition: keys set when it starts, and its own ramps."""

    name: str
    ramp: tuple[Ramp, ...] = ()


@dataclass(frozen=True)
class Step:
    """One expanded schedule step: at time `t`, set these dotted keys."""

    t: float
    changes: Mapping[str, Any]
    label: str


@dataclass(frozen=True)
class Protocol:
    """A validated protocol file; `steps_for(code)` is the schedule one participant gets."""

    name: str
    duration: float = field(metadata=rule(0.0, MAX_DURATION, low_open=True))
    profile: str | None = None
    seed: int | None = field(default=None, metadata=rule(0, MAX_SEED))
    description: str = ""
    counterbalance: str = field(default="none", metadata=rule(choices=COUNTERBALANCE))
    block: float | None = field(default=None, metadata=rule(0.0, MAX_DURATION, low_open=True))
    ramp: tuple[Ramp, ...] = ()
    source: str = ""
    schedule: tuple[Step, ...] = ()
    conditions: tuple[Condition, ...] = ()
    condition_sets: tuple[Mapping[str, Any], ...] = ()

    def condition_order(self, code: str) -> tuple[str, ...]:
        """Which conditions this participant gets, in order (empty without counterbalancing)."""
        if self.counterbalance == "none" or not self.conditions:
            return ()
        n = participant_number(code)
        k = len(self.conditions)
        if self.counterbalance == "between":
            return (self.conditions[(n - 1) % k].name,)
        return tuple(self.conditions[i].name for i in latin_row(k, (n - 1) % (k if k % 2 == 0 else 2 * k)))

    def steps_for(self, code: str) -> tuple[Step, ...]:
        """The whole schedule for one participant, sorted by time, steps at one time merged."""
        steps = list(self.schedule) + ramp_steps(self.ramp, 0.0, self.duration, "ramp")
        by_name = {c.name: (c, s) for c, s in zip(self.conditions, self.condition_sets, strict=True)}
        span = self.block if self.counterbalance == "within" and self.block else self.duration
        for i, name in enumerate(self.condition_order(code)):
            condition, changes = by_name[name]
            begin = i * span
            if begin >= self.duration:
                break
            end = min(begin + span, self.duration)
            if changes:
                steps.append(Step(begin, dict(changes), f"condition {name}"))
            steps += ramp_steps(condition.ramp, begin, end, f"condition {name} ramp")
        return merge_steps(steps)


def ramp_steps(ramps: tuple[Ramp, ...], begin: float, end: float, label: str) -> list[Step]:
    """Ramps expanded into steps in [begin, end): times are relative to `begin`."""
    out = []
    for ramp in ramps:
        k = 0
        while (ramp.count is None or k < ramp.count) and k < MAX_STEPS:
            t = begin + ramp.begin + k * ramp.every
            if t >= end - 1e-9:
                break
            value = ramp.start + k * ramp.step
            out.append(Step(t, {ramp.key: round(value, 12)}, f"{label} {ramp.key} step {k + 1}"))
            k += 1
    return out


class StepConflict(ValueError):
    """Two steps at one time set one key to different values."""


def merge_steps(steps: list[Step]) -> tuple[Step, ...]:
    """Steps sorted by time; steps at the same time become one (labels joined).  Two that set one
    key to different values at one time are a StepConflict: which should win is not said."""
    merged: list[Step] = []
    for step in sorted(steps, key=lambda s: s.t):
        if merged and abs(merged[-1].t - step.t) < 1e-9:
            last = merged[-1]
            for key, value in step.changes.items():
                if key in last.changes and last.changes[key] != value:
                    raise StepConflict(f"at t={step.t:g} s, '{last.label}' sets {key} = {last.changes[key]!r} but "
                                       f"'{step.label}' sets it to {value!r}; give them different times")
            merged[-1] = Step(last.t, {**last.changes, **step.changes}, f"{last.label}; {step.label}")
        else:
            merged.append(step)
    return tuple(merged)


def latin_row(k: int, row: int) -> list[int]:
    """Row `row` of a balanced Latin square of order k (Williams design; k odd uses 2k rows)."""
    base = [0]
    lo, hi = 1, k - 1
    for j in range(1, k):
        if j % 2 == 1:
            base.append(lo)
            lo += 1
        else:
            base.append(hi)
            hi -= 1
    order = [(b + row) % k for b in base]
    return order[::-1] if row >= k else order


def check_code(code: str) -> str:
    """A participant code such as P01: letters then digits, never a name; SettingsError otherwise."""
    if not isinstance(code, str) or not CODE_PATTERN.fullmatch(code):
        raise SettingsError("--participant", "", f"{code!r} is not a participant code: use 1 to 4 capital "
                            "letters and 1 to 4 digits, e.g. P01 (never a name; no spaces or other signs)")
    return code


def participant_number(code: str) -> int:
    """The number in a participant code (P07 -> 7), which picks the counterbalanced order."""
    return int(re.sub(r"^[A-Z]+", "", check_code(code)))


def resolve_protocol(name: str) -> Path:
    """A protocol name (`paper`) or a path to its file."""
    candidate = Path(name)
    if candidate.suffix == ".toml" or candidate.parent != Path("."):
        return candidate
    return STUDY_DIR / f"{name}.toml"


def _set_table(raw: Any, source: str, key: str) -> dict[str, Any]:
    """A `set` table (nested from dotted keys) flattened to dotted keys."""
    if not isinstance(raw, Mapping):
        raise SettingsError(source, key, "expected a table of dotted config keys")
    return flatten_dotted(raw)


def _try(config: Config, changes: Mapping[str, Any], source: str, key: str) -> Config:
    """Apply changes to a config, re-raising a bad key or value under the protocol's key."""
    try:
        return config.with_overrides(changes, source)
    except SettingsError as error:
        inner = error.key if error.key.startswith(key) else f"{key}.{error.key}" if error.key else key
        raise SettingsError(source, inner, error.message) from None


def _table_list(data: Mapping[str, Any], name: str, source: str) -> list[Mapping[str, Any]]:
    raw = data.get(name, [])
    if not isinstance(raw, list) or not all(isinstance(r, Mapping) for r in raw):
        raise SettingsError(source, name, f"expected an array of tables [[{name}]]")
    return raw


def profile_path(profile: str | None, protocol_path: Path) -> str | None:
    """A protocol's profile: a name in config/ (`paper`), or a path taken relative to the protocol file."""
    if profile is None:
        return None
    path = Path(profile)
    if path.suffix != ".toml" and path.parent == Path("."):
        return profile
    if not path.is_absolute():
        path = protocol_path.parent / path
    return str(path)


def load_protocol(path: Path) -> Protocol:
    """Read and validate a protocol file; every scheduled change is tried on the profile's config."""
    source = str(path)
    data = read_toml(path)
    schedule_raw = _table_list(data, "schedule", source)
    conditions_raw = _table_list(data, "conditions", source)
    rest = {k: v for k, v in data.items() if k not in ("schedule", "conditions")}
    protocol = build(Protocol, {**rest, "source": source}, source)
    for internal in ("source", "condition_sets"):
        if internal in data:
            raise SettingsError(source, internal, "unknown key")
    profile = profile_path(protocol.profile, path)
    if profile is not None and not resolve_profile(profile).exists():
        raise SettingsError(source, "profile", f"no profile {protocol.profile!r} "
                            f"({resolve_profile(profile)} does not exist)")
    config = load_config(profile)
    steps = []
    for i, raw in enumerate(schedule_raw):
        key = f"schedule[{i}]"
        unknown = sorted(set(raw) - {"t", "set", "label"})
        if unknown:
            raise SettingsError(source, f"{key}.{unknown[0]}", "unknown key; allowed here: label, set, t")
        if "t" not in raw:
            raise SettingsError(source, f"{key}.t", "is missing")
        if "set" not in raw:
            raise SettingsError(source, f"{key}.set", "is missing")
        t = build(_Time, {"t": raw["t"]}, source, key).t
        if t >= protocol.duration:
            raise SettingsError(source, f"{key}.t", f"{t} is not before the end (duration {protocol.duration})")
        label = raw.get("label", f"schedule step {i + 1}")
        if not isinstance(label, str):
            raise SettingsError(source, f"{key}.label", f"expected a string, got {label!r}")
        changes = _set_table(raw["set"], source, f"{key}.set")
        check_live(list(changes), source, f"{key}.set")
        _try(config, changes, source, f"{key}.set")
        steps.append(Step(t, changes, label))
    dt = config.physics.control_dt
    if protocol.duration < dt:
        raise SettingsError(source, "duration", f"{protocol.duration} s is shorter than one control tick "
                            f"({dt:g} s): nothing would run")
    for i, ramp in enumerate(protocol.ramp):
        _check_ramp(config, ramp, source, f"ramp[{i}]", protocol.duration)
    conditions, sets = [], []
    for i, raw in enumerate(conditions_raw):
        key = f"conditions[{i}]"
        changes = _set_table(raw.get("set", {}), source, f"{key}.set")
        check_live(list(changes), source, f"{key}.set")
        condition = build(Condition, {k: v for k, v in raw.items() if k != "set"}, source, key)
        if condition.name in (c.name for c in conditions):
            raise SettingsError(source, f"{key}.name", f"condition {condition.name!r} is named twice")
        _try(config, changes, source, f"{key}.set")
        for j, ramp in enumerate(condition.ramp):
            _check_ramp(config, ramp, source, f"{key}.ramp[{j}]", protocol.duration)
        conditions.append(condition)
        sets.append(changes)
    if protocol.counterbalance != "none" and len(conditions) < 2:
        raise SettingsError(source, "conditions", f"counterbalance = {protocol.counterbalance!r} needs at least "
                            "two [[conditions]]")
    if protocol.counterbalance == "none" and conditions:
        raise SettingsError(source, "counterbalance", "[[conditions]] are given: set counterbalance to "
                            "'between' (one condition per participant) or 'within' (all, in blocks)")
    if protocol.counterbalance == "within":
        if protocol.block is None:
            raise SettingsError(source, "block", "counterbalance = 'within' needs block = seconds per condition")
        if protocol.block * len(conditions) > protocol.duration + 1e-9:
            raise SettingsError(source, "block", f"{len(conditions)} blocks of {protocol.block} s do not fit "
                                f"in duration {protocol.duration} s")
    loaded = replace(protocol, profile=profile, schedule=tuple(steps), conditions=tuple(conditions),
                     condition_sets=tuple(sets))
    for code in _one_code_per_order(loaded):
        try:
            loaded.steps_for(code)
        except StepConflict as error:
            raise SettingsError(source, "schedule", str(error)) from None
    return loaded


def _one_code_per_order(protocol: Protocol) -> list[str]:
    """Participant codes that between them get every condition order the protocol hands out."""
    k = len(protocol.conditions)
    if protocol.counterbalance == "none" or not k:
        return ["P1"]
    return [f"P{n}" for n in range(1, 2 * k + 1)]


@dataclass(frozen=True)
class _Time:
    t: float = field(metadata=rule(0.0, MAX_DURATION))


def _check_ramp(config: Config, ramp: Ramp, source: str, key: str, duration: float) -> None:
    """A ramp steps no faster than the control tick, at most MAX_STEPS times, through values the
    config accepts, of a key that may change while running."""
    check_live([ramp.key], source, f"{key}.key")
    dt = config.physics.control_dt
    if ramp.every < dt:
        raise SettingsError(source, f"{key}.every", f"{ramp.every} s is shorter than one control tick ({dt:g} s); "
                            "a key cannot change faster than the creature thinks")
    if ramp.count is None and (duration - ramp.begin) / ramp.every > MAX_STEPS:
        raise SettingsError(source, f"{key}.every", f"{ramp.every} s over {duration} s makes more than {MAX_STEPS} "
                            "steps; step less often or give count")
    steps = ramp_steps((ramp,), 0.0, duration, "ramp")
    for step in steps[:1] + steps[-1:]:  # values change linearly: the ends are the extremes
        value = next(iter(step.changes.values()))
        try:
            config.with_overrides({ramp.key: value}, source)
        except SettingsError as error:
            raise SettingsError(source, f"{key}.key", f"{ramp.key} = {value} at t={step.t}: {error.message}") from None
