"""Report parsing and building on the bytes real devices send, and on random bytes."""

from __future__ import annotations

import random
import struct

import numpy as np
import pytest

from app.devices.profiles import PROFILE_DIR, load_profile, load_profiles
from app.devices.reports import ReportCounter, build_reports, input_table, parse_report

OLD = load_profile(PROFILE_DIR / "spacenavigator.toml")
NEW = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
HAPTIC = load_profile(PROFILE_DIR / "example-haptic.toml")
FULL = 0.002857  # the shipped profiles' counts-to-deflection scale


def test_old_spacemouse_translation_rotation_and_buttons() -> None:
    """SpaceNavigator: report 1 x/y/z int16 LE, report 2 rx/ry/rz, report 3 the button bits."""
    table, counter = input_table(OLD), ReportCounter()
    move = parse_report(struct.pack("<Bhhh", 1, 350, -100, 200), table, counter)
    assert move == pytest.approx({"position.x": 350 * FULL, "position.y": 100 * FULL,
                                  "position.z": -200 * FULL})
    turn = parse_report(struct.pack("<Bhhh", 2, -350, 0, 7), table, counter)
    assert turn == pytest.approx({"rotation.x": -350 * FULL, "rotation.y": 0.0, "rotation.z": -7 * FULL})
    assert parse_report(bytes([3, 0b10]), table, counter) == {"buttons": 2}
    assert counter.parsed == 3 and counter.dropped == 0


def test_new_spacemouse_has_rotation_in_report_one() -> None:
    """Newer models: one 13-byte report 1 with translation in bytes 1-6 and rotation in 7-12."""
    data = struct.pack("<Bhhhhhh", 1, 10, 20, 30, -40, 50, -60)
    assert len(data) == 13
    values = parse_report(data, input_table(NEW), ReportCounter())
    assert values is not None
    assert values["position.x"] == pytest.approx(10 * FULL)
    assert values["position.z"] == pytest.approx(-30 * FULL)
    assert values["rotation.x"] == pytest.approx(-40 * FULL)
    assert values["rotation.z"] == pytest.approx(60 * FULL)


def test_reports_of_the_other_protocol_are_dropped() -> None:
    """A 7-byte report 1 (an old model) under a new model's profile, and a 13-byte one under an
    old model's, are the wrong length: dropped, not misread."""
    counter = ReportCounter()
    assert parse_report(struct.pack("<Bhhh", 1, 1, 2, 3), input_table(NEW), counter) is None
    assert parse_report(struct.pack("<Bhhhhhh", 1, 1, 2, 3, 4, 5, 6), input_table(OLD), counter) is None
    assert counter.bad_length == 2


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
    assert build_reports(np.ones(3), np.ones(3), OLD) == ()
