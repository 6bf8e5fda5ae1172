"""Recorded reports of real devices pushed through the device loop's 1 kHz tick into the running
simulation: the hand goes where the cap is pushed, axis by axis, and a twist turns a held apple.

The loop's tick (`LoopCore.step`) and its publication run on a test clock, 1 ms a tick, twenty
ticks per 20 ms control period, instead of in the loop's process against the wall clock: the
same code, deterministic on a loaded machine.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from captures import COMPACT_READS, NAVIGATOR_PERIOD, NAVIGATOR_TAP, NAVIGATOR_WIRESHARK

from app.config import load_config
from app.devices.driver import EXHIBIT_BASIS, DeviceDriver, exhibit_workspace
from app.devices.hid import HidDevice, ReplayTransport
from app.devices.loop import OUT, STATE, DeviceLink, LoopCore, SeqBlock, _publish
from app.devices.mouse import MouseDriver
from app.devices.profiles import PROFILE_DIR, WorkspaceMapping, load_profile
from app.rotations import quat_conjugate, quat_multiply, quat_to_rotvec
from app.runtime import Runtime
from app.study.recording import RecordingDriver, ReplayDriver

NAVIGATOR = load_profile(PROFILE_DIR / "spacenavigator.toml")
COMPACT = load_profile(PROFILE_DIR / "spacemouse-compact.toml")
BASIS = np.array(EXHIBIT_BASIS).reshape(3, 3)  # columns: device x, y, z in the world


class Clock:
    def __init__(self) -> None:
        self.t = 50.0

    def __call__(self) -> float:
        return self.t


def held(report: str, seconds: float, period: float) -> list[bytes | None]:
    """A real report once per report period (as the device sends it while the cap is held), the
    reads in between finding nothing (one read per 1 ms tick, plus the one after a report)."""
    return [bytes.fromhex(report), *[None] * round(period / 0.001)] * round(seconds / period)


class Exhibit:
    """The simulation with a replayed device driving the hand through the loop's tick."""

    def __init__(self, profile: object, script: list[bytes | None], record: bool = False) -> None:
        self.clock = Clock()
        self.device = HidDevice(profile, ReplayTransport(script), self.clock)
        self.workspace = exhibit_workspace(profile.spec, mapping=profile.workspace)
        self.core = LoopCore(self.device, self.workspace, buttons=profile.buttons)
        self.out, state = SeqBlock(OUT), SeqBlock(STATE)
        config = load_config()
        self.driver = DeviceDriver(DeviceLink(self.out.raw, state.raw), MouseDriver(config.pointer.start),
                                   profile.spec)
        self.recorder = RecordingDriver(self.driver) if record else None
        self.inputs: dict[int, object] = {}
        self.runtime = Runtime(config, driver=self.recorder or self.driver)
        self.driver.attach(self.runtime.world, self.runtime.clock)
        self.ticks = round(config.physics.control_dt / 0.001)

    def run(self, seconds: float) -> None:
        """Control periods: the loop's 1 ms ticks of the period, then the simulation's period."""
        for _ in range(round(seconds / (self.ticks * 0.001))):
            for _ in range(self.ticks):
                self.clock.t += 0.001
                self.core.step(self.clock.t, None)
                _publish(self.out, self.core, 0, 0, {})
            self.runtime.tick()
            if self.recorder is not None:
                self.inputs[len(self.inputs) + 1] = self.recorder.last

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        world = self.runtime.world
        position, orientation = world.physics.getBasePositionAndOrientation(world.thing(name).body_id)
        return np.array(position), np.array(orientation)


def test_pushing_the_cap_moves_the_hand_that_way() -> None:
    """After the hand has come to the device's centre, the SpaceNavigator's tap on top (HID z down
    85, y towards the user 20 counts) held 0.6 s: the hand goes down and a little towards the
    visitor (device -y, world +x); its forward push (y -80 counts, away from the user) then takes
    the hand towards the creature (device +y, world -x)."""
    period = NAVIGATOR.spacemouse.report_period
    script = [None] * 500 + held(NAVIGATOR_TAP[0], 0.6, period) + held(NAVIGATOR_TAP[2], 0.6, period)
    exhibit = Exhibit(NAVIGATOR, script)
    exhibit.run(0.5)
    start, _ = exhibit.pose("pointer")
    exhibit.run(0.6)
    down, _ = exhibit.pose("pointer")
    exhibit.run(0.6)
    forward, _ = exhibit.pose("pointer")
    exhibit.runtime.close()
    assert exhibit.driver.using_device
    assert down[2] < start[2] - 0.01                       # pushed down: the hand went down
    toward_user = BASIS @ np.array([0.0, -1.0, 0.0])       # device -y in the world (+x)
    assert (down - start) @ toward_user > 0.0005           # and a little towards the visitor
    away = BASIS @ np.array([0.0, 1.0, 0.0])
    assert (forward - down) @ away > 0.02                  # pushed away: towards the creature


def test_sideways_push_moves_the_target_along_device_x() -> None:
    """The Compact's read (x 18, z 248 counts) held 1 s: the device's target moves along the
    device's +x (the visitor's right, world +y here) and down, by what the curve gives."""
    exhibit = Exhibit(COMPACT, held(COMPACT_READS[1], 1.0, COMPACT.spacemouse.report_period))
    exhibit.run(1.0)
    reading = exhibit.core.reading
    exhibit.runtime.close()
    assert reading.position[0] > 0.0 and reading.position[2] < -0.05
    target = exhibit.workspace.to_world(reading.position) - exhibit.workspace.to_world(np.zeros(3))
    assert target[1] > 0.0 and target[2] < 0.0 and abs(target[0]) < 1e-12


def test_twist_turns_a_held_apple() -> None:
    """Button 1 (the SpaceNavigator's Wireshark report 03 01 00), pressed with the hand over the red
    apple (the profile's [workspace] offset puts the device's centre there), grasps it;
    the SpaceNavigator's rotation report from the tap capture (rx -91 counts) held for 1 s turns
    the hand, and the apple with it, about the device's -x (world -y): the apple's pose relative
    to where it started turns the same way and by the same angle as the hand."""
    profile = replace(NAVIGATOR, spacemouse=replace(NAVIGATOR.spacemouse, curve=1.0),
                      workspace=WorkspaceMapping(offset=(0.08, 0.15, -0.06)))  # over the red apple
    # The hand comes over the apple (0.5 s), then button 1 goes down and stays down.
    script = [None] * 500 + [bytes.fromhex(NAVIGATOR_WIRESHARK[1])] + [None] * 200
    script += held(NAVIGATOR_TAP[3], 1.0, NAVIGATOR_PERIOD)
    exhibit = Exhibit(profile, script)
    exhibit.run(0.7)
    world = exhibit.runtime.world
    assert world.held == "redapple"
    hand0, hand_q0 = exhibit.pose("pointer")
    apple0, apple_q0 = exhibit.pose("redapple")
    exhibit.run(1.0)
    hand1, hand_q1 = exhibit.pose("pointer")
    apple1, apple_q1 = exhibit.pose("redapple")
    held_after = world.held
    wanted = exhibit.workspace.orientation_to_world(exhibit.core.reading.orientation)
    exhibit.runtime.close()
    assert held_after == "redapple"
    hand_turn = quat_to_rotvec(quat_multiply(hand_q1, quat_conjugate(hand_q0)))
    apple_turn = quat_to_rotvec(quat_multiply(apple_q1, quat_conjugate(apple_q0)))
    axis = BASIS @ np.array([-1.0, 0.0, 0.0])  # rx < 0: a turn about device -x
    settings = profile.spacemouse
    rate = settings.turn_speed * (91 / 350 - settings.deadband) / (1 - settings.deadband)
    print(f"\nhand turned {hand_turn}, apple {apple_turn}, expected about {rate:.3f} rad about {axis}; "
          f"q0 {quat_to_rotvec(hand_q0)}, device {quat_to_rotvec(wanted)}, hand {quat_to_rotvec(hand_q1)}")
    # The device turned at `rate` for 1 s about device -x; the hand followed, its lag and the
    # apple's friction on the table under 0.1 rad.
    assert quat_to_rotvec(wanted) @ axis == pytest.approx(rate, rel=0.02)
    assert np.linalg.norm(quat_to_rotvec(quat_multiply(hand_q1, quat_conjugate(wanted)))) < 0.1
    assert hand_turn @ axis > 0.8 * rate
    assert np.allclose(apple_turn, hand_turn, atol=0.01)  # the apple turned with the hand...
    rel0, rel1 = apple0 - hand0, apple1 - hand1           # ...and swung round it
    swing = np.arctan2(np.cross(rel0, rel1) @ axis, rel0 @ rel1)
    assert swing == pytest.approx(hand_turn @ axis, abs=0.05)


def test_a_recorded_twist_replays_bit_for_bit() -> None:
    """A study records what the device did to the world (target, turn, grasp); replayed into a
    fresh runtime, the hand and the apple end exactly where they did."""
    profile = replace(NAVIGATOR, workspace=WorkspaceMapping(offset=(0.08, 0.15, -0.06)))
    script = [None] * 300 + [bytes.fromhex(NAVIGATOR_WIRESHARK[1])] + [None] * 100
    script += held(NAVIGATOR_TAP[5], 0.4, NAVIGATOR_PERIOD)  # rx 101, ry -2 counts
    exhibit = Exhibit(profile, script, record=True)
    exhibit.run(0.8)
    live = [exhibit.pose(name) for name in ("pointer", "redapple")]
    actions = {action for record in exhibit.inputs.values() for action, _ in record.calls}
    exhibit.runtime.close()
    assert {"pointer", "orientation", "grab"} <= actions
    replay = Runtime(load_config(), driver=ReplayDriver(exhibit.inputs))
    for _ in exhibit.inputs:
        replay.tick()
    world = replay.world
    again = [world.physics.getBasePositionAndOrientation(world.thing(name).body_id) for name in ("pointer", "redapple")]
    replay.close()
    for (position, orientation), (p2, q2) in zip(live, again, strict=True):
        assert position.tolist() == list(p2) and orientation.tolist() == list(q2)


def test_a_haptic_grab_takes_the_creature_by_the_hand_and_the_hand_feels_the_arm() -> None:
    """The simulated haptic handle (the whole force path: loop tick, coupling, safety filter, the
    handle's own dynamics), its centre on the back of the creature's left hand: its grab button
    takes the hand (the nearest part within pointer.grab_gap, no apple near); held still, the
    device is pulled down by the relaxed arm's weight (hands.led_relax of its 1.3 kg); lifted
    and drawn towards the visitor, it is pulled back towards where the creature's hand rests."""
    from app.devices.coupling import CouplingState, Workspace, coupling_for_pointer
    from app.devices.safety import SafetySettings
    from app.devices.simulated import SIMULATED_BUTTONS, SIMULATED_SPEC, HandScript, SimulatedDevice

    clock = Clock()
    config = load_config().with_overrides({"attention.top_down.pointer": 0.0}, "test")  # it does not reach for it
    grip = (0.14, 0.195, -0.17)  # resting on the back of the left hand (take_by_the_hand.toml)
    script = HandScript(stiffness=300.0, damping=6.0, grab_from=0.6)
    device = SimulatedDevice(script, clock=clock)
    workspace = Workspace(scale=1.0, offset=grip, basis=EXHIBIT_BASIS)
    p = config.pointer
    core = LoopCore(device, workspace, coupling_for_pointer(p.stiffness, p.damping_ratio, p.mass),
                    SafetySettings(ramp_time=0.2, engage_below=100.0, engage_hold=0.0),
                    buttons=SIMULATED_BUTTONS)
    out, state = SeqBlock(OUT), SeqBlock(STATE)
    driver = DeviceDriver(DeviceLink(out.raw, state.raw), MouseDriver(p.start), SIMULATED_SPEC)
    runtime = Runtime(config, objects=(), driver=driver)
    driver.attach(runtime.world, runtime.clock)
    steps = round(0.001 / config.physics.dt)
    world = runtime.world
    log: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, world force on the device / gain, palm)

    def run(seconds: float) -> None:
        for _ in range(round(seconds / 0.001)):
            clock.t += 0.001
            position, velocity = driver._last if driver._last is not None else (p.start, (0.0, 0.0, 0.0))
            core.step(clock.t, CouplingState(np.asarray(position), np.asarray(velocity), runtime.clock.t, clock.t))
            _publish(out, core, 0, 0, {})
            for _ in range(steps):
                runtime.step()
            log.append((clock.t - 50.0, workspace.matrix @ core.force / core.coupling.gain,
                        runtime.snapshot.thought.motion.palms["left"]))

    run(0.55)
    rest = runtime.snapshot.thought.motion.palms["left"].copy()
    assert world.held is None
    run(1.0)
    assert world.held == "hand_left", "the grab button takes the hand within reach"
    still = np.mean([f for t, f, _ in log if 1.1 <= t < 1.55], axis=0)
    device.script = replace(script, centre=(0.0, -0.06, 0.05))  # drawn towards the visitor (+x) and up
    run(1.0)
    moved = np.mean([f for t, f, _ in log if 2.2 <= t < 2.55], axis=0)
    hand = np.asarray(driver._last[0])
    led = runtime.snapshot.thought.motion.palms["left"]
    reason = core.safety.reason
    runtime.close()
    weight = config.hands.led_relax * 1.32 * 9.81
    back = (rest - hand) / np.linalg.norm(rest - hand)
    print(f"\nheld still: device force / gain {np.round(still, 2)} N (relaxed weight {weight:.1f} N); "
          f"led {np.linalg.norm(led - rest):.3f} m: {np.round(moved, 2)} N, towards the hand's rest "
          f"{moved @ back:.2f} N; gain {core.coupling.gain:.2f}, safety {reason}; physics step {config.physics.dt} s")
    assert reason == "ok"
    assert still[2] < -0.3 * weight and abs(still[2]) > 2.0 * np.linalg.norm(still[:2]), "held still: its weight"
    assert abs(still[2]) < 3.0 * weight
    assert np.linalg.norm(led - rest) > 0.03, "the hand is led"
    assert moved @ back > 0.5 * np.linalg.norm(moved) and np.linalg.norm(moved) > np.linalg.norm(still), \
        "led away, the arm pulls back towards where it rests"
