"""Report parsing and building on the bytes real devices send, and on random bytes."""

from __future__ import annotations

import random
import struct

import numpy as np
import pytest
from captures import COMPACT_READS, NAVIGATOR_TAP, NAVIGATOR_WIRESHARK, WIRELESS_BATTERY

from app.devices.profiles import PROFILE_DIR, load_profile, load_profiles
from app.devices.reports import ReportCounter, build_reports, input_table, parse_report

NAVIGATOR = load_profile(PROFILE_DIR / "spacenavigator.toml")
COMPACT = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
WIRELESS = load_profile(PROFILE_DIR / "spacemouse-wireless.toml")
HAPTIC = load_profile(PROFILE_DIR / "example-haptic.toml")
FULL = 1.0 / 350  # counts to deflection: the descriptors' logical maximum is 350


def parse_all(hexes: list[str], profile: object) -> tuple[list[dict | None], ReportCounter]:
    table, counter = input_table(profile), ReportCounter()
    return [parse_report(bytes.fromhex(h), table, counter) for h in hexes], counter


def test_compact_reads_from_cloudcompare_all_parse_as_split_reports() -> None:
    """The six real Compact reads: translation in report 1, rotation in report 2, all parsed."""
    values, counter = parse_all(COMPACT_READS, COMPACT)
    assert counter.parsed == 6 and counter.dropped == 0
    assert values[1] == pytest.approx({"position.x": 18 * FULL, "position.y": 0.0, "position.z": -248 * FULL})
    assert values[0] == pytest.approx({"rotation.x": 32 * FULL, "rotation.y": 0.0, "rotation.z": -23 * FULL})
    assert values[5]["position.z"] == pytest.approx(-0x125 * FULL)  # 25 01: 293 counts, little-endian


def test_compact_reads_are_dropped_by_a_single_report_layout() -> None:
    """The same 7-byte reads under the SpaceMouse Wireless's 13-byte layout: the wrong length, so
    dropped and counted rather than misread (the bug this layout split fixes, the other way round)."""
    values, counter = parse_all(COMPACT_READS, WIRELESS)
    assert values == [None] * 6
    assert counter.bad_length == 3 and counter.unknown == 3  # report 2 is not one the Wireless sends


def test_spacenavigator_tap_on_top_pushes_down() -> None:
    """A tap on the top of the cap: the HID z axis points down, so the hand's z goes down."""
    values, counter = parse_all(NAVIGATOR_TAP, NAVIGATOR)
    assert counter.parsed == 6 and counter.dropped == 0
    first = values[0]
    assert first["position.z"] == pytest.approx(-85 * FULL) and first["position.z"] < 0.0
    assert first["position.x"] == pytest.approx(-8 * FULL)
    assert first["position.y"] == pytest.approx(-20 * FULL)  # HID y towards the user: device y away
    assert values[2]["position.y"] == pytest.approx(80 * FULL)
    assert values[3] == pytest.approx({"rotation.x": -91 * FULL, "rotation.y": 0.0, "rotation.z": 0.0})


def test_spacenavigator_rotation_and_buttons_from_wireshark() -> None:
    values, counter = parse_all(NAVIGATOR_WIRESHARK, NAVIGATOR)
    assert counter.parsed == 5 and counter.dropped == 0
    assert values[0] == pytest.approx({"rotation.x": 0.0, "rotation.y": 30 * FULL, "rotation.z": 0.0})
    assert [v["buttons"] for v in values[1:]] == [1, 2, 3, 0]


def test_wireless_battery_report_is_read_not_dropped() -> None:
    values, counter = parse_all([WIRELESS_BATTERY], WIRELESS)
    assert values == [{"battery": 100}] and counter.parsed == 1 and counter.dropped == 0


def test_every_3dconnexion_profile_reads_its_layout() -> None:
    """Each shipped SpaceMouse profile reads the real report of its layout ("split": the Compact's
    and SpaceNavigator's reads; "single": 13 bytes) and drops the other layout's report 1."""
    split = [bytes.fromhex(h) for h in COMPACT_READS[:2] + NAVIGATOR_TAP[:1]]
    for profile in load_profiles():
        if profile.kind != "spacemouse":
            continue
        table, counter = input_table(profile), ReportCounter()
        single = {r.report: r.length for r in profile.input.lengths}
        for data in split:
            parse_report(data, table, counter)
        if single.get(1) == 7:
            assert counter.parsed == 3 and counter.dropped == 0, profile.name
        else:
            assert single == {1: 13} and counter.parsed == 0, profile.name
        assert profile.input.buttons is not None and profile.input.buttons.report == 3, profile.name


def test_haptic_float_report() -> None:
    """The example haptic device: position in mm as float32, a quaternion, buttons."""
    data = struct.pack("<B3f4fB", 1, 12.5, -3.0, 40.0, 0.0, 0.0, 0.0, 1.0, 0b101)
    values = parse_report(data, input_table(HAPTIC), ReportCounter())
    assert values is not None
    assert values["position.x"] == pytest.approx(0.0125)
    assert values["position.z"] == pytest.approx(0.040)
    assert values["orientation.w"] == pytest.approx(1.0)
    assert values["buttons"] == 5


@pytest.mark.parametrize("data, reason", [
    (b"", "bad_length"),
    (bytes([1, 0, 0]), "bad_length"),
    (bytes([9, 0, 0, 0, 0, 0, 0]), "unknown"),
    (struct.pack("<B3f4fB", 1, float("nan"), 0, 0, 0, 0, 0, 1, 0), "non_finite"),
    (struct.pack("<B3f4fB", 1, 0, float("inf"), 0, 0, 0, 0, 1, 0), "non_finite"),
])
def test_malformed_reports_are_dropped_and_counted(data: bytes, reason: str) -> None:
    """Wrong length, unknown id, non-finite value: None, and the right counter goes up."""
    counter = ReportCounter()
    assert parse_report(data, input_table(HAPTIC), counter) is None
    assert getattr(counter, reason) == 1 and counter.dropped == 1 and counter.parsed == 0


def test_fuzz_random_bytes_never_raise() -> None:
    """Thousands of random reports through every shipped profile: no exception, all finite."""
    rng = random.Random(1234)
    for profile in load_profiles():
        table, counter = input_table(profile), ReportCounter()
        for i in range(3000):
            size = rng.randrange(0, 40)
            data = bytes(rng.randrange(256) for _ in range(size))
            if size and i % 2:  # half of them with a report id the profile knows
                data = bytes([rng.choice(list(table.slots) or [0])]) + data[1:]
            values = parse_report(data, table, counter)
            if values is not None:
                assert all(np.isfinite(v) for v in values.values())
        assert counter.parsed + counter.dropped == 3000
        assert counter.parsed > 0 or profile.kind == "haptic"


def test_force_report_bytes() -> None:
    """Force (N) -> report 2 with int16 mN at bytes 1, 3, 5; saturated; NaN sent as zero."""
    (report,) = build_reports(np.array([1.5, -0.25, 0.0]), np.zeros(3), HAPTIC)
    assert report == struct.pack("<Bhhh", 2, 1500, -250, 0)
    (report,) = build_reports(np.array([1e6, -1e6, float("nan")]), np.zeros(3), HAPTIC)
    assert report == struct.pack("<Bhhh", 2, 32767, -32768, 0)


def test_input_only_device_builds_no_reports() -> None:
    """A SpaceMouse takes no force: nothing to write."""
    assert build_reports(np.ones(3), np.ones(3), NAVIGATOR) == ()
