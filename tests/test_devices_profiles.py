"""Profile files: the shipped ones load; bad ones give one message naming the file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.devices.hid import udev_rules
from app.devices.profiles import PROFILE_DIR, find_profile, load_profile, load_profiles, match_profile
from app.settings import SettingsError

RULE_FILE = Path(__file__).resolve().parents[1] / "packaging" / "udev" / "70-vcreature-hid.rules"

GOOD = """
name = "test-haptic"
vendor_id = 0x1209
product_id = 0x0002
kind = "haptic"
[limits]
max_force = 2.0
max_stiffness = 500.0
[input.position]
x = { report = 1, offset = 1, type = "int16le", scale = 0.001 }
y = { report = 1, offset = 3, type = "int16le", scale = 0.001 }
z = { report = 1, offset = 5, type = "int16le", scale = 0.001 }
[output.force]
report = 2
length = 7
offsets = [1, 3, 5]
type = "int16le"
scale = 1000.0
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def test_shipped_profiles_load_and_declare_what_they_lack() -> None:
    """SpaceMice: position and rotation, no force; the example haptic device takes force."""
    profiles = {p.name: p for p in load_profiles()}
    # Every 6-DOF model spacenavd knows of this family, by its ids (spacenavd src/dev.c usbdb).
    ids = {"spacenavigator": "046d:c626", "spacenavigator-notebooks": "046d:c628",
           "spaceexplorer": "046d:c627", "spacepilot": "046d:c625", "spacepilot-pro": "046d:c629",
           "spacemouse-pro": "046d:c62b", "spacemouse-compact": "256f:c635",
           "spacemouse-wireless": "256f:c62e", "spacemouse-wireless-receiver": "256f:c62f",
           "spacemouse-wireless-bt": "256f:c63a", "spacemouse-pro-wireless": "256f:c631",
           "spacemouse-pro-wireless-receiver": "256f:c632", "spacemouse-pro-wireless-bt": "256f:c638",
           "spacemouse-enterprise": "256f:c633", "universal-receiver": "256f:c652"}
    assert {name: profiles[name].ids for name in ids} == ids
    for name in ids:
        spec = profiles[name].spec
        assert spec.has_position and spec.has_rotation and not spec.has_force
    assert profiles["example-haptic"].spec.has_force and profiles["example-haptic"].example
    tuple_ = tuple(profiles.values())
    assert match_profile(0x046D, 0xC626, tuple_).name == "spacenavigator"
    assert match_profile(0x256F, 0xC635, tuple_).name == "spacemouse-compact"
    assert match_profile(0x256F, 0xC62E, tuple_).name == "spacemouse-wireless"
    assert match_profile(0x1234, 0x5678, tuple_) is None
    assert find_profile("256f:c635", tuple_) is profiles["spacemouse-compact"]


def test_good_profile(tmp_path: Path) -> None:
    profile = load_profile(write(tmp_path, GOOD))
    assert profile.spec.max_force == 2.0 and profile.spec.has_force and not profile.spec.has_rotation


@pytest.mark.parametrize("old, new, key, words", [
    ('vendor_id = 0x1209\n', '', "vendor_id", "is missing"),
    ('kind = "haptic"', 'kind = "glove"', "kind", "'spacemouse', 'haptic'"),
    ('max_force = 2.0', 'max_force = "lots"', "limits.max_force", "expected a number"),
    ('max_force = 2.0', 'max_force = 2.0\nmax_forse = 3.0', "limits.max_forse", "unknown key"),
    ('type = "int16le", scale = 0.001 }\ny', 'type = "int17", scale = 0.001 }\ny',
     "input.position.x.type", "expected one of"),
    ('x = { report = 1, offset = 1,', 'x = { report = 1, offset = 0,',
     "input.position.x.offset", "report id"),
    ('scale = 0.001 }\nz', 'scale = 0.001, sign = 0 }\nz', "input.position.y.sign", "1 or -1"),
    ('offsets = [1, 3, 5]', 'offsets = [1, 3, 6]', "output.force.offsets[2]", "7-byte report"),
    ('offsets = [1, 3, 5]', 'offsets = [1, 3]', "output.force.offsets", "list of 3"),
    ('max_stiffness = 500.0', 'max_stiffness = 0.0', "limits", "max_stiffness > 0"),
    ('kind = "haptic"', 'kind = "spacemouse"', "spacemouse", "is missing"),
    ('vendor_id = 0x1209', 'vendor_id = 0x12345', "vendor_id", "65535"),
])
def test_bad_profile_names_file_and_key(tmp_path: Path, old: str, new: str, key: str, words: str) -> None:
    """Missing key, wrong type, unknown key, bad values: SettingsError naming file and key."""
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(SettingsError) as caught:
        load_profile(path)
    message = str(caught.value)
    assert caught.value.source == str(path) and caught.value.key == key
    assert str(path) in message and f"'{key}'" in message and words in message


def test_spacemouse_cannot_take_force(tmp_path: Path) -> None:
    text = GOOD.replace('kind = "haptic"', 'kind = "spacemouse"\n[spacemouse]\nmode = "rate"')
    with pytest.raises(SettingsError, match="takes no force") as caught:
        load_profile(write(tmp_path, text))
    assert caught.value.key == "output"


@pytest.mark.parametrize("table, key, words", [
    ("[[input.lengths]]\nreport = 5\nlength = 7\n", "input.lengths[0].report", "no input field"),
    ("[[input.lengths]]\nreport = 1\nlength = 6\n", "input.lengths[0].length", "need 7 bytes"),
])
def test_bad_report_lengths(tmp_path: Path, table: str, key: str, words: str) -> None:
    with pytest.raises(SettingsError, match=words) as caught:
        load_profile(write(tmp_path, GOOD + table))
    assert caught.value.key == key


def test_not_toml(tmp_path: Path) -> None:
    with pytest.raises(SettingsError, match="not valid TOML"):
        load_profile(write(tmp_path, "name = "))


def test_duplicate_names(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text(GOOD)
    (tmp_path / "b.toml").write_text(GOOD)
    with pytest.raises(SettingsError, match="already used") as caught:
        load_profiles(tmp_path)
    assert caught.value.key == "name" and "b.toml" in caught.value.source


def test_udev_rule_is_shipped_current_and_uses_uaccess() -> None:
    """The shipped rule is what `udev_rules` makes from the profiles: uaccess, never mode 0666."""
    text = RULE_FILE.read_text()
    assert text == udev_rules(load_profiles())
    assert "MODE" not in text and 'TAG+="uaccess"' in text
    lines = text.splitlines()
    for profile in load_profiles():
        hid_id = f'KERNELS=="*:{profile.vendor_id:04X}:{profile.product_id:04X}.*"'
        hidraw = [line for line in lines if line.startswith('KERNEL=="hidraw*"') and hid_id in line]
        quiet = [line for line in lines if line.startswith('SUBSYSTEM=="input"') and hid_id in line]
        assert len(hidraw) == (not profile.example), profile.name
        assert all(line.endswith('TAG+="uaccess"') for line in hidraw)
        # libinput leaves every device's input nodes alone (the cap never moves the cursor), except
        # the Universal Receiver's, which also carry the desktop's CadMouse.
        shared = profile.name == "universal-receiver"
        assert len(quiet) == (not profile.example and not shared), profile.name
        assert all(line.endswith('ENV{LIBINPUT_IGNORE_DEVICE}="1"') for line in quiet)
    assert PROFILE_DIR.is_dir()


SPACEMOUSE = """
name = "test-cap"
vendor_id = 0x256f
product_id = 0xc635
kind = "spacemouse"
layout = "split"
[limits]
workspace_radius = 0.15
[spacemouse]
mode = "rate"
[input.buttons]
report = 3
offset = 1
"""


@pytest.mark.parametrize("old, new, key, words", [
    ('layout = "split"', 'layout = "diagonal"', "layout", "'split', 'single'"),
    ('mode = "rate"', 'mode = "rate"\ncurve = 9.0', "spacemouse.curve", "in [1.0, 4.0]"),
    ('mode = "rate"', 'mode = "rate"\n[buttons]\nmode = "tap"', "buttons.mode", "'hold', 'toggle'"),
    ('mode = "rate"', 'mode = "rate"\n[workspace]\noffset = [0, 0]', "workspace.offset", "list of 3"),
])
def test_bad_spacemouse_profile_names_file_and_key(tmp_path: Path, old: str, new: str, key: str,
                                                   words: str) -> None:
    text = SPACEMOUSE.replace(old, new)
    with pytest.raises(SettingsError) as caught:
        load_profile(write(tmp_path, text))
    assert caught.value.key.startswith(key) and words in str(caught.value) and "bad.toml" in caught.value.source


def test_layout_and_own_tables(tmp_path: Path) -> None:
    """A layout fills in the axes; the file's own tables stay; known reports must carry no fields."""
    profile = load_profile(write(tmp_path, SPACEMOUSE))
    assert profile.input.rotation.x.report == 2 and profile.input.buttons.report == 3
    text = SPACEMOUSE.replace("[input.buttons]", "[input]\nknown = [3]\n[input.buttons]")
    with pytest.raises(SettingsError, match="carries input fields") as caught:
        load_profile(write(tmp_path, text))
    assert caught.value.key == "input.known[0]"
