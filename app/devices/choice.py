"""`--device auto|mouse|simulated|NAME`: which device drives the hand, as a picklable recipe.

The device itself is built by `DeviceChoice.create()` inside the device loop's child process
(a hidapi handle cannot cross processes).  The app never looks at the name: it starts the
loop when `choice.spec.has_position`, and otherwise drives the hand with the mouse.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.devices.base import MOUSE, Device, DeviceError, DeviceSpec, NullDevice
from app.devices.profiles import Profile, find_profile, load_profiles, match_profile
from app.devices.simulated import SIMULATED_SPEC, HandScript, SimulatedDevice

CHOICES_HELP = "auto (the first connected device with a profile, else the mouse), mouse, simulated, " \
               "or a profile name / vvvv:pppp ids"


@dataclass(frozen=True)
class DeviceChoice:
    """A device to open later: a HID profile (and serial), the simulated handle, or none (mouse).

    `replay` (with a profile): recorded reports played back instead of hidapi (ReplayTransport
    items: bytes, None or UNPLUG), so a recorded session, unplug included, runs the real loop.
    """

    spec: DeviceSpec
    profile: Profile | None = None
    serial: str | None = None
    script: HandScript | None = None
    replay: tuple[bytes | str | None, ...] | None = None
    replay_fail_opens: int = 2

    @property
    def uses_loop(self) -> bool:
        """Whether there is a device to run the device loop for (False: the mouse drives)."""
        return self.spec.has_position

    def create(self) -> Device:
        """Build the device (not yet opened)."""
        if self.profile is not None and self.replay is not None:
            from app.devices.hid import HidDevice, ReplayTransport

            return HidDevice(self.profile, ReplayTransport(self.replay, self.replay_fail_opens))
        if self.profile is not None:
            from app.devices.hid import open_hid_device

            return open_hid_device(self.profile, self.serial)
        if self.script is not None:
            return SimulatedDevice(self.script, spec=self.spec)
        return NullDevice(self.spec.name)


MOUSE_CHOICE = DeviceChoice(MOUSE.spec)
SIMULATED_CHOICE = DeviceChoice(SIMULATED_SPEC, script=HandScript())


def choose_device(name: str, profiles: tuple[Profile, ...] | None = None,
                  enumerate_fn: Callable[[], list[dict[str, Any]]] | None = None) -> DeviceChoice:
    """The device `--device NAME` means; DeviceError listing the choices if there is none.

    "auto" takes the first connected HID device that has a profile (a haptic one before a
    SpaceMouse; never an example profile), else the mouse.  A named profile is chosen even if
    its device is not plugged in yet: the loop keeps trying to open it and the mouse drives
    the hand meanwhile.
    """
    if name == "mouse":
        return MOUSE_CHOICE
    if name == "simulated":
        return SIMULATED_CHOICE
    profiles = load_profiles() if profiles is None else profiles
    if name == "auto":
        try:
            if enumerate_fn is None:
                import hid

                enumerate_fn = hid.enumerate
            infos = enumerate_fn()
        except (ImportError, OSError):
            return MOUSE_CHOICE
        found = []
        for info in infos:
            profile = match_profile(info.get("vendor_id", 0), info.get("product_id", 0), profiles)
            if profile is not None and not profile.example:  # an example's ids are nobody's device
                found.append((profile.kind != "haptic", profile, info.get("serial_number") or None))
        if not found:
            return MOUSE_CHOICE
        _, profile, serial = min(found, key=lambda item: (item[0], item[1].name))
        return DeviceChoice(profile.spec, profile, serial)
    profile = find_profile(name, profiles)
    if profile is None:
        names = ", ".join(p.name for p in profiles)
        raise DeviceError(f"--device {name!r}: no such device; expected {CHOICES_HELP} "
                          f"(profiles: {names})")
    return DeviceChoice(profile.spec, profile)
