"""The visitor's hand in the window: the throw by its input events' own times (the same swing of
the mouse, however the window and the physics were paced while it came in, throws the apple at
the same speed and far across the table), and an apple put down on the table rests on it (the
null window, events injected with their times, the runtime ticked here)."""

from __future__ import annotations

from collections.abc import Callable

import glfw
import numpy as np
import pytest
from conftest import replayed

from app.devices.mouse import THROW_MAX_SPEED, MouseDriver
from app.window.backends import Event

SIZE = (480, 270)
#: The swing along -y (back over the red apple and where the green one lay), a move every 10 ms:
#: 0.2 s at 0.6 m/s, then 0.1 s at 1.2 m/s, let go 5 ms after the last move.  Longer than the
#: throw's 0.1 s, so a pacing that packs the whole swing into fewer ticks would show.
SWING = [0.006 * k for k in range(1, 21)] + [0.12 + 0.012 * k for k in range(1, 11)]
EVERY_S = 0.01


@pytest.fixture()
def app(null_exhibit) -> object:
    """An ExhibitApp on the null backend."""
    return null_exhibit(SIZE, max_frames=1)


def ticks(app, n: int) -> None:
    """Run n control ticks."""
    for _ in range(n):
        app.sim.runtime.tick()


def send(app, *events: Event) -> None:
    """Inject events and let the app handle them in one poll (one frame)."""
    for event in events:
        app.window.inject(event)
    app.handle(app.window.poll())


def move_to(app, point: np.ndarray, t: float | None) -> Event:
    """A mouse move at input time `t` to where the world `point` shows."""
    x, y = app.camera().project(np.asarray(point)[None], SIZE)[0]
    return Event("move", x=float(x), y=float(y), t=t)


def button(action: int, t: float | None) -> Event:
    """The left button at input time `t`."""
    return Event("button", button=glfw.MOUSE_BUTTON_LEFT, action=action, t=t)


def pose(app, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) of a body in the latest snapshot."""
    state = app.sim.runtime.snapshot.state
    i = state.names.index(name)
    return state.obj_pos[i].copy(), state.obj_vel[i].copy()


def take_and_carry(app, timed: bool) -> float:
    """Press on the green apple where it is seen, lift it 10 cm and carry it 30 cm across the
    table, over the red apple, and hold it still; returns the input time the swing
    may start at (timed: the events carry times, else none)."""
    apple, _ = pose(app, "greenapple")
    to = apple + np.array([0.0, 0.3, 0.1])
    t = 10.0
    stamp = (lambda s: s) if timed else (lambda s: None)
    send(app, move_to(app, apple + np.array([0.1, 0.0, 0.1]), stamp(t)))
    ticks(app, 25)
    send(app, move_to(app, apple, stamp(t + 0.5)), button(glfw.PRESS, stamp(t + 0.5)))
    ticks(app, 10)
    assert app.sim.runtime.world.held == "greenapple"
    start = app.mouse.target.copy()
    for k in range(1, 21):  # carried over 0.8 s, one move a 40 ms frame
        send(app, move_to(app, start + (to - start) * k / 20, stamp(t + 0.5 + 0.04 * k)))
        ticks(app, 2)
    ticks(app, 40)  # held still for 0.8 s
    return t + 2.5


def swing(app, t0: float, pacing: str, timed: bool) -> tuple[float, np.ndarray]:
    """The swing from the hand's target at input time t0 and its release, handled and ticked as
    `pacing` says; returns the apple's speed along the table as it leaves the hand and where it
    left.  Pacings: 'steady' (a frame per move, a tick per 20 ms), 'slow window' (the whole
    swing and the release in one frame), 'physics behind' (a frame per move, no tick until the
    release), 'slow mouse' (every other move: a mouse reporting every 20 ms, in frames of two)."""
    base = app.mouse.target.copy()
    stamp: Callable[[float], float | None] = (lambda s: s) if timed else (lambda s: None)
    step = 2 if pacing == "slow mouse" else 1
    events = [move_to(app, base + np.array([0.0, -SWING[k - 1], 0.0]), stamp(t0 + EVERY_S * k))
              for k in range(step, len(SWING) + 1, step)]
    events.append(button(glfw.RELEASE, stamp(t0 + EVERY_S * len(SWING) + 0.005)))
    if pacing == "slow window":
        send(app, *events)
    elif pacing == "slow mouse":
        for k in range(0, len(events), 2):
            send(app, *events[k:k + 2])
            ticks(app, 2)
    else:
        for k, event in enumerate(events):
            send(app, event)
            if pacing == "steady" and k % 2 == 1:
                ticks(app, 1)
    for _ in range(20):
        if app.sim.runtime.world.held is None:
            break
        ticks(app, 1)
    assert app.sim.runtime.world.held is None
    at, velocity = pose(app, "greenapple")
    return float(np.hypot(velocity[0], velocity[1])), at


PACINGS = ("steady", "slow window", "physics behind", "slow mouse")


def test_the_same_swing_throws_at_the_same_speed_however_paced(null_exhibit) -> None:
    """The one swing (its last 0.1 s at 1.2 m/s) delivered four ways gives release speeds within
    20 % of each other and near the swing's 1.2 m/s, and each throw lands the apple on the table at least
    20 cm from where it was let go."""
    speeds, travels = {}, {}
    for pacing in PACINGS:
        app = null_exhibit(SIZE, max_frames=1)
        config = app.sim.config
        t0 = take_and_carry(app, timed=True)
        speeds[pacing], let_go = swing(app, t0, pacing, timed=True)
        ticks(app, 100)  # 2 s: landed and rolled to rest
        landed, velocity = pose(app, "greenapple")
        assert landed[2] == pytest.approx(config.scene.table_top + 0.04, abs=0.01), (pacing, landed)
        assert np.linalg.norm(velocity) < 0.05, (pacing, velocity)
        travels[pacing] = float(np.linalg.norm((landed - let_go)[:2]))
    low, high = min(speeds.values()), max(speeds.values())
    assert high <= 1.2 * low, speeds
    assert 0.8 <= low and high <= 1.4, speeds  # the swing's 1.2 m/s, not a drop or a fling
    assert min(travels.values()) >= 0.20, travels


def test_timed_throw_velocity_follows_the_visitor_not_the_ticks() -> None:
    """The driver's measure: 10 cm in 0.1 s of input time is 1 m/s whenever the moves are told;
    moves after a long pause count from just before they came; a still hand throws nothing; a
    wild flick is capped; a press's jump in depth is no motion."""
    mouse = MouseDriver([0.5, 0.0, -0.1])
    mouse.target = np.array([0.5, 0.0, -0.1])
    mouse.note_move(1.0)
    for k in range(1, 11):  # 1 cm every 10 ms
        mouse.target = np.array([0.5, 0.01 * k, -0.1])
        mouse.note_move(1.0 + 0.01 * k)
    v = mouse.throw_velocity_at(1.1)
    assert v is not None and np.allclose(v, [0.0, 1.0, 0.0], atol=1e-9)
    assert np.allclose(mouse.throw_velocity_at(1.6), 0.0)  # held still 0.5 s, then let go: placed
    mouse.target = np.array([0.5, 0.15, -0.1])  # after 0.5 s still, 5 cm in the next 10 ms
    mouse.note_move(1.61)
    assert np.allclose(mouse.throw_velocity_at(1.61), [0.0, 0.5, 0.0], atol=1e-9)
    mouse.target = np.array([0.5, 0.55, -0.1])  # 40 cm in 10 ms more
    mouse.note_move(1.62)
    assert np.linalg.norm(mouse.throw_velocity_at(1.62)) == pytest.approx(THROW_MAX_SPEED)
    assert MouseDriver([0.5, 0.0, -0.1]).throw_velocity_at(1.0) is None  # untimed input: the ticks say


#: Where a press lands on the apple as seen, as a share of its radius below its centre on the
#: screen: the middle, its lower edge, and just below its outline (within the pick's slack).
PRESSES = (0.0, 0.95, 1.25)
#: Where the apple lies: as the scene starts it, and at the table's far left (seen more edge-on).
PLACES = (None, (0.28, -0.3))


@pytest.mark.parametrize("place", PLACES)
def test_an_apple_put_down_rests_on_the_table(null_exhibit, place: tuple[float, float] | None) -> None:
    """Taken by a press anywhere on it, lifted 10 cm and lowered onto the table (the cursor on
    past it), the apple held reaches the table (its bottom within 3 mm of the top); let go, it
    rests there (within 3 mm, under 5 cm/s) within 0.5 s and is still there 1 s later."""
    app = null_exhibit(SIZE, max_frames=1)
    world, config = app.sim.runtime.world, app.sim.config
    top, radius = config.scene.table_top, config.scene.kinds["greenapple"].radius
    if place is not None:
        world.physics.resetBasePositionAndOrientation(world.thing("greenapple").body_id,
                                                      [*place, top + radius], [0, 0, 0, 1])
    ticks(app, 10)
    t = 10.0
    for press in PRESSES:
        apple, _ = pose(app, "greenapple")
        x, y = app.camera().project(apple[None], SIZE)[0]
        _, below = app.camera().project((apple - [0.0, 0.0, radius])[None], SIZE)[0]
        at = (float(x), float(y + press * (below - y)))
        send(app, Event("move", x=at[0] + 60, y=at[1], t=t))
        ticks(app, 20)
        send(app, Event("move", x=at[0], y=at[1], t=t + 0.4), button(glfw.PRESS, t + 0.4))
        ticks(app, 10)
        assert world.held == "greenapple", (place, press)
        for k in range(1, 11):  # up 10 cm as seen, then down past the table
            send(app, Event("move", x=at[0], y=at[1] - 6.0 * k, t=t + 0.4 + 0.04 * k))
            ticks(app, 2)
        for k in range(1, 16):
            send(app, Event("move", x=at[0], y=at[1] - 60.0 + 7.0 * k, t=t + 0.8 + 0.04 * k))
            ticks(app, 2)
        ticks(app, 25)
        held_at, _ = pose(app, "greenapple")
        assert abs(held_at[2] - radius - top) < 0.003, (place, press, held_at[2] - radius - top)
        send(app, button(glfw.RELEASE, t + 2.0))
        ticks(app, 25)  # 0.5 s
        rest, velocity = pose(app, "greenapple")
        assert world.held is None
        assert abs(rest[2] - radius - top) < 0.003 and np.linalg.norm(velocity) < 0.05, (place, press, rest, velocity)
        send(app, Event("move", x=at[0] + 60, y=at[1] - 60, t=t + 2.5))  # the hand goes away
        ticks(app, 50)
        later, _ = pose(app, "greenapple")
        assert abs(later[2] - radius - top) < 0.003, (place, press, later)
        t += 5.0


#: Run in a process of its own on the test's X server: a glfw window that does not poll while
#: one xdotool run moves the cursor over it 10 times 30 ms apart, presses and lets go; then one
#: poll.  Prints what came: the events' kinds and times, and whether they came from the server.
FROZEN_WINDOW = """
import json, subprocess, sys, time
import glfw
from app.window.backends import GlfwWindow
window = GlfwWindow((320, 240), title="times")
for _ in range(20):
    window.poll()
    time.sleep(0.05)
xid = str(glfw.get_x11_window(window.window))
chain = []
for k in range(10):
    chain += ["mousemove", "--window", xid, str(40 + 20 * k), "120", "sleep", "0.03"]
subprocess.run(["xdotool", *chain, "mousedown", "1", "sleep", "0.05", "mouseup", "1"], check=True, timeout=60)
time.sleep(0.3)
polled = time.monotonic()
events = window.poll()
print(json.dumps({"server": window.times.from_server, "polled": polled,
                  "events": [(e.kind, e.x, e.action, e.t) for e in events if e.kind in ("move", "button")]}))
window.close()
"""


def test_a_frozen_window_still_gets_the_times_of_its_events(xvfb: str) -> None:
    """A window that polls once after a whole swing and click (a slow frame) gets each move and
    button event with the X server's time of it, not the poll's: the moves keep their spacing
    (30 ms each; at least a third of their span is kept even on a loaded X server), in order,
    the release after the press, all by the poll."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    result = subprocess.run([sys.executable, "-c", FROZEN_WINDOW], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "DISPLAY": xvfb, "PYTHONPATH": str(root)}, cwd=root)
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout.strip().splitlines()[-1])
    assert seen["server"]
    moves = [t for kind, _, _, t in seen["events"] if kind == "move"]
    buttons = [(action, t) for kind, _, action, t in seen["events"] if kind == "button"]
    assert len(moves) >= 9 and moves == sorted(moves), seen
    assert moves[-1] - moves[0] >= 0.09, seen  # 0.24-0.27 s as sent; all at the poll's instant without
    assert [a for a, _ in buttons] == [glfw.PRESS, glfw.RELEASE] and buttons[1][1] > buttons[0][1], seen
    assert buttons[0][1] >= moves[-1] and buttons[1][1] <= seen["polled"] + 0.01, seen  # (the scan is in the poll)


def test_a_timed_throw_replays_bit_for_bit() -> None:
    """The throw measured from the window's event times is one number of the simulation's input:
    a study's recording holds it, and the replay (no window, no times) runs into the same state."""
    from app.config import load_config
    from app.runtime import Runtime
    from app.study.recording import RecordingDriver, TickInput

    config = load_config()
    window_side = MouseDriver(config.pointer.start)  # the window's driver: events and their times
    mouse = MouseDriver(config.pointer.start)        # the simulation's: what the messages say
    live = Runtime(config, None, RecordingDriver(mouse))
    live.world.set_pointer_target(mouse.target)
    inputs: dict[int, TickInput] = {}
    apple = next(np.asarray(o.position) for o in config.scene.objects if o.label == "greenapple")
    thrown = None
    for k in range(1, 41):
        if k == 5:  # a press picked the apple: the hand goes just in front of it and grasps it
            mouse.target = apple + np.array([0.075, 0.0, 0.0])
            mouse.grab("greenapple")
        if 10 <= k < 20:  # moves 7 ms apart on the window's clock, two a tick
            for j in range(2):
                window_side.target = mouse.target + np.array([0.0, 0.012 * (j + 1), 0.004 * (j + 1)])
                window_side.note_move(3.0 + 0.007 * (2 * k + j))
            mouse.target = window_side.target.copy()
        if k == 20:
            thrown = window_side.throw_velocity_at(3.0 + 0.007 * 40)
            mouse.release(thrown)
        live.tick()
        inputs[k] = live.driver.last
    recorded = next(args["velocity"] for r in inputs.values() for a, args in r.calls if a == "release")
    assert thrown is not None and np.allclose(recorded, thrown) and np.linalg.norm(thrown) > 1.0
    a, b = replayed(live, inputs, 40)
    assert np.array_equal(a.obj_pos, b.obj_pos) and np.array_equal(a.obj_vel, b.obj_vel)
