"""The shipped layouts against the report descriptors two real devices gave of themselves."""

from __future__ import annotations

import pytest
from captures import COMPACT_READS, NAVIGATOR_DESCRIPTOR, WIRELESS_DESCRIPTOR, reports

from app.devices.descriptor import (
    BATTERY_STRENGTH,
    BUTTON,
    GENERIC_DEVICE,
    axis_layout,
    layout_family,
    parse_descriptor,
)
from app.devices.hid import HidDevice, ReplayTransport
from app.devices.profiles import TYPES, load_profiles, type_size

NAVIGATOR = parse_descriptor(bytes.fromhex(NAVIGATOR_DESCRIPTOR))
WIRELESS = parse_descriptor(bytes.fromhex(WIRELESS_DESCRIPTOR))
AXES = ("x", "y", "z", "rx", "ry", "rz")


def test_descriptors_give_split_and_single_layouts() -> None:
    """SpaceNavigator: translation in report 1, rotation in report 2, int16 at bytes 1, 3, 5.
    SpaceMouse Wireless: all six in report 1 at bytes 1..11.  Two buttons at bits 0 and 1 of
    report 3; the Wireless's battery strength, 8 bits at byte 1 of report 0x17."""
    assert axis_layout(NAVIGATOR) == {a: (1 if i < 3 else 2, 1 + 2 * (i % 3), 16, True) for i, a in enumerate(AXES)}
    assert axis_layout(WIRELESS) == {a: (1, 1 + 2 * i, 16, True) for i, a in enumerate(AXES)}
    for fields in (NAVIGATOR, WIRELESS):
        buttons = [(f.report, f.bit, f.size) for f in fields if f.usage_page == BUTTON]
        assert buttons == [(3, 0, 1), (3, 1, 1)]
    battery = [f for f in WIRELESS if (f.usage_page, f.usage) == (GENERIC_DEVICE, BATTERY_STRENGTH)]
    assert [(f.report, f.byte_offset, f.size, f.signed) for f in battery] == [(0x17, 1, 8, False)]
    assert not [f for f in NAVIGATOR if f.report == 0x17]


@pytest.mark.parametrize("profile", [p for p in load_profiles() if p.kind == "spacemouse"], ids=lambda p: p.name)
def test_every_profile_matches_its_family_descriptor(profile: object) -> None:
    """Each SpaceMouse profile reads its axes where the descriptor of its layout family puts them
    (the Logitech-era split reports, or the newer single report), as 16-bit signed fields."""
    split = {r.report: r.length for r in profile.input.lengths} == {1: 7, 2: 7}
    expected = axis_layout(NAVIGATOR if split else WIRELESS)
    got = {}
    for group, names in (("position", AXES[:3]), ("rotation", AXES[3:])):
        layout = getattr(profile.input, group)
        for axis, name in zip("xyz", names, strict=True):
            spec = getattr(layout, axis)
            got[name] = (spec.report, spec.offset, 8 * type_size(spec.type), TYPES[spec.type][-1] == "h")
    assert got == expected
    if profile.input.battery is not None:
        assert (profile.input.battery.report, profile.input.battery.offset) == (0x17, 1)


class DescribedReplay(ReplayTransport):
    """Recorded reports plus the report descriptor the device gives on open."""

    def __init__(self, script: list, descriptor: str) -> None:
        super().__init__(script)
        self._descriptor = bytes.fromhex(descriptor)

    def descriptor(self) -> bytes:
        return self._descriptor


def test_the_device_descriptor_overrides_a_profile_of_the_other_layout() -> None:
    """A device listed as a SpaceMouse Wireless (single layout) whose descriptor declares split
    reports (the SpaceNavigator's): the Compact's real 7-byte reads are read, not dropped."""
    wireless = next(p for p in load_profiles() if p.name == "spacemouse-wireless")
    device = HidDevice(wireless, DescribedReplay(reports(COMPACT_READS), NAVIGATOR_DESCRIPTOR))
    device.open()
    device.poll()
    assert device.counter.parsed == 6 and device.counter.dropped == 0
    assert "'split'" in device.layout_note and "'single'" in device.layout_note
    same = HidDevice(wireless, DescribedReplay(reports(COMPACT_READS), WIRELESS_DESCRIPTOR))
    same.open()
    same.poll()
    assert same.layout_note == "" and same.counter.parsed == 0  # as its profile says: 13 bytes
    assert layout_family(WIRELESS) == "single" and layout_family(NAVIGATOR) == "split"
