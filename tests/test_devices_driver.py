"""The device wired into the runtime: the DeviceDriver over the real device loop (a push on the
creature pushes the device back; unplug and replug switch to the mouse and back), the
step-by-step runtime against tick(), and the `vcreature devices` / `--device` command line."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest

from app.config import load_config
from app.devices.choice import DeviceChoice
from app.devices.coupling import Workspace, coupling_for_pointer
from app.devices.driver import EXHIBIT_BASIS, LOST, DeviceDriver, exhibit_workspace
from app.devices.hid import UNPLUG
from app.devices.loop import DeviceLoop, LoopSettings
from app.devices.mouse import MouseDriver
from app.devices.profiles import PROFILE_DIR, load_profile
from app.devices.safety import SafetySettings
from app.devices.simulated import SIMULATED_SPEC, HandScript
from app.entry.devices_bench import haptic_report
from app.runtime import Runtime

HAPTIC = load_profile(PROFILE_DIR / "example-haptic.toml")
#: m/s: below this the visitor's hand rests on what it pushes (it bounces at 0.1-0.3 m/s first).
RESTING_SPEED = 0.05


class Sweep:
    """A driver whose hand target moves with simulated time (so when it runs matters)."""

    def before_tick(self, t: float, world, rng) -> dict:
        """Move the target; now and then change a tuning key (a reconfigure between periods)."""
        world.set_pointer_target((0.3 + 0.1 * np.cos(3 * t), 0.2 * np.sin(2 * t), -0.15), (0.0, 0.0, 0.0))
        return {"mind.t_look": 0.05 + 0.001 * (int(t * 50) % 3)} if int(t * 50) % 7 == 0 else {}


def trace(runtime: Runtime) -> tuple:
    """The latest snapshot, exactly (the config may already hold the next period's changes)."""
    s, thought = runtime.snapshot.state, runtime.snapshot.thought
    return (s.t, s.step, s.obj_pos.tobytes(), s.link_com.tobytes(), s.ball_q.tobytes(), s.pointer_force.tobytes(),
            thought.decision.focus, thought.decision.rules)


def test_step_by_step_runtime_gives_the_same_trace_as_tick() -> None:
    """advance_steps in uneven wall-clock chunks, single steps and ticks mixed: bit for bit the
    same snapshots as tick() alone, one per control period."""
    config = load_config()
    ticks = 30
    a = Runtime(config, driver=Sweep())
    b = Runtime(config, driver=Sweep())
    expected = [trace(a) for _ in range(ticks) if a.tick()]
    got = []
    chunks = [0.00031, 0.0011, 0.00005, 0.0024, 0.019, 0.00025]
    i = 0
    while len(got) < ticks:
        if i % 11 == 5:
            b.tick()
            got.append(trace(b))
        elif i % 11 == 8:
            if b.step():
                got.append(trace(b))
        elif b.advance_steps(chunks[i % len(chunks)]):
            got.append(trace(b))
        i += 1
    assert got == expected
    a.close()
    b.close()


def paced_until(runtime: Runtime, done: Callable[[], bool], timeout: float = 60.0) -> bool:
    """Step the runtime against the wall clock, as the physics process does, until `done()`
    (checked after every advance; False after `timeout` wall seconds: generous, for a busy
    machine, where the simulation may run slower than the device loop's real time)."""
    deadline = time.monotonic() + timeout
    last = time.perf_counter()
    while time.monotonic() < deadline:
        now = time.perf_counter()
        runtime.advance_steps(now - last)
        last = now
        if done():
            return True
        time.sleep(runtime.next_step_in())
    return False


def test_push_on_the_creature_pushes_the_device_back() -> None:
    """The simulated hand pushes the handle towards the creature (device +y, world -x); the hand
    meets the chest and stops, the device's target goes on into it, and the device is pushed
    back out (device -y), opposite to the penetration and to the coupling force on the hand.
    The device loop runs in real time and the simulation as fast as this machine allows, so the
    test waits (generously) for the hand to be on the chest with the device pushed back, then
    checks that force's direction."""
    config = load_config()
    script = HandScript(centre=(0.0, -0.05, 0.0), stiffness=0.0, damping=2.0, push=(0.0, 1.0, 0.0))
    workspace = Workspace(scale=1.0, offset=(0.09, 0.0, -0.2), basis=EXHIBIT_BASIS)  # start 7 cm off the chest
    p = config.pointer
    loop = DeviceLoop(DeviceChoice(SIMULATED_SPEC, script=script), workspace,
                      coupling_for_pointer(p.stiffness, p.damping_ratio, p.mass),
                      SafetySettings(ramp_time=0.0, engage_below=100.0, engage_hold=0.0, stale_after=0.05))
    mouse = MouseDriver(p.start)
    driver = DeviceDriver(loop, mouse, SIMULATED_SPEC)
    runtime = Runtime(config, driver=driver)
    driver.attach(runtime.world, runtime.clock)
    seen: dict[str, object] = {}

    def pushed_back() -> bool:
        """The hand resting on the chest, the device's target gone on into it and a force pushing back."""
        sample, state = loop.latest(), runtime.snapshot.state
        seen.update(sample=sample, state=state)
        if sample is None or not driver.using_device:
            return False
        hand = state.obj_pos[state.names.index("pointer")]
        # Resting on it: while the hand still bounces off the chest the coupling's damping can
        # outweigh its spring for a tick, and the force on the hand points back out.
        resting = float(np.linalg.norm(state.obj_vel[state.names.index("pointer")])) < RESTING_SPEED
        touching = ("chest", "pointer") in [(c.part, c.other) for c in state.contacts]
        return touching and resting and sample.target[0] < hand[0] - 0.002 and sample.force[1] < -0.3

    loop.start()
    try:
        pushed = paced_until(runtime, pushed_back)
    finally:
        loop.stop()
        runtime.close()
    sample, state = seen["sample"], seen["state"]
    assert driver.using_device and driver.status.startswith("simulated")
    hand = state.obj_pos[state.names.index("pointer")]
    print(f"\nhand {hand}, device target {sample.target}, device force {sample.force} ({sample.reason}), "
          f"coupling on the hand {state.pointer_force}, contacts {[(c.part, c.other) for c in state.contacts]}")
    assert pushed, "the hand never rested on the chest with the device pushed back"
    assert ("chest", "pointer") in [(c.part, c.other) for c in state.contacts]  # the hand is on the chest...
    assert sample.target[0] < hand[0] - 0.002  # ...and the device's target went on into it
    assert sample.force[1] < -0.3  # the device is pushed back towards the visitor (device -y = world +x)
    world_force = workspace.matrix @ sample.force
    coupling = state.pointer_force
    assert world_force[0] > 0.0 and coupling[0] < 0.0
    assert world_force @ -coupling / (np.linalg.norm(world_force) * np.linalg.norm(coupling)) > 0.9


def test_unplug_switches_to_the_mouse_at_the_next_tick_and_replug_resumes() -> None:
    """A replayed haptic device drives the hand, is unplugged (the mouse takes over at the first
    control tick that reads the loop's "not connected", the hand held where the device left it,
    the status says so), then comes back and drives again.  Counted in control ticks, waiting
    for each condition with a generous timeout; how many wall milliseconds the switch takes
    (target < 100 ms) depends on the machine's load: devices_bench's "unplug -> mouse" figure."""
    config = load_config()
    script = tuple([haptic_report(10.0), None] * 1000 + [UNPLUG] + [haptic_report(10.0), None] * 20000)
    choice = DeviceChoice(HAPTIC.spec, HAPTIC, replay=script, replay_fail_opens=4)
    p = config.pointer
    loop = DeviceLoop(choice, exhibit_workspace(HAPTIC.spec),
                      coupling_for_pointer(p.stiffness, p.damping_ratio, p.mass),
                      settings=LoopSettings(reopen_every=0.05))
    mouse = MouseDriver(p.start)
    driver = DeviceDriver(loop, mouse, HAPTIC.spec)
    runtime = Runtime(config, driver=driver)
    driver.attach(runtime.world, runtime.clock)
    events: dict[str, int] = {}
    device_target: list[np.ndarray] = []  # the hand's target on the device's last tick before the unplug
    after: list[tuple[bool, str, bool, bool]] = []  # per tick from the unplug on: device?, status, held?

    loop.start()
    try:
        deadline = time.monotonic() + 60.0  # a busy machine runs the loop's replay slowly
        tick = 0
        while "back" not in events and time.monotonic() < deadline:
            runtime.tick()
            tick += 1
            seen = driver.sample  # what this tick's driver read from the loop
            if "used" not in events:
                if driver.using_device:
                    events["used"] = tick
            elif "unplugged" not in events:
                if seen is not None and not seen.connected:
                    events["unplugged"] = tick
                else:
                    device_target[:] = [np.array(runtime.world.pointer_target)]
            if "unplugged" in events:
                after.append((driver.using_device, driver.status,
                              bool(np.allclose(mouse.target, device_target[0])),
                              bool(np.allclose(runtime.world.pointer_target, device_target[0]))))
                if driver.using_device:
                    events["back"] = tick
            time.sleep(0.002)  # the loop's process replays the device at its own pace
    finally:
        loop.stop()
        runtime.close()
    assert {"used", "unplugged", "back"} <= set(events), events
    print(f"\nunplugged at tick {events['unplugged']}, back on the device {events['back'] - events['unplugged']} "
          f"ticks later")
    assert after[0] == (False, LOST, True, True)  # the very tick that saw the unplug: mouse, held, said
    assert all(a == (False, LOST, True, True) for a in after[:-1])  # the hand stays until the device is back
    assert after[-1][0] and after[-1][1].startswith(HAPTIC.name) and driver.switches == 2


def test_devices_command_with_no_devices(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """`vcreature devices` with nothing plugged in: says so, exit 0."""
    from app.devices import hid as hidmod
    from app.entry.cli import main

    backend = hidmod._hid()  # hidraw on Linux
    monkeypatch.setattr(backend, "enumerate", lambda *args: [])
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "no HID devices found" in out
    assert "spacenavd" in out and "forcedimension" in out  # the daemon and the force backends, each with a word


def test_devices_test_runs_the_simulated_device_and_stops_at_zero_force(capsys: pytest.CaptureFixture) -> None:
    """`vcreature devices --test simulated`: live readings with the force, zero force at the end."""
    from app.entry.cli import main

    assert main(["devices", "--test", "simulated", "--seconds", "0.6"]) == 0
    out = capsys.readouterr().out
    assert "testing simulated" in out and "pos mm" in out and "force N" in out
    assert "stopped: zero force sent" in out


def test_bad_device_name_is_one_message_and_exit_2(capsys: pytest.CaptureFixture) -> None:
    """`vcreature run --device nosuch` and `devices --test nosuch`: the choices, exit 2, no window."""
    from app.entry.cli import main

    for argv in (["run", "--device", "nosuch", "--backend", "null"], ["devices", "--test", "nosuch"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "'nosuch'" in err
        for choice in ("auto", "mouse", "simulated", "spacemouse-compact", "example-haptic"):
            assert choice in err


def test_physics_process_with_a_device_follows_it_and_keeps_its_state_fresh() -> None:
    """`vcreature run --device simulated`'s sim: the physics process, stepped against the wall
    clock, drives the hand to the device's target, publishes the hand's state every step (the
    loop sees it young), and says what drives the hand; closing stops the loop at zero force."""
    from app.devices.choice import SIMULATED_CHOICE
    from app.host.start import start_sim

    sim = start_sim(None, "process", SIMULATED_CHOICE)
    try:
        deadline = time.monotonic() + 60.0  # generous: a busy machine starts two processes slowly
        while time.monotonic() < deadline:
            sim.advance(0.0)
            if sim.input_status.startswith("simulated") and sim.snapshot.state.t > 0.5:
                break
            time.sleep(0.02)
        sample = sim.device.latest()
        target = sim.snapshot.state.pointer_target
    finally:
        sim.close()
    assert sim.input_status.startswith("simulated") and sim.snapshot.state.t > 0.5
    assert np.allclose(target, sample.target, atol=1e-3)  # the handle rests: the hand's target is the device's
    assert sample.stats.iterations > 100 and np.isfinite(sample.stats.age_p50) and sample.stats.age_p50 < 0.005
    final = sim.device.latest()
    assert final.stopped and not final.force.any()


class Link:
    """A stand-in device loop: connected while `connected`, the handle at the workspace centre."""

    def __init__(self) -> None:
        self.connected = True
        self.published = 0

    def publish_state(self, position, velocity, sim_time, paused=False) -> None:
        """Count the hand's states published."""
        self.published += 1

    def latest(self):
        """A sample of the handle at rest, or of no device."""
        from app.devices.base import DeviceReading
        from app.devices.loop import DeviceSample, LoopStats

        stats = LoopStats(1, 1000.0, 0.001, 0.001, 0.001, 0.0, 0.0, 0, 0, 0, 0, 0)
        return DeviceSample(self.connected, DeviceReading.make((0, 0, 0)) if self.connected else None,
                            np.array([0.4, 0.1, -0.1]), np.zeros(3), np.zeros(3), "ok", 1.0, stats, False)


def test_window_shows_the_device_and_the_lost_notice(monkeypatch: pytest.MonkeyPatch) -> None:
    """The status line names the device; unplugged, visitors see 'device lost: using the mouse'."""
    from app.host.local import LocalSim
    from app.window.app import ExhibitApp, Options
    from app.window.backends import WindowUnavailable, open_window

    try:
        window = open_window("null", (320, 180))
    except WindowUnavailable as exc:
        pytest.skip(str(exc))
    config = load_config()
    link = Link()
    mouse = MouseDriver(config.pointer.start)
    spacemouse = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
    runtime = Runtime(config, driver=DeviceDriver(link, mouse, spacemouse.spec))
    sim = LocalSim(runtime, mouse)
    app = ExhibitApp(sim, window, Options(max_frames=3))
    hints: list[str] = []
    statuses: list[str] = []
    build_hint, build = app.overlay.build_hint, app.overlay.build
    monkeypatch.setattr(app.overlay, "build_hint", lambda text, *a: (hints.append(text), build_hint(text, *a)))
    monkeypatch.setattr(app.overlay, "build", lambda snap, rt, status, *a, **k: (statuses.append(status.device),
                                                                                 build(snap, rt, status, *a, **k)))
    try:
        app.overlay_shown = True
        sim.step()
        app.run()
        assert statuses[-1] == "spacemouse-compact" and link.published >= 80
        assert np.allclose(runtime.world.pointer_target, (0.4, 0.1, -0.1))
        link.connected = False
        sim.step()
        app.run()
        assert statuses[-1] == LOST
        app.overlay_shown = False
        app.run()
        assert hints and hints[-1] == LOST
        assert np.allclose(mouse.target, (0.4, 0.1, -0.1))  # the mouse took the hand where the device left it
    finally:
        app.close()
        sim.close()


def test_devices_test_stops_cleanly_on_ctrl_c() -> None:
    """Ctrl-C during `vcreature devices --test simulated`: zero force, the device closed, exit 0."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-m", "app", "devices", "--test", "simulated"], cwd=root,
                            env={**os.environ, "PYTHONPATH": str(root)}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = b""
        deadline = time.monotonic() + 20
        while b"pos mm" not in seen and time.monotonic() < deadline:
            seen += os.read(proc.stdout.fileno(), 4096)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert b"stopped: zero force sent, device closed (loop exit code 0)" in seen + out
