"""The device layer: what drives the player's hand besides the mouse.

base: the Device interface; profiles: HID device descriptions (config/devices/*.toml);
reports: report bytes <-> values; hid: hidapi transport and enumeration; coupling and
safety: the force path; loop: the 1 kHz child process; simulated: a handle for tests;
choice: `--device` resolution; driver: the device as the runtime's Driver (mouse fallback);
tester: `vcreature devices --test`; bench: the loop's timing while the exhibit runs.
"""
