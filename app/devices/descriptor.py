"""HID report descriptors: where each input value sits, read from the device's own description.

A report descriptor (HID 1.11, section 6.2.2) is a byte string of short items: a prefix byte
(tag, type, size) and 0, 1, 2 or 4 data bytes.  Global items set the usage page, logical range,
report size, count and id; local items list usages; each Input main item lays out `count` fields
of `size` bits in the current report, taking the listed usages in order (or the range).  This
reads the Input items into fields (report id, usage page, usage, bit offset from the first data
byte, size, signed), enough to check a profile's layout against what a device says of itself
(`hidraw`'s `get_report_descriptor()`), and for tests against descriptors captured from devices.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Usage page Generic Desktop and its axes X..Rz (0x30..0x35); Button page; Generic Device
#: Controls' Battery Strength.
GENERIC_DESKTOP, BUTTON, GENERIC_DEVICE = 0x01, 0x09, 0x06
AXES = {0x30: "x", 0x31: "y", 0x32: "z", 0x33: "rx", 0x34: "ry", 0x35: "rz"}
BATTERY_STRENGTH = 0x20


@dataclass(frozen=True)
class InputField:
    """One input value: `size` bits at `bit` (counted from byte 1, after the report id) of report
    `report`; `usage_page`/`usage` say what it is; constant fields (padding) are left out."""

    report: int
    usage_page: int
    usage: int
    bit: int
    size: int
    signed: bool

    @property
    def byte_offset(self) -> int:
        """Offset in the buffer hidapi reads (byte 0 is the report id), when byte-aligned."""
        return 1 + self.bit // 8


def _value(data: bytes, signed: bool) -> int:
    return int.from_bytes(data, "little", signed=signed) if data else 0


def parse_descriptor(descriptor: bytes) -> list[InputField]:
    """The input fields a report descriptor declares; ValueError for a truncated item."""
    fields: list[InputField] = []
    page = report = size = count = 0
    logical_min = 0
    usages: list[int] = []
    usage_min: int | None = None
    usage_max: int | None = None
    offsets: dict[int, int] = {}
    i = 0
    while i < len(descriptor):
        prefix = descriptor[i]
        if prefix == 0xFE:  # a long item: skip it
            if i + 2 >= len(descriptor):
                raise ValueError(f"truncated long item at byte {i}")
            i += 3 + descriptor[i + 1]
            continue
        length = (0, 1, 2, 4)[prefix & 0x03]
        data = descriptor[i + 1:i + 1 + length]
        if len(data) != length:
            raise ValueError(f"truncated item at byte {i}")
        kind, tag = (prefix >> 2) & 0x03, prefix >> 4
        i += 1 + length
        if kind == 1:  # global
            if tag == 0x0:
                page = _value(data, False)
            elif tag == 0x1:
                logical_min = _value(data, True)
            elif tag == 0x7:
                size = _value(data, False)
            elif tag == 0x8:
                report = _value(data, False)
            elif tag == 0x9:
                count = _value(data, False)
        elif kind == 2:  # local
            value = _value(data, False)
            full = value if length == 4 else (page << 16) | value
            if tag == 0x0:
                usages.append(full)
            elif tag == 0x1:
                usage_min = full
            elif tag == 0x2:
                usage_max = full
        elif kind == 0:  # main
            if tag == 0x8:  # Input
                flags = _value(data, False)
                at = offsets.get(report, 0)
                listed = usages or (list(range(usage_min, usage_max + 1))
                                    if usage_min is not None and usage_max is not None else [])
                if not flags & 0x01:  # data, not constant padding
                    for n in range(count):
                        usage = listed[min(n, len(listed) - 1)] if listed else 0
                        fields.append(InputField(report, usage >> 16 or page, usage & 0xFFFF,
                                                 at + n * size, size, logical_min < 0))
                offsets[report] = at + size * count
            if tag in (0x8, 0x9, 0xB, 0xA, 0xC):  # main items end the local state
                usages, usage_min, usage_max = [], None, None
    return fields


def axis_layout(fields: list[InputField]) -> dict[str, tuple[int, int, int, bool]]:
    """The six axes' (report, byte offset, bits, signed) by name: what a profile's layout must say."""
    return {AXES[f.usage]: (f.report, f.byte_offset, f.size, f.signed) for f in fields
            if f.usage_page == GENERIC_DESKTOP and f.usage in AXES}


def layout_family(fields: list[InputField]) -> str | None:
    """Which 3Dconnexion layout (app/devices/layouts.py) a descriptor declares: "split" (x, y, z
    in report 1 and rx, ry, rz in report 2), "single" (all six in report 1), or None (neither:
    not a 6-DOF cap, or laid out some other way)."""
    axes = axis_layout(fields)
    if set(axes) != set(AXES.values()) or any(size != 16 or not signed for _, _, size, signed in axes.values()):
        return None
    reports = [axes[name][0] for name in ("x", "y", "z", "rx", "ry", "rz")]
    offsets = [axes[name][1] for name in ("x", "y", "z", "rx", "ry", "rz")]
    if reports == [1] * 6 and offsets == [1, 3, 5, 7, 9, 11]:
        return "single"
    if reports == [1, 1, 1, 2, 2, 2] and offsets == [1, 3, 5, 1, 3, 5]:
        return "split"
    return None
