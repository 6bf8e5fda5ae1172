"""Typed, frozen settings built from TOML: the machinery every file format here shares.

A settings class is a frozen dataclass whose fields carry their rules in `metadata`
(see `rule`).  `build(cls, data, source)` turns parsed TOML into an instance, refusing
unknown keys, wrong types and out-of-range values with a `SettingsError` that names the
file, the dotted key and what is allowed.  The CLI turns that error into one line on
stderr and exit code 2.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class SettingsError(Exception):
    """A file's content is not allowed: names the file, the key and what is allowed."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source, self.key, self.message = source, key, message
        where = f"{source}: " + (f"key '{key}': " if key else "")
        super().__init__(where + message)


def rule(
    low: float | None = None,
    high: float | None = None,
    *,
    length: int | None = None,
    choices: tuple[str, ...] | None = None,
    low_open: bool = False,
) -> dict[str, Any]:
    """Field metadata: numeric bounds (inclusive unless `low_open`), vector length, choices."""
    return {"low": low, "high": high, "length": length, "choices": choices, "low_open": low_open}


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning a missing file or a syntax error into a SettingsError."""
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise SettingsError(str(path), "", "no such file") from None
    except IsADirectoryError:
        raise SettingsError(str(path), "", "is a directory, expected a TOML file") from None
    except PermissionError:
        raise SettingsError(str(path), "", "cannot be read (permission denied)") from None
    except tomllib.TOMLDecodeError as error:
        raise SettingsError(str(path), "", f"is not valid TOML ({error})") from None
    except UnicodeDecodeError:
        raise SettingsError(str(path), "", "is not UTF-8 text") from None


def _describe(meta: Mapping[str, Any]) -> str:
    low, high = meta.get("low"), meta.get("high")
    if low is not None and high is not None:
        left = "(" if meta.get("low_open") else "["
        return f" in {left}{low}, {high}]"
    if low is not None:
        return f" {'>' if meta.get('low_open') else '>='} {low}"
    if high is not None:
        return f" <= {high}"
    return ""


def _check_number(value: Any, kind: type, meta: Mapping[str, Any], source: str, key: str) -> Any:
    wanted = "an integer" if kind is int else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SettingsError(source, key, f"expected {wanted}{_describe(meta)}, got {value!r}")
    if kind is int and not isinstance(value, int):
        raise SettingsError(source, key, f"expected {wanted}{_describe(meta)}, got {value!r}")
    if not math.isfinite(value):
        raise SettingsError(source, key, f"expected a finite number, got {value!r}")
    low, high = meta.get("low"), meta.get("high")
    too_low = low is not None and (value <= low if meta.get("low_open") else value < low)
    if too_low or (high is not None and value > high):
        raise SettingsError(source, key, f"expected {wanted}{_describe(meta)}, got {value!r}")
    return kind(value)


def _convert(value: Any, hint: Any, meta: Mapping[str, Any], source: str, key: str) -> Any:
    origin = typing.get_origin(hint)
    if hint is Any:  # checked where it is used (e.g. dotted config keys)
        return value
    if dataclasses.is_dataclass(hint):
        return build(hint, value, source, key)
    if origin in (types.UnionType, typing.Union):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, options[0], meta, source, key)
    if hint is float or hint is int:
        return _check_number(value, hint, meta, source, key)
    if hint is bool:
        if not isinstance(value, bool):
            raise SettingsError(source, key, f"expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise SettingsError(source, key, f"expected a string, got {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise SettingsError(source, key, f"expected one of {allowed}, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        length = meta.get("length")
        if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length):
            size = f"{length} " if length is not None else ""
            what = "strings" if args[0] is str else "numbers"
            raise SettingsError(source, key, f"expected a list of {size}{what}, got {value!r}")
        inner = args[0]
        return tuple(_convert(v, inner, meta, source, f"{key}[{i}]") for i, v in enumerate(value))
    if origin in (dict, Mapping) or hint is dict:
        if not isinstance(value, Mapping):
            raise SettingsError(source, key, f"expected a table, got {value!r}")
        inner = typing.get_args(hint)[1]
        return types.MappingProxyType(
            {str(k): _convert(v, inner, meta, source, f"{key}.{k}") for k, v in value.items()}
        )
    raise TypeError(f"settings field {key} has an unsupported type {hint!r}")  # programming error


def build(cls: type[T], data: Any, source: str, prefix: str = "") -> T:
    """Build a frozen settings dataclass from parsed TOML, validating every key."""
    if not isinstance(data, Mapping):
        raise SettingsError(source, prefix, f"expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        allowed = ", ".join(sorted(fields))
        raise SettingsError(source, key, f"unknown key; allowed here: {allowed}")
    values: dict[str, Any] = {}
    for name, field in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if field.default is not dataclasses.MISSING:
                values[name] = field.default
                continue
            if field.default_factory is not dataclasses.MISSING:
                values[name] = field.default_factory()
                continue
            raise SettingsError(source, key, "is missing")
        values[name] = _convert(data[name], hints[name], field.metadata, source, key)
    return cls(**values)


def to_plain(settings: Any) -> Any:
    """The settings as plain dicts, lists and numbers (TOML/JSON-shaped)."""
    if dataclasses.is_dataclass(settings):
        return {f.name: to_plain(getattr(settings, f.name)) for f in dataclasses.fields(settings)}
    if isinstance(settings, Mapping):
        return {k: to_plain(v) for k, v in settings.items()}
    if isinstance(settings, (tuple, list)):
        return [to_plain(v) for v in settings]
    return settings


def merge(base: dict[str, Any], overlay: Mapping[str, Any]) -> dict[str, Any]:
    """Deep-merge `overlay` onto a copy of `base` (tables merge, everything else replaces)."""
    merged = dict(base)
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(dict(merged[key]), value)
        else:
            merged[key] = value
    return merged


def get_dotted(node: Any, dotted: str) -> Any:
    """The value at a dotted key ('mind.t_look') of a plain dict or a settings dataclass (a Config)."""
    for part in dotted.split("."):
        node = node[part] if isinstance(node, Mapping) else getattr(node, part)
    return node


def flatten_dotted(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables (as `a.b = 1` reads) back to dotted keys ({'a.b': 1}), in file order."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.update(flatten_dotted(value, dotted))
        else:
            out[dotted] = value
    return out


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of `data` with the value at a dotted key replaced (tables created as needed)."""
    head, _, rest = dotted.partition(".")
    copy = dict(data)
    if rest:
        inner = copy.get(head)
        copy[head] = set_dotted(dict(inner) if isinstance(inner, Mapping) else {}, rest, value)
    else:
        copy[head] = value
    return copy
