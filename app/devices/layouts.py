"""The two report layouts 3Dconnexion's 6-DOF devices use, so a profile names one instead of
spelling out twelve fields.

Sources (none of them written here): the HID report descriptors captured from a SpaceNavigator
(046d:c626) and a SpaceMouse Wireless (256f:c62e) with Wireshark, published in AndunHH/spacemouse
(SpaceNavigator.md, SpaceMouseWireless.md); the per-model table of pyspacemouse
(JakubAndrysek/PySpaceMouse, pyspacemouse/devices.toml: channel and bytes of every axis and
button); and the raw hidapi reads of a SpaceMouse Compact in CloudCompare pull request #2339.

- "split": translation in report 1 and rotation in report 2, each 7 bytes (the id and three
  int16 little-endian, logical range -350..350).  SpaceNavigator, Navigator for Notebooks,
  SpaceExplorer, SpacePilot, SpacePilot Pro, SpaceMouse Pro (cable), SpaceMouse Compact.
- "single": translation and rotation together in one 13-byte report 1 (the id and six int16).
  SpaceMouse Wireless (cable, receiver, Bluetooth), SpaceMouse Pro Wireless (cable, receiver,
  Bluetooth), SpaceMouse Enterprise, the Universal Receiver.

The HID axes are x right, y towards the user, z down (the descriptor's X/Y/Z and Rx/Ry/Rz, a
right-handed frame); the device frame here is x right, y away, z up: the same frame turned half
a turn about x, so y and z (and the rotations about them) change sign.  Scale 1/350 makes full
deflection 1.  A profile's own `input` tables, where it has them, replace the layout's.
"""

from __future__ import annotations

from typing import Any

#: Counts at full deflection: the descriptor's logical maximum (350).
FULL_SCALE = 350
SCALE = 1.0 / FULL_SCALE
#: Device frame from the HID frame: x kept, y and z flipped.
SIGNS = {"x": 1, "y": -1, "z": -1}


def _axes(report: int, first: int) -> dict[str, dict[str, Any]]:
    return {axis: {"report": report, "offset": first + 2 * i, "type": "int16le", "scale": SCALE,
                   "sign": SIGNS[axis]} for i, axis in enumerate("xyz")}


LAYOUTS: dict[str, dict[str, Any]] = {
    "split": {
        "position": _axes(1, 1),
        "rotation": _axes(2, 1),
        "lengths": [{"report": 1, "length": 7}, {"report": 2, "length": 7}],
    },
    "single": {
        "position": _axes(1, 1),
        "rotation": _axes(1, 7),
        "lengths": [{"report": 1, "length": 13}],
    },
}


def expand_layout(data: dict[str, Any], source: str) -> dict[str, Any]:
    """The profile's TOML with its `layout` (if any) turned into `input` tables; the file's own
    input tables win.  SettingsError for a layout that does not exist."""
    from app.settings import SettingsError

    if "layout" not in data:
        return data
    data = dict(data)
    name = data.pop("layout")
    if not isinstance(name, str) or name not in LAYOUTS:
        allowed = ", ".join(repr(n) for n in LAYOUTS)
        raise SettingsError(source, "layout", f"expected one of {allowed}, got {name!r}")
    own = data.get("input", {})
    if not isinstance(own, dict):
        raise SettingsError(source, "input", f"expected a table, got {own!r}")
    data["input"] = {**LAYOUTS[name], **own}
    return data


def layout_of(lengths: dict[int, int]) -> str | None:
    """Which layout a profile's pinned report lengths ({report: bytes}) are: "split", "single" or None."""
    return {(1, 7, 2, 7): "split", (1, 13): "single"}.get(tuple(v for item in sorted(lengths.items()) for v in item))
