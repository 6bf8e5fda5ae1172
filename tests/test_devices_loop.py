"""The device loop: one tick's force path in-process, and the 1 kHz child process."""

from __future__ import annotations

import time

import numpy as np

from app.devices.base import DeviceReading
from app.devices.choice import DeviceChoice
from app.devices.coupling import CouplingState, Workspace
from app.devices.loop import DeviceLoop, LoopCore, LoopSettings
from app.devices.safety import SafetySettings
from app.devices.simulated import SIMULATED_SPEC, HandScript, SimulatedDevice

FAST = SafetySettings(ramp_time=0.0, engage_hold=0.0)


class Clock:
    def __init__(self) -> None:
        self.t = 10.0

    def __call__(self) -> float:
        return self.t


class Breaks(SimulatedDevice):
    """A simulated device whose poll raises once, on the `when`-th call."""

    def __init__(self, when: int, clock: Clock) -> None:
        super().__init__(clock=clock)
        self.calls, self.when = 0, when

    def poll(self) -> DeviceReading:
        self.calls += 1
        if self.calls == self.when:
            raise RuntimeError("driver bug")
        return super().poll()


def held_back(clock: Clock) -> CouplingState:
    """The pointer held 0.5 mm behind the device in -x (the handle starts at the origin): a
    small force, under the engage threshold."""
    return CouplingState(np.array([-0.0005, 0.0, 0.0]), np.zeros(3), 0.0, clock.t)


def test_exception_zeroes_force_and_reopens() -> None:
    clock = Clock()
    device = Breaks(when=4, clock=clock)
    core = LoopCore(device, safety=FAST, reopen_every=0.01)
    for _ in range(3):
        core.step(clock.t, held_back(clock))
        clock.t += 0.001
    assert device.force[0] < 0.0
    core.step(clock.t, held_back(clock))
    assert not device.force.any() and core.safety.reason == "fault" and core.errors == 1
    assert "driver bug" in core.last_error and not core.connected
    clock.t += 0.02
    core.step(clock.t, held_back(clock))
    assert core.connected and core.reconnects == 1


def test_exit_zeroes_force_and_closes() -> None:
    clock = Clock()
    device = SimulatedDevice(clock=clock)
    core = LoopCore(device, safety=FAST)
    core.step(clock.t, held_back(clock))
    assert device.force.any()
    core.shutdown()
    assert not device.force.any() and not device.is_open and core.safety.reason == "exit"


def test_stale_or_missing_state_sends_zero() -> None:
    clock = Clock()
    device = SimulatedDevice(clock=clock)
    core = LoopCore(device, safety=FAST)
    core.step(clock.t, None)
    assert not device.force.any() and core.safety.reason == "stale"
    old = held_back(clock)
    clock.t += 0.026  # a state older than a control period and a bit
    core.step(clock.t, old)
    assert not device.force.any() and core.safety.reason == "stale"
    core.step(clock.t, held_back(clock))
    assert device.force[0] < 0.0


def test_child_process_loop_runs_near_1khz_and_pushes_back() -> None:
    """The hand pushes the simulated handle along +x.  The pointer follows freely for 0.4 s (the
    force engages and ramps in), then a wall at world x = 0.53 stops it, so the loop pushes the
    handle back (-x) until it balances the hand.  Timing is reported, not asserted."""
    script = HandScript(push=(1.0, 0.0, 0.0), stiffness=0.0, damping=2.0)
    choice = DeviceChoice(SIMULATED_SPEC, script=script)
    workspace = Workspace(scale=1.0, offset=(0.5, 0.0, 0.0))
    safety = SafetySettings(ramp_time=0.2, engage_hold=0.02, stale_after=0.05)
    loop = DeviceLoop(choice, workspace, safety=safety, settings=LoopSettings(stats_every=0.1))
    loop.start()
    try:
        assert loop.running
        start = time.monotonic()
        while time.monotonic() < start + 1.5:
            sample = loop.latest()
            seen = sample is not None and sample.reading is not None
            target = sample.target if seen else np.array([0.5, 0.0, 0.0])
            wall = 0.53 if time.monotonic() > start + 0.4 else 1.0
            pointer = np.minimum(target, [wall, 1.0, 1.0])
            loop.publish_state(pointer, np.zeros(3), 0.0)
            time.sleep(0.001)
        sample = loop.latest()
    finally:
        code = loop.stop()
    print(f"\nhandle target {sample.target}, force {sample.force}, reason {sample.reason}")
    assert sample is not None and sample.connected and sample.reading is not None
    stats = sample.stats
    print(f"\ndevice loop (child process, simulated device): {stats.rate_hz:.0f} Hz over {stats.iterations} "
          f"ticks; period p50 {stats.period_p50 * 1e3:.3f} ms, p99 {stats.period_p99 * 1e3:.3f} ms, "
          f"max {stats.period_max * 1e3:.2f} ms; state age p50 {stats.age_p50 * 1e3:.3f} ms, "
          f"p99 {stats.age_p99 * 1e3:.3f} ms")
    assert stats.iterations > 100 and stats.rate_hz > 0
    assert sample.target[0] > 0.53 and sample.force[0] < 0.0 and sample.reason in ("ok", "ramping")
    assert code == 0 and not loop.running
    final = loop.latest()
    assert final is not None and final.stopped and not final.force.any() and final.reason == "exit"


def test_loop_for_a_device_not_plugged_in_reports_disconnected() -> None:
    """A named device that is not connected: the child runs, keeps retrying, says disconnected."""
    from app.devices.profiles import PROFILE_DIR, load_profile

    profile = load_profile(PROFILE_DIR / "example-haptic.toml")
    loop = DeviceLoop(DeviceChoice(profile.spec, profile), settings=LoopSettings(reopen_every=0.05))
    loop.start()
    try:
        time.sleep(0.2)
        sample = loop.latest()
        assert sample is not None and not sample.connected and sample.reading is None
    finally:
        assert loop.stop() == 0


def test_the_child_side_never_imports_pybullet() -> None:
    """Everything the child process imports is free of pybullet."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    code = ("import sys, app.devices.loop, app.devices.hid, app.devices.choice; "
            "sys.exit(2 if 'pybullet' in sys.modules else 0)")
    env = {**os.environ, "PYTHONPATH": str(root)}
    assert subprocess.run([sys.executable, "-c", code], cwd=root, env=env, check=False).returncode == 0
