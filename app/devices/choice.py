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
from app.devices.profiles import ButtonActions, Profile, find_profile, load_profiles, match_profile
from app.devices.simulated import SIMULATED_BUTTONS, SIMULATED_SPEC, HandScript, SimulatedDevice

CHOICES_HELP = "auto (the first connected device with a profile, through spacenavd where its own node " \
               "cannot be opened, else the mouse), mouse, simulated, spacenavd, a force-device backend " \
               "(forcedimension, openhaptics, haply), or a profile name / vvvv:pppp ids"
#: The profile whose settings a spacenavd device gets when the model is not known.
SPACENAVD_DEFAULT = "spacenavigator"


@dataclass(frozen=True)
class DeviceChoice:
    """A device to open later: a HID profile (and serial), the simulated handle, or none (mouse).

    `replay` (with a profile): recorded reports played back instead of hidapi (ReplayTransport
    items: bytes, None or UNPLUG), so a recorded session, unplug included, runs the real loop.
    `backend` "spacenavd": the profile's device read through spacenavd's socket, not hidraw.
    """

    spec: DeviceSpec
    profile: Profile | None = None
    serial: str | None = None
    script: HandScript | None = None
    replay: tuple[bytes | str | None, ...] | None = None
    replay_fail_opens: int = 2
    backend: str = "hid"

    @property
    def buttons(self) -> ButtonActions | None:
        """What the device's buttons do: its profile's, the simulated handle's grab button, or
        None (no buttons)."""
        if self.profile is not None:
            return self.profile.buttons
        return SIMULATED_BUTTONS if self.script is not None else None

    @property
    def uses_loop(self) -> bool:
        """Whether there is a device to run the device loop for (False: the mouse drives)."""
        return self.spec.has_position

    def create(self) -> Device:
        """Build the device (not yet opened)."""
        if self.profile is None and self.backend != "hid":
            from app.devices.backends import find_backend

            backend = find_backend(self.backend)
            if backend is not None:
                return backend.factory()
        if self.profile is not None and self.backend == "spacenavd":
            from app.devices.spacenav import SpacenavDevice

            return SpacenavDevice(self.profile)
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


def spacenavd_choice(profile: Profile) -> DeviceChoice:
    """`profile`'s device (its settings) read through spacenavd."""
    from dataclasses import replace

    return DeviceChoice(replace(profile.spec, name=f"{profile.name} via spacenavd"), profile, backend="spacenavd")


def _openable(info: dict[str, Any]) -> bool:
    """Whether this user may open the interface's node (a path that is not a file: assume so)."""
    import os

    path = info.get("path", b"")
    node = path.decode(errors="replace") if isinstance(path, bytes) else str(path)
    return not os.path.exists(node) or os.access(node, os.R_OK | os.W_OK)


def choose_device(name: str, profiles: tuple[Profile, ...] | None = None,
                  enumerate_fn: Callable[[], list[dict[str, Any]]] | None = None,
                  spacenavd: Callable[[], bool] | None = None) -> DeviceChoice:
    """The device `--device NAME` means; DeviceError listing the choices if there is none.

    "auto" takes the first connected HID device that has a profile (a haptic one before a
    SpaceMouse; never an example profile), through spacenavd when its node cannot be opened and
    the daemon runs (`spacenavd`: whether it does), else the mouse; with no HID device seen but
    the daemon running, spacenavd.  A named profile is chosen even if
    its device is not plugged in yet: the loop keeps trying to open it and the mouse drives
    the hand meanwhile.
    """
    if name == "mouse":
        return MOUSE_CHOICE
    if name == "simulated":
        return SIMULATED_CHOICE
    profiles = load_profiles() if profiles is None else profiles
    if spacenavd is None:
        from app.devices.spacenav import daemon_running as spacenavd
    if name == "spacenavd":
        return spacenavd_choice(find_profile(SPACENAVD_DEFAULT, profiles) or profiles[0])
    from app.devices.backends import availability, find_backend

    backend = find_backend(name)
    if backend is not None:
        usable, why = availability(backend)
        if not usable:
            raise DeviceError(f"--device {name!r}: {why}")
        return DeviceChoice(backend.spec, backend=backend.name)
    if name == "auto":
        try:
            if enumerate_fn is None:
                from app.devices.hid import _hid

                enumerate_fn = _hid().enumerate
            infos = enumerate_fn()
        except (ImportError, OSError):
            infos = []
        from app.devices.hid import device_interfaces

        found = []
        for info in device_interfaces(infos):
            profile = match_profile(info.get("vendor_id", 0), info.get("product_id", 0), profiles)
            if profile is not None and not profile.example:  # an example's ids are nobody's device
                found.append((profile.kind != "haptic", profile, info.get("serial_number") or None,
                              _openable(info)))
        if not found:
            default = find_profile(SPACENAVD_DEFAULT, profiles)
            return spacenavd_choice(default) if default is not None and spacenavd() else MOUSE_CHOICE
        _, profile, serial, openable = min(found, key=lambda item: (item[0], item[1].name))
        if not openable and profile.kind == "spacemouse" and spacenavd():
            return spacenavd_choice(profile)
        return DeviceChoice(profile.spec, profile, serial)
    profile = find_profile(name, profiles)
    if profile is None:
        names = ", ".join(p.name for p in profiles)
        raise DeviceError(f"--device {name!r}: no such device; expected {CHOICES_HELP} "
                          f"(profiles: {names})")
    return DeviceChoice(profile.spec, profile)
