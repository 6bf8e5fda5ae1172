"""HID devices over a replay of real report bytes; the hidapi transport against a stand-in."""

from __future__ import annotations

import struct
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from captures import COMPACT_READS, NAVIGATOR_PERIOD, NAVIGATOR_REST, NAVIGATOR_TAP, NAVIGATOR_WIRESHARK, reports

from app.devices import hid as hidmod
from app.devices.base import DeviceDisconnected, DeviceError
from app.devices.choice import MOUSE_CHOICE, SIMULATED_CHOICE, choose_device
from app.devices.coupling import CouplingState
from app.devices.hid import (
    UNPLUG,
    DevicePermissionError,
    HidDevice,
    HidTransport,
    RecordingTransport,
    ReplayTransport,
    format_rows,
    list_devices,
    response,
)
from app.devices.loop import LoopCore
from app.devices.profiles import PROFILE_DIR, load_profile, load_profiles
from app.devices.safety import SafetySettings

OLD = load_profile(PROFILE_DIR / "spacenavigator.toml")
HAPTIC = load_profile(PROFILE_DIR / "example-haptic.toml")


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def handle(x_mm: float, buttons: int = 0) -> bytes:
    return struct.pack("<B3f4fB", 1, x_mm, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, buttons)


def held(report: str, seconds: float, period: float = NAVIGATOR_PERIOD, poll: float = 0.001) -> list[bytes | None]:
    """A replay script for one poll a `poll` seconds: the real `report` once per report period, as
    a device sends it while the cap is held still, nothing in between (items are reads: the poll
    that gets the report reads once more and finds nothing)."""
    every = round(period / poll)
    return [bytes.fromhex(report), *[None] * every] * round(seconds / period)


def run(device: HidDevice, clock: Clock, polls: int) -> list:
    readings = []
    for _ in range(polls):
        clock.t += 0.001
        readings.append(device.poll())
    return readings


def test_spacemouse_rate_mode_moves_along_the_pushed_axes() -> None:
    """The SpaceNavigator's tap on top (x -8, y 20, z 85 counts: HID z down) held for 0.2 s: the
    hand goes down, a little towards the user (device -y), at the speed the curve gives."""
    clock = Clock()
    tap = NAVIGATOR_TAP[0]
    device = HidDevice(OLD, ReplayTransport(held(tap, 0.2) + held(NAVIGATOR_REST, 0.024)), clock)
    device.open()
    readings = run(device, clock, 200)
    settings = OLD.spacemouse
    expected = settings.speed * response(np.array([-8, -20, -85]) / 350, settings.deadband, settings.curve)
    assert readings[-1].velocity == pytest.approx(expected, rel=0.02)
    assert readings[-1].position[2] < -0.004 and readings[-1].position[1] < 0.0
    assert readings[-1].position[0] == 0.0  # -8 counts is inside the dead zone
    rest = run(device, clock, 30)  # the device sends zeros when let go: the hand stops at once
    assert np.allclose(rest[-1].velocity, 0.0) and device.stale_stops == 0


def test_a_silent_deflected_cap_stops_the_hand() -> None:
    """Rate mode, the cap deflected, then the reports stop (a wireless device out of range sends
    nothing, not zeros): the hand moves on for at most `stale_periods` report periods, then stops."""
    clock = Clock()
    replay = ReplayTransport(held(NAVIGATOR_TAP[0], 0.1)[:-8])  # the last report, then silence
    device = HidDevice(OLD, replay, clock)
    device.open()
    while replay.position < len(replay.script):
        moving = run(device, clock, 1)
    assert moving[-1].velocity[2] < -0.02
    after = run(device, clock, 100)
    limit = OLD.spacemouse.stale_periods * OLD.spacemouse.report_period
    still = [i for i, r in enumerate(after) if np.allclose(r.velocity, 0.0)]
    assert still and still[0] * 0.001 <= limit + 0.002 and still == list(range(still[0], 100))
    assert device.stale_stops == 1
    assert after[-1].position[2] == pytest.approx(after[still[0]].position[2])


def test_spacemouse_stays_in_workspace_and_reads_buttons() -> None:
    """The Compact's strongest read (293 counts down) held for 2 s: the hand stops at the workspace
    radius; button 1 (the SpaceNavigator's report 3 from Wireshark, same layout) reads as bit 0."""
    clock = Clock()
    compact = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
    script = held(COMPACT_READS[5], 2.0, period=compact.spacemouse.report_period)
    script[1] = bytes.fromhex(NAVIGATOR_WIRESHARK[1])  # button 1 down
    device = HidDevice(compact, ReplayTransport(script), clock)
    device.open()
    reading = run(device, clock, 2000)[-1]
    assert np.linalg.norm(reading.position) == pytest.approx(compact.limits.workspace_radius)
    assert reading.position[2] < -0.1 and reading.buttons == 1


def test_spacemouse_position_mode() -> None:
    """Position mode: the cap's deflection (here the Compact's 248 counts down, no dead zone, linear)
    puts the hand that share of the workspace radius down."""
    profile = replace(OLD, spacemouse=replace(OLD.spacemouse, mode="position", deadband=0.0, curve=1.0))
    device = HidDevice(profile, ReplayTransport(reports([COMPACT_READS[1]])), Clock())
    device.open()
    position = device.poll().position
    assert position[2] == pytest.approx(-248 / 350 * OLD.limits.workspace_radius, rel=1e-6)
    assert position[0] == pytest.approx(18 / 350 * OLD.limits.workspace_radius, rel=1e-6)


def test_haptic_device_reading_velocity_and_force_out() -> None:
    clock = Clock()
    replay = ReplayTransport([handle(0.0), None, handle(1.0, buttons=4), None])
    device = HidDevice(HAPTIC, replay, clock)
    device.open()
    assert device.poll().position[0] == 0.0
    clock.t += 0.001
    reading = device.poll()
    assert reading.position[0] == pytest.approx(0.001) and reading.buttons == 4
    assert reading.velocity[0] > 0.0
    clock.t += 0.001
    assert device.poll() is None  # nothing new from a haptic device
    device.set_wrench(np.array([0.5, 0.0, -1.0]), np.zeros(3))
    assert replay.written[-1] == struct.pack("<Bhhh", 2, 500, 0, -1000)


def test_disconnect_and_reconnect_through_the_loop() -> None:
    """The replay stops (unplug), the loop zeroes force and reopens until the device is back."""
    clock = Clock()
    script = [handle(0.0), None] * 5 + [UNPLUG] + [handle(0.0), None] * 50
    replay = ReplayTransport(script, fail_opens=3)
    core = LoopCore(HidDevice(HAPTIC, replay, clock), safety=SafetySettings(ramp_time=0.0, engage_hold=0.0),
                    reopen_every=0.1)
    state = lambda: CouplingState(np.array([-0.001, 0, 0]), np.zeros(3), 0.0, clock.t)  # noqa: E731
    for _ in range(5):
        core.step(clock.t, state())
        clock.t += 0.001
    assert core.connected and core.force[0] < 0.0  # the pointer was held back in -x: so is the device
    core.step(clock.t, state())
    assert not core.connected and np.all(core.force == 0.0) and core.safety.reason == "disconnected"
    assert "unplugged" in core.last_error
    for _ in range(3):  # three failed reopens, one per reopen period
        clock.t += 0.1
        core.step(clock.t, state())
        assert not core.connected
    clock.t += 0.1
    core.step(clock.t, state())
    assert core.connected and core.reconnects == 1 and replay.opens == 2
    assert core.safety.engaged  # engage_hold 0: re-engaged at once under the small force
    assert core.force[0] < 0.0 and replay.written[-1] != struct.pack("<Bhhh", 2, 0, 0, 0)


class FakeHid:
    """Stands in for the hidapi module: one device node that the user may not open."""

    def __init__(self, infos: list[dict[str, Any]], fail: bool = True) -> None:
        self.infos, self.fail = infos, fail

    def enumerate(self, vendor_id: int = 0, product_id: int = 0) -> list[dict[str, Any]]:
        return [i for i in self.infos
                if vendor_id in (0, i["vendor_id"]) and product_id in (0, i["product_id"])]

    def device(self) -> Any:
        fake = self

        class Handle:
            def open_path(self, path: bytes) -> None:
                if fake.fail:
                    raise OSError("open failed")

            def set_nonblocking(self, flag: int) -> None:
                pass

            def read(self, size: int) -> list[int]:
                raise OSError("read error")

            def write(self, data: bytes) -> int:
                return -1

            def close(self) -> None:
                pass

        return Handle()


INFO = {"path": b"/dev/hidraw7", "vendor_id": 0x046D, "product_id": 0xC626,
        "product_string": "SpaceNavigator", "manufacturer_string": "3Dconnexion", "serial_number": "",
        "interface_number": 0, "usage_page": 1, "usage": 8}


def test_permission_error_names_the_udev_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(hidmod, "_hid", lambda: FakeHid([INFO]))
    monkeypatch.setattr(hidmod.os.path, "exists", lambda p: True)
    monkeypatch.setattr(hidmod.os, "access", lambda p, mode: False)
    monkeypatch.setattr(hidmod.sys, "platform", "linux")
    with pytest.raises(DevicePermissionError) as caught:
        HidTransport(0x046D, 0xC626).open()
    message = str(caught.value)
    assert "/dev/hidraw7" in message and "packaging/udev/70-vcreature-hid.rules" in message
    assert "udevadm" in message and "/etc/udev/rules.d" in message


def test_transport_errors_are_disconnects(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(hidmod, "_hid", lambda: FakeHid([INFO], fail=False))
    with pytest.raises(DeviceDisconnected, match="not connected"):
        HidTransport(0x256F, 0xC635).open()
    transport = HidTransport(0x046D, 0xC626)
    transport.open()
    with pytest.raises(DeviceDisconnected):
        transport.read()
    with pytest.raises(DeviceDisconnected):
        transport.write(b"\x02")


def test_list_devices_rows_and_table(monkeypatch: pytest.MonkeyPatch) -> None:
    other = dict(INFO, vendor_id=0x1234, product_id=0x0001, path=b"/dev/hidraw1", product_string="Keyboard")
    monkeypatch.setattr(hidmod.os.path, "exists", lambda p: True)
    monkeypatch.setattr(hidmod.os, "access", lambda p, mode: False)
    rows = list_devices(load_profiles(), enumerate_fn=lambda: [other, INFO])
    assert [r.profile for r in rows] == ["spacenavigator", None]
    assert rows[0].ids == "046d:c626" and rows[0].accessible is False
    table = format_rows(rows)
    assert "spacenavigator" in table and "denied" in table and "70-vcreature-hid.rules" in table
    assert list_devices(load_profiles(), only_known=True, enumerate_fn=lambda: [other]) == []
    assert "mouse" in format_rows([])


def test_choose_device() -> None:
    profiles = load_profiles()
    assert choose_device("mouse", profiles) is MOUSE_CHOICE and not MOUSE_CHOICE.uses_loop
    assert choose_device("simulated", profiles) is SIMULATED_CHOICE and SIMULATED_CHOICE.uses_loop
    assert choose_device("auto", profiles, enumerate_fn=lambda: []) is MOUSE_CHOICE
    haptic = dict(INFO, vendor_id=0x1209, product_id=0x0001)
    assert choose_device("auto", profiles, enumerate_fn=lambda: [INFO]).profile.name == "spacenavigator"
    both = choose_device("auto", profiles, enumerate_fn=lambda: [INFO, haptic])
    assert both.profile.name == "spacenavigator"  # example profiles are only chosen by name
    real = tuple(replace(p, example=False) for p in profiles)
    assert choose_device("auto", real, enumerate_fn=lambda: [INFO, haptic]).profile.name == "example-haptic"
    assert choose_device("example-haptic", profiles).spec.has_force
    assert choose_device("spacemouse-compact", profiles).spec.has_rotation
    with pytest.raises(DeviceError, match="spacenavigator"):
        choose_device("falcon", profiles)


def test_record_and_replay_round_trip() -> None:
    inner = ReplayTransport(reports(NAVIGATOR_TAP[:1]) + [None] + reports(NAVIGATOR_TAP[1:2]))
    recorder = RecordingTransport(inner)
    recorder.open()
    got = [recorder.read() for _ in range(3)]
    replay = ReplayTransport.from_lines(recorder.lines())
    replay.open()
    assert [replay.read(), replay.read()] == [g for g in got if g is not None]


def test_haptic_velocity_is_per_report_not_per_poll() -> None:
    """Reports every 2 ms, polls every 1 ms: the handle moving 1 mm per report reads 0.5 m/s."""
    clock = Clock()
    script: list[bytes | None] = []
    for i in range(40):
        script += [handle(float(i)), None, None]
    device = HidDevice(HAPTIC, ReplayTransport(script), clock)
    device.open()
    readings = []
    for _ in range(80):
        readings.append(device.poll())
        clock.t += 0.001
    fresh = [r for r in readings if r is not None]
    assert len(fresh) == 40
    assert fresh[-1].velocity[0] == pytest.approx(0.5, rel=0.01)


def test_linux_uses_the_hidraw_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    """On Linux the transport is hidapi's hidraw module (/dev/hidraw* paths, usage pages, no usbhid
    detach), not the wheel's libusb `hid` module."""
    monkeypatch.setattr(hidmod.sys, "platform", "linux")
    module = hidmod._hid()
    assert module.__name__ == "hidraw" and hasattr(module, "enumerate") and hasattr(module, "device")


def test_universal_receiver_opens_its_multi_axis_interface(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Universal Receiver (256f:c652) lists five interfaces; the one with usage page 1, usage 8
    is opened, whatever order they come in; with none of them a multi-axis controller, none is."""
    opened: list[bytes] = []
    pages = [(1, 2), (1, 6), (12, 1), (1, 8), (0xFF00, 1)]
    infos = [dict(INFO, vendor_id=0x256F, product_id=0xC652, path=f"/dev/hidraw{i}".encode(),
                  interface_number=i, usage_page=page, usage=usage) for i, (page, usage) in enumerate(pages)]
    fake = FakeHid(infos[::-1], fail=False)
    handle = fake.device

    def device() -> Any:
        h = handle()
        h.open_path = opened.append  # type: ignore[method-assign]
        return h

    fake.device = device  # type: ignore[method-assign]
    monkeypatch.setattr(hidmod, "_hid", lambda: fake)
    transport = HidTransport(0x256F, 0xC652)
    transport.open()
    assert opened == [b"/dev/hidraw3"] and "/dev/hidraw3" in transport.description
    fake.infos = [i for i in infos if i["usage"] != 8]
    with pytest.raises(DeviceDisconnected, match="multi-axis"):
        transport.open()


def test_battery_and_grab_button_reach_the_app_through_the_loop() -> None:
    """The SpaceMouse Wireless's battery report (AndunHH/spacemouse) and a button-1 report through
    the loop's tick and its shared block: the app sees 100 % and the grasp asked for."""
    from captures import WIRELESS_BATTERY

    from app.devices.loop import OUT, STATE, DeviceLink, SeqBlock, _publish

    wireless = load_profile(PROFILE_DIR / "spacemouse-wireless.toml")
    clock = Clock()
    script = reports([WIRELESS_BATTERY, NAVIGATOR_WIRESHARK[1]])  # same button report layout (report 3)
    core = LoopCore(HidDevice(wireless, ReplayTransport(script), clock), buttons=wireless.buttons)
    out, state = SeqBlock(OUT), SeqBlock(STATE)
    link = DeviceLink(out.raw, state.raw)
    for _ in range(3):
        clock.t += 0.001
        core.step(clock.t, None)
        _publish(out, core, 0, 0, {})
    sample = link.latest()
    assert sample.battery == 100.0 and sample.grasp and sample.reading.buttons == 1
    assert core.device.counter.dropped == 0


def test_listing_marks_the_receivers_multi_axis_interface(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Universal Receiver's five interfaces: only the multi-axis one carries the profile in the
    listing, and `--device auto` judges access by that node."""
    monkeypatch.setattr(hidmod.os.path, "exists", lambda p: True)
    monkeypatch.setattr(hidmod.os, "access", lambda p, mode: p != "/dev/hidraw3")
    pages = [(1, 2), (1, 6), (12, 1), (1, 8), (0xFF00, 1)]
    infos = [dict(INFO, vendor_id=0x256F, product_id=0xC652, path=f"/dev/hidraw{i}".encode(),
                  interface_number=i, usage_page=page, usage=usage) for i, (page, usage) in enumerate(pages)]
    rows = list_devices(load_profiles(), enumerate_fn=lambda: infos)
    assert [(r.path, r.profile) for r in rows if r.profile] == [("/dev/hidraw3", "universal-receiver")]
    assert "/dev/hidraw3" in format_rows(rows)  # the advice names the node that is read
    got = choose_device("auto", load_profiles(), enumerate_fn=lambda: infos, spacenavd=lambda: True)
    assert got.backend == "spacenavd" and got.profile.name == "universal-receiver"


def test_hidraw_replug_under_another_node(monkeypatch: pytest.MonkeyPatch) -> None:
    """Unplugged (reads fail), replugged as another /dev/hidraw node: the loop reopens by ids and
    reads the real reports again from the new node."""
    reads = iter(reports(COMPACT_READS[:2]))
    fake = FakeHid([dict(INFO, vendor_id=0x256F, product_id=0xC635, path=b"/dev/hidraw3")], fail=False)
    handle = fake.device
    paths: list[bytes] = []

    def device() -> Any:
        h = handle()
        h.open_path = paths.append  # type: ignore[method-assign]
        h.read = lambda size: list(next(reads, b""))  # type: ignore[method-assign]
        return h

    fake.device = device  # type: ignore[method-assign]
    monkeypatch.setattr(hidmod, "_hid", lambda: fake)
    compact = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
    clock = Clock()
    core = LoopCore(HidDevice(compact, HidTransport(0x256F, 0xC635), clock), reopen_every=0.1)
    core.step(clock.t, None)
    assert core.connected and core.device.counter.parsed == 2  # one poll drains what is queued

    def gone(size: int) -> list[int]:
        raise OSError("read error")

    fake.infos = []
    core.device.transport._device.read = gone
    clock.t += 0.001
    core.step(clock.t, None)
    assert not core.connected and "read failed" in core.last_error
    clock.t += 0.1
    core.step(clock.t, None)
    assert not core.connected and "not connected" in core.last_error
    fake.infos = [dict(INFO, vendor_id=0x256F, product_id=0xC635, path=b"/dev/hidraw7")]
    reads = iter(reports(COMPACT_READS[2:4]))
    clock.t += 0.1
    core.step(clock.t, None)
    assert core.connected and paths == [b"/dev/hidraw3", b"/dev/hidraw7"] and core.reconnects == 1
    assert core.device.counter.parsed == 4 and core.device.counter.dropped == 0
