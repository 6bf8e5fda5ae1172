"""Optional force-device backends: listed with why they are (not) usable, refused by name with the
package to install, and the Force Dimension adapter against a stand-in for its SDK module."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from app.devices.backends import BACKENDS, ForceDimensionDevice, availability, describe_backends
from app.devices.base import DeviceDisconnected, DeviceError
from app.devices.choice import choose_device
from app.devices.coupling import CouplingState
from app.devices.loop import LoopCore
from app.devices.safety import SafetySettings

#: A stand-in for forcedimension-core's dhd module (the SDK itself needs the hardware): the calls
#: the adapter makes, with the semantics the package documents (-1 on failure, out= buffers).
FAKE_DHD = '''
state = {"open": 0, "fail_opens": 0, "pos": [0.01, 0.02, 0.03], "vel": [0.1, 0.2, 0.3],
         "force": None, "buttons": 1, "enabled": False, "closed": 0}
def open():
    if state["fail_opens"] > 0:
        state["fail_opens"] -= 1
        return -1
    state["open"] += 1
    return 0
def errorGetLastStr():
    return "no device found"
def enableForce(enable, ID=-1):
    state["enabled"] = enable
    return 0
def getPosition(out, ID=-1):
    out[:] = state["pos"]
    return 0
def getLinearVelocity(out, ID=-1):
    out[:] = state["vel"]
    return 0
def getButtonMask(ID=-1):
    return state["buttons"]
def setForce(f, ID=-1):
    state["force"] = list(f)
    return 0
def close(ID=-1):
    state["closed"] += 1
    return 0
'''


def test_backends_not_installed_are_listed_with_what_to_install() -> None:
    lines = describe_backends()
    assert len(lines) == len(BACKENDS) == 3
    for line, backend in zip(lines, BACKENDS, strict=True):
        ok, why = availability(backend)
        if not ok:
            assert "unavailable" in line and (backend.package in line or "native library" in line)
    if not availability(BACKENDS[0])[0]:
        with pytest.raises(DeviceError, match="pip install forcedimension-core"):
            choose_device("forcedimension")


@pytest.fixture()
def fake_sdk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    package = tmp_path / "forcedimension_core"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "dhd.py").write_text(FAKE_DHD)
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("forcedimension_core", "forcedimension_core.dhd"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    import forcedimension_core.dhd as dhd

    return dhd


def test_force_dimension_adapter_frames_and_zero_force(fake_sdk: object) -> None:
    """dhd's frame (x towards the user, y right, z up) into the device frame and back; the
    choice is made by name once the package imports; close sends zero force."""
    assert availability(BACKENDS[0])[0]
    choice = choose_device("forcedimension")
    device = choice.create()
    assert isinstance(device, ForceDimensionDevice) and choice.spec.has_force
    device.open()
    reading = device.poll()
    assert np.allclose(reading.position, [0.02, -0.01, 0.03]) and np.allclose(reading.velocity, [0.2, -0.1, 0.3])
    assert reading.buttons == 1 and fake_sdk.state["enabled"]
    device.set_wrench(np.array([1.0, 0.5, -0.25]), np.zeros(3))  # right, away, down
    assert fake_sdk.state["force"] == [-0.5, 1.0, -0.25]         # away is dhd -x, right is dhd +y
    device.close()
    assert fake_sdk.state["force"] == [0.0, 0.0, 0.0] and fake_sdk.state["closed"] == 1


def test_force_dimension_not_there_yet_is_retried_by_the_loop(fake_sdk: object) -> None:
    """No device answers for two opens (not plugged in): disconnects the loop retries, then it
    drives; a read failure later is a disconnect with zero force."""
    fake_sdk.state["fail_opens"] = 2
    core = LoopCore(choose_device("forcedimension").create(), reopen_every=0.1,
                    safety=SafetySettings(ramp_time=0.0, engage_hold=0.0))
    t = 5.0
    state = CouplingState(np.zeros(3), np.zeros(3), 0.0, t)
    for _ in range(2):
        core.step(t, state)
        assert not core.connected and "no device" in core.last_error
        t += 0.1
    core.step(t, CouplingState(np.zeros(3), np.zeros(3), 0.0, t))
    assert core.connected and core.reading is not None
    fake_sdk.getPosition = lambda out, ID=-1: -1
    core.step(t + 0.001, CouplingState(np.zeros(3), np.zeros(3), 0.0, t + 0.001))
    assert not core.connected and core.safety.reason == "disconnected"
    assert fake_sdk.state["force"] == [0.0, 0.0, 0.0]
    with pytest.raises(DeviceDisconnected):
        device = ForceDimensionDevice(BACKENDS[0].spec)
        fake_sdk.state["fail_opens"] = 1
        device.open()
