"""Report bytes real devices sent, from public captures (each with its source), for the tests.

Nothing here is made up to fit the parser: a test that needs a longer stream repeats a real
report at the device's own report rate, as the device does while the cap is held still.
"""

#: Raw hidapi reads of a SpaceMouse Compact (256f:c635), posted by prascle in CloudCompare pull
#: request #2339 ("Add 3DConnexion SpaceMouse support on macOS via hidapi"), in the order read.
COMPACT_READS = ["02 20 00 00 00 17 00", "01 12 00 00 00 f8 00", "02 20 00 00 00 19 00",
                 "01 12 00 00 00 12 01", "02 1d 00 00 00 1b 00", "01 0d 00 00 00 25 01"]
#: A SpaceNavigator (046d:c626) read from /dev/hidraw2 during "a single tap on the top" (the first
#: reports of the dump in the Stack Overflow question "How to get started reverse engineering
#: SpaceNavigator peripheral data stream?", mirrored at codedump.io/share/milpUqOhESZ8).
NAVIGATOR_TAP = ["01 f8 ff 14 00 55 00", "02 00 00 15 00 00 00", "01 00 00 b0 ff 04 00",
                 "02 a5 ff 00 00 00 00", "01 00 00 00 00 4b 00", "02 65 00 fe ff 00 00"]
#: SpaceNavigator reports seen with Wireshark (AndunHH/spacemouse, SpaceNavigator.md): a rotation
#: about the second axis, button 1 down, button 2 down, both, all up; at rest the device sends
#: "01 00 00 00 00 00 00" (translation zero, the first packet there).
NAVIGATOR_WIRESHARK = ["02 00 00 e2 ff 00 00", "03 01 00", "03 02 00", "03 03 00", "03 00 00"]
NAVIGATOR_REST = "01 00 00 00 00 00 00"
#: The SpaceNavigator's report period while the cap is off centre: 8 ms (same source).
NAVIGATOR_PERIOD = 0.008
#: The SpaceMouse Wireless's battery report as Wireshark decoded it (AndunHH/spacemouse,
#: SpaceMouseWireless.md): id 0x17, battery strength 100, vendor bit 1.
WIRELESS_BATTERY = "17 64 01"


def reports(hexes: list[str]) -> list[bytes]:
    """The captures as bytes."""
    return [bytes.fromhex(h) for h in hexes]

#: HID report descriptors captured with Wireshark and published (item by item, decoded) in
#: AndunHH/spacemouse: SpaceNavigator.md ("HID Report of Space Navigator", 217 bytes, 046d:c626)
#: and SpaceMouseWireless.md ("HID Report of SpaceMouse Wireless", 270 bytes, 256f:c62e, cable).
NAVIGATOR_DESCRIPTOR = (
    "05010908a101a100850116a2fe265e013688fa467805550c6511093009310932751095038106c0a10085020933"
    "09340935751095038106c0a102850305010509190129021500250135004501750195028102950e8103c0a10285"
    "040508094b15002501950175019102950175079103c00600ff0901a1021580257f7508093aa102850509209501"
    "b102c0a102850609219501b102c0a102850709229501b102c0a102850809239507b102c0a102850909249507b1"
    "02c0a102850a09259507b102c0a102850b09269501b102c0a1028513092e9501b102c0c0c0")
WIRELESS_DESCRIPTOR = (
    "05010908a101a100850116a2fe265e013688fa467805550c6511093009310932093309340935751095068102c0"
    "a102850305010509190129021500250135004501750195028102950e8103c0a10285040508094b150025019501"
    "75019102950175079103c0a1028517150025645500650005060920750895018102150025010600ff0927750195"
    "01810275078103c00600ff0901a1021580257f7508093aa102850509209501b102c0a102850609219501b102c0"
    "a102850709229501b102c0a102850809239507b102c0a102850909249507b102c0a102850a09259507b102c0a1"
    "02850b09269501b102c0a1028513092e9501b102c0a102851909319504b102c0a102851a09329507b102c0c0c0")
