"""`vcreature devices --decode NAME HEX [HEX ...]`: raw reports decoded with a profile's layout.

For support and tests: a user pastes what hidapi (or `hexdump`, or Wireshark) showed and sees
what the profile makes of it, one JSON line per report, the axes in the device's own counts
before any scale, sign or mapping.  An unknown NAME or a string that is not hex is bad input
(DeviceError: one line, exit 2); a report the layout cannot read is an "error" line, not a failure.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import TextIO

from app.devices.base import DeviceError
from app.devices.profiles import find_profile, load_profiles
from app.devices.reports import decode_report, input_table


def parse_hex(text: str) -> bytes:
    """Report bytes from hex ("01 12 00", "011200", "01:12:00"); DeviceError if it is not hex."""
    cleaned = "".join(text.replace(":", " ").replace("-", " ").split())
    try:
        data = bytes.fromhex(cleaned)
    except ValueError:
        data = b""
    if not data:
        raise DeviceError(f"--decode: {text!r} is not a report in hex (expected e.g. '01 12 00 00 00 f8 00', "
                          "the report id first)")
    return data


def decode_command(name: str, hexes: Sequence[str], out: TextIO = sys.stdout) -> int:
    """Print one JSON line per report; DeviceError for an unknown profile or bad hex (before any output)."""
    profiles = load_profiles()
    profile = find_profile(name, profiles)
    if profile is None:
        names = ", ".join(p.name for p in profiles)
        raise DeviceError(f"--decode {name!r}: no such profile; expected a profile name or vvvv:pppp "
                          f"ids (profiles: {names})")
    if not hexes:
        raise DeviceError("--decode NAME needs at least one report in hex after the name")
    reports = [parse_hex(text) for text in hexes]
    table = input_table(profile)
    for data in reports:
        out.write(json.dumps(decode_report(data, table)) + "\n")
    return 0
