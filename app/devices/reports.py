"""HID report parsing and building as pure functions: bytes + profile -> values, wrench -> bytes.

A report that cannot be read (the wrong length for its fields, an id the profile does not know, a
value that is not finite after scaling) is dropped and counted in a `ReportCounter`; a report the
profile lists as known (it carries nothing used here) is counted as such, not as a drop; parsing
never raises, whatever bytes arrive.  `decode_report` gives a report's raw counts, before any
scale or sign, for `vcreature devices --decode`.  Parsed values are flat names ("position.x",
"rotation.z", "orientation.w", "buttons") because one device may spread a vector over
several reports; `HidDevice` keeps the latest of each.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from app.devices.profiles import TYPES, Profile, WrenchLayout, input_fields, type_size


@dataclass
class ReportCounter:
    """How many reports were parsed, and how many were dropped for each reason."""

    parsed: int = 0
    known: int = 0
    bad_length: int = 0
    unknown: int = 0
    non_finite: int = 0

    @property
    def dropped(self) -> int:
        """Reports dropped for any reason."""
        return self.bad_length + self.unknown + self.non_finite


@dataclass(frozen=True)
class Slot:
    """One value to read: its name, where it is, how it is stored, and raw-to-value factor."""

    name: str
    offset: int
    fmt: str
    size: int
    factor: float
    integer: bool = False


@dataclass(frozen=True)
class InputTable:
    """A profile's input layout compiled for fast parsing: slots per report id."""

    slots: dict[int, tuple[Slot, ...]] = field(default_factory=dict)
    min_length: dict[int, int] = field(default_factory=dict)
    exact_length: dict[int, int] = field(default_factory=dict)
    unnumbered: bool = False
    known: frozenset[int] = frozenset()


def input_table(profile: Profile) -> InputTable:
    """Compile a profile's input layout (once per device, not per report)."""
    slots: dict[int, list[Slot]] = {}
    for key, spec in input_fields(profile.input):
        name = key.removeprefix("input.")
        if name in ("buttons", "battery"):
            slot = Slot(name, spec.offset, TYPES[spec.type], type_size(spec.type), 1.0, integer=True)
        else:
            factor = spec.scale * spec.sign  # type: ignore[union-attr]
            slot = Slot(name, spec.offset, TYPES[spec.type], type_size(spec.type), factor)
        slots.setdefault(spec.report, []).append(slot)
    lengths = {rid: max(s.offset + s.size for s in group) for rid, group in slots.items()}
    exact = {pinned.report: pinned.length for pinned in profile.input.lengths}
    return InputTable({rid: tuple(group) for rid, group in slots.items()}, lengths, exact, 0 in slots,
                      frozenset(profile.input.known))


def parse_report(data: bytes, table: InputTable, counter: ReportCounter) -> dict[str, float] | None:
    """The values in one report, or None (counted) if it is malformed; never raises."""
    if not data:
        counter.bad_length += 1
        return None
    report = 0 if table.unnumbered else data[0]
    slots = table.slots.get(report)
    if slots is None:
        if report in table.known:
            counter.known += 1
            return {}
        counter.unknown += 1
        return None
    if len(data) < table.min_length[report] or len(data) != table.exact_length.get(report, len(data)):
        counter.bad_length += 1
        return None
    values: dict[str, float] = {}
    for slot in slots:
        (raw,) = struct.unpack_from(slot.fmt, data, slot.offset)
        if slot.integer:
            values[slot.name] = int(raw)
            continue
        value = raw * slot.factor
        if not math.isfinite(value):
            counter.non_finite += 1
            return None
        values[slot.name] = value
    counter.parsed += 1
    return values


def _range(fmt: str) -> tuple[int, int]:
    bits = 8 * struct.calcsize(fmt)
    return (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if fmt[-1] in "bhi" else (0, 2**bits - 1)


_LIMITS = {fmt: _range(fmt) for fmt in set(TYPES.values()) if fmt[-1] in "bhiBHI"}


def _encode(value: float, fmt: str) -> float | int:
    """A value fit for `fmt`: non-finite becomes 0 (no force), integers saturate at the type's range."""
    if not math.isfinite(value):
        return 0
    if fmt in _LIMITS:
        low, high = _LIMITS[fmt]
        return int(min(max(round(value), low), high))
    return max(min(value, 3.0e38), -3.0e38)


def build_reports(force: np.ndarray, torque: np.ndarray, profile: Profile) -> tuple[bytes, ...]:
    """The output reports carrying a force (N) and torque (N m); () for a device without output.

    Force and torque sharing a report id go in one buffer.  Values are saturated to the field
    type, and anything non-finite is sent as zero.
    """
    parts: list[tuple[WrenchLayout, np.ndarray]] = []
    if profile.output.force is not None:
        parts.append((profile.output.force, np.asarray(force, dtype=float)))
    if profile.output.torque is not None:
        parts.append((profile.output.torque, np.asarray(torque, dtype=float)))
    buffers: dict[int, bytearray] = {}
    for layout, vector in parts:
        buffer = buffers.setdefault(layout.report, bytearray(layout.length))
        buffer[0] = layout.report
        fmt = TYPES[layout.type]
        for offset, value in zip(layout.offsets, vector[:3], strict=True):
            struct.pack_into(fmt, buffer, offset, _encode(float(value) * layout.scale, fmt))
    return tuple(bytes(b) for b in buffers.values())


#: Axis names as `--decode` prints them (HID usages X, Y, Z, Rx, Ry, Rz).
RAW_NAMES = {"position.x": "x", "position.y": "y", "position.z": "z",
             "rotation.x": "rx", "rotation.y": "ry", "rotation.z": "rz"}


def decode_report(data: bytes, table: InputTable) -> dict[str, object]:
    """One report's raw content in the device's own counts (no scale, no sign), as one JSON-ready
    dict: {"report": id, "axes": {...}, "buttons": [pressed bit indices]} (plus "battery" where
    the report has it), {"report": id, "known": true} for a known report without fields, or
    {"report": id, "error": why} for one that cannot be decoded."""
    counter = ReportCounter()
    if not data:
        return {"report": None, "error": "empty report"}
    report = 0 if table.unnumbered else data[0]
    values = parse_report(data, table, counter)
    if values is None:
        if counter.unknown:
            known = ", ".join(str(r) for r in sorted(table.slots) + sorted(table.known))
            why = f"report id {report} is not one this layout reads (it reads {known})"
        elif counter.bad_length:
            need = table.exact_length.get(report, table.min_length.get(report))
            why = f"{len(data)} bytes; report {report} has {need} here (id included)"
        else:
            why = "a value is not a finite number"
        return {"report": report, "error": why}
    if not values:
        return {"report": report, "known": True}
    axes: dict[str, float | int] = {}
    result: dict[str, object] = {"report": report, "axes": axes, "buttons": []}
    for slot in table.slots[report]:
        (raw,) = struct.unpack_from(slot.fmt, data, slot.offset)
        if slot.name == "buttons":
            result["buttons"] = [bit for bit in range(8 * slot.size) if int(raw) >> bit & 1]
        elif slot.name == "battery":
            result["battery"] = int(raw)
        else:
            axes[RAW_NAMES.get(slot.name, slot.name)] = raw
    return result
