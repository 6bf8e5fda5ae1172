"""`vcreature devices --decode`: real reports from public captures decoded on the command line."""

from __future__ import annotations

import json

from conftest import vcreature


def test_decode_prints_one_json_line_per_report_in_raw_counts() -> None:
    """The SpaceMouse Compact's reads from CloudCompare pull request #2339, a report id the layout
    does not read, and the SpaceMouse Wireless's battery report (AndunHH/spacemouse) by ids."""
    out = vcreature("devices", "--decode", "spacemouse-compact", "01 12 00 00 00 f8 00", "02200000001700",
                    "07 00")
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert lines[0] == {"report": 1, "axes": {"x": 18, "y": 0, "z": 248}, "buttons": []}
    assert lines[1] == {"report": 2, "axes": {"rx": 32, "ry": 0, "rz": 23}, "buttons": []}
    assert lines[2]["report"] == 7 and "not one this layout reads" in lines[2]["error"]
    out = vcreature("devices", "--decode", "256f:c62e", "17 64 01", "01 12 00 00 00 f8 00", "03 01 00")
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert lines[0]["battery"] == 100
    assert lines[1]["report"] == 1 and "13" in lines[1]["error"]  # a 7-byte report 1 on a 13-byte model
    assert lines[2] == {"report": 3, "axes": {}, "buttons": [0]}


def test_decode_bad_name_or_hex_exits_2_with_one_line() -> None:
    cases = ((["nosuchmouse", "01 00"], "no such profile"), (["spacenavigator", "0x1z"], "not a report in hex"))
    for args, words in cases:
        out = vcreature("devices", "--decode", *args)
        assert out.returncode == 2 and out.stdout == ""
        assert len(out.stderr.strip().splitlines()) == 1 and words in out.stderr
