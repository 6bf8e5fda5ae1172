"""The device layer: what drives the player's hand besides the mouse.

base: the Device interface; profiles: HID device descriptions (config/devices/*.toml); layouts:
the two 3Dconnexion report layouts profiles name; descriptor: HID report descriptors read into
fields; reports: report bytes <-> values; decode: `vcreature devices --decode`; hid: the hidapi
(hidraw) transport, the HID device and enumeration; spacenav: spacenavd's socket as a device;
backends: optional force devices through their makers' packages; coupling and safety: the force
path; loop: the 1 kHz child process; simulated: a handle for tests; choice: `--device`
resolution; driver: the device as the runtime's Driver (mouse fallback); tester: `vcreature
devices --test`; bench: the loop's timing while the exhibit runs.
"""
