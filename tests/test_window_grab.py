"""The mouse's left button as the hand's grasp (and a touch screen's single touches, which glfw
sends as left-button events), and Shift moving the hand level: on the null backend, events
injected into the window, the runtime ticked in this process."""

from __future__ import annotations

import glfw
import numpy as np
import pytest
from conftest import replayed

from app.config import load_config
from app.window.backends import Event

SIZE = (480, 270)


@pytest.fixture()
def app(null_exhibit) -> object:
    """An ExhibitApp on the null backend, one frame a run."""
    return null_exhibit(SIZE, max_frames=1)


def send(app, *events: Event) -> None:
    """Inject events into the null window and let the app handle what it polls."""
    for event in events:
        app.window.inject(event)
    app.handle(app.window.poll())


def ticks(app, n: int) -> None:
    """Run n control ticks."""
    for _ in range(n):
        app.sim.runtime.tick()


def pixel_of(app, point: np.ndarray) -> tuple[float, float]:
    """Where a world point shows in the window."""
    x, y = app.camera().project(np.asarray(point)[None], SIZE)[0]
    return float(x), float(y)


def move_to(app, point: np.ndarray) -> Event:
    """A mouse move to where `point` shows."""
    x, y = pixel_of(app, point)
    return Event("move", x=x, y=y)


def body(app, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) of a named body in the latest snapshot."""
    state = app.sim.runtime.snapshot.state
    i = state.names.index(name)
    return state.obj_pos[i].copy(), state.obj_vel[i].copy()


def button(action: int, mods: int = 0) -> Event:
    """A left-button event."""
    return Event("button", button=glfw.MOUSE_BUTTON_LEFT, action=action, mods=mods)


def test_touch_grabs_the_apple_carries_and_throws_it(app) -> None:
    """A press with no move before it (a touch) on the apple as seen brings the hand to it, at its
    depth, and grasps it; moving carries the apple; releasing while moving fast throws it.  The
    creature's own hands are kept from grasping: it reaches for its favourite apple carried past
    it and, after the tug (`hands.tug_time`), takes it from the visitor's hand, which is the
    feeding's to show (test_hands), not this one's."""
    app.sim.reconfigure({"hands.grasp": False}, "test: the visitor's hand alone")
    apple, _ = body(app, "redapple")
    right = app.camera().view[0, :3]
    app.mouse.target = apple + np.array([0.1, 0.0, 0.1]) + 0.25 * right  # nearer the viewer, aside
    ticks(app, 25)
    assert app.sim.runtime.world.held is None
    app.window._cursor = pixel_of(app, apple)  # a touch: the cursor is there, no move event came
    send(app, button(glfw.PRESS))
    _, ray = app.camera().ray(pixel_of(app, apple), SIZE)
    to_apple = apple - app.mouse.target  # the hand goes just in front of the apple along the ray
    assert np.linalg.norm(np.cross(to_apple, ray)) < 0.01 and 0.06 < to_apple @ ray < 0.09
    ticks(app, 15)
    assert app.sim.runtime.world.held == "redapple"
    assert np.linalg.norm(body(app, "redapple")[0] - apple) < 0.01  # caught, not pushed away
    over = app.mouse.target.copy()
    start, _ = body(app, "redapple")
    for k in range(1, 11):  # carry it up and towards the creature's left (-y)
        send(app, move_to(app, over + np.array([0.0, -0.02 * k, 0.01 * k])))
        ticks(app, 2)
    ticks(app, 10)
    carried, _ = body(app, "redapple")
    hand, _ = body(app, "pointer")
    assert app.sim.runtime.world.held == "redapple"
    assert np.linalg.norm(carried - start) > 0.15 and np.linalg.norm(carried - hand) < 0.12
    base = over + np.array([0.0, -0.2, 0.1])
    for k in range(1, 9):  # a fast swing to +y: 2.5 cm per 20 ms tick, about 1.25 m/s
        send(app, move_to(app, base + np.array([0.0, 0.025 * k, 0.0])))
        ticks(app, 1)
    send(app, button(glfw.RELEASE))
    ticks(app, 1)
    _, velocity = body(app, "redapple")
    assert app.sim.runtime.world.held is None
    assert np.linalg.norm(velocity) > 0.5, velocity


def test_press_far_from_apples_grabs_nothing(app) -> None:
    """A press with no apple in reach grabs nothing, raises nothing, and the drag still moves the hand."""
    hand = app.mouse.target.copy()
    send(app, move_to(app, hand), button(glfw.PRESS))
    ticks(app, 20)
    assert app.sim.runtime.world.held is None
    send(app, move_to(app, hand + np.array([0.0, 0.1, 0.05])))
    assert app.mouse.target[1] > hand[1] + 0.05
    send(app, button(glfw.RELEASE))
    ticks(app, 2)
    assert app.sim.runtime.world.held is None


def test_shift_moves_the_hand_level(app) -> None:
    """With Shift held, moving the cursor up the screen moves the hand away on its level plane."""
    ticks(app, 20)
    z0 = body(app, "pointer")[0][2]
    x, y = pixel_of(app, app.mouse.target)
    send(app, Event("key", key=glfw.KEY_LEFT_SHIFT, action=glfw.PRESS))
    start = app.mouse.target.copy()
    for k in range(1, 11):  # straight up the screen
        send(app, Event("move", x=x, y=y - 4.0 * k))
        ticks(app, 2)
        assert abs(app.mouse.target[2] - z0) < 0.01
    ticks(app, 15)
    assert np.linalg.norm(app.mouse.target[:2] - start[:2]) > 0.05  # it went somewhere, level
    assert abs(body(app, "pointer")[0][2] - z0) < 0.01
    send(app, Event("key", key=glfw.KEY_LEFT_SHIFT, action=glfw.RELEASE))
    send(app, Event("move", x=x, y=y - 60.0))
    assert app.mouse.target[2] > z0 + 0.02  # without Shift, up the screen is up


def test_release_still_puts_the_apple_down(app) -> None:
    """Carried over the table and let go at rest, the apple lands and stays on the table."""
    apple, _ = body(app, "greenapple")
    over = apple + np.array([0.0, 0.0, 0.075])
    app.mouse.target = over.copy()
    ticks(app, 25)
    send(app, move_to(app, over), button(glfw.PRESS))
    ticks(app, 5)
    assert app.sim.runtime.world.held == "greenapple"
    send(app, move_to(app, over + np.array([0.0, -0.15, 0.08])))  # lift it and carry it aside
    ticks(app, 30)
    send(app, button(glfw.RELEASE))
    ticks(app, 50)
    position, velocity = body(app, "greenapple")
    config = app.sim.config
    assert app.sim.runtime.world.held is None
    assert position[1] < apple[1] - 0.1 and np.linalg.norm(velocity) < 0.05
    assert position[2] == pytest.approx(config.scene.table_top + config.scene.kinds["greenapple"].radius, abs=0.01)


def test_physics_process_grabs_and_releases() -> None:
    """The grasp messages reach the mouse driver in the physics process."""
    import time

    from app.devices.mouse import MouseDriver
    from app.host.remote import RemoteSim

    config = load_config()
    sim = RemoteSim(None, config, MouseDriver(config.pointer.start))
    try:
        apple = next(o.position for o in config.scene.objects if o.label == "redapple")
        sim.mouse.target = np.asarray(apple) + np.array([0.0, 0.0, 0.075])
        sim.grab()  # sends the target first, then the grasp; it waits for the hand to get there

        def held_becomes(name: str | None) -> bool:
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                sim.advance(0.0)
                if sim.snapshot.state.held == name:
                    return True
                time.sleep(0.02)
            return False

        assert held_becomes("redapple")
        sim.release()
        assert held_becomes(None)
    finally:
        sim.close()


def test_r_puts_the_scene_back(app) -> None:
    """R glides a knocked-away apple and one fallen off the table home (the kiosk's reset), gives
    the creature back its config, and leaves the hand to the mouse where it starts."""
    world = app.sim.runtime.world
    ticks(app, 2)
    homes = {n: body(app, n)[0] for n in ("redapple", "greenapple")}
    t_look = app.sim.config.mind.t_look
    world.physics.resetBasePositionAndOrientation(world.thing("redapple").body_id, [0.3, 0.45, -0.26], [0, 0, 0, 1])
    world.physics.resetBasePositionAndOrientation(world.thing("greenapple").body_id, [0.5, -0.4, -0.9], [0, 0, 0, 1])
    app.mouse.target = np.array([0.3, 0.2, -0.1])
    send(app, Event("key", key=glfw.KEY_R, action=glfw.PRESS))
    ticks(app, 20)
    assert app.sim.config.mind.t_look > 1e3  # the creature keeps still while the scene glides home
    ticks(app, 120)
    for name, home in homes.items():
        assert np.linalg.norm(body(app, name)[0] - home) < 0.01, name
    assert app.sim.config.mind.t_look == t_look
    assert np.allclose(app.mouse.target, app.sim.config.pointer.start)
    send(app, move_to(app, np.array([0.5, 0.0, -0.15])))  # the mouse has the hand again
    ticks(app, 25)
    assert np.linalg.norm(body(app, "pointer")[0] - app.mouse.target) < 0.03


def test_a_press_then_a_lift_before_the_next_tick_still_takes_the_apple(app) -> None:
    """On a loaded machine the press and the moves after it reach the world in one batch: the hand
    still goes to where the press was, grasps the apple there, then carries it up."""
    apple, _ = body(app, "greenapple")
    app.mouse.target = apple + np.array([0.1, -0.2, 0.1])
    ticks(app, 25)
    x, y = pixel_of(app, apple)
    send(app, Event("move", x=x, y=y), button(glfw.PRESS), *[Event("move", x=x, y=y - 10.0 * k) for k in range(1, 7)])
    ticks(app, 25)
    assert app.sim.runtime.world.held == "greenapple"
    assert body(app, "greenapple")[0][2] > apple[2] + 0.05


def test_a_flick_and_its_release_in_one_frame_still_throw_the_apple(app) -> None:
    """On a loaded machine a whole flick and the button's release reach the world in one frame: the
    apple still leaves from where the flick ended, with its speed, not dropped where it began."""
    apple, _ = body(app, "greenapple")
    app.mouse.target = apple + np.array([0.1, 0.0, 0.1])
    ticks(app, 25)
    send(app, move_to(app, apple), button(glfw.PRESS))
    ticks(app, 15)
    assert app.sim.runtime.world.held == "greenapple"
    over = apple + np.array([0.0, 0.0, 0.1])
    send(app, move_to(app, over))
    ticks(app, 40)  # lifted 10 cm, at rest
    start, _ = body(app, "greenapple")
    side = np.array([0.0, 1.0 if apple[1] < 0.0 else -1.0, 0.0])  # towards the table's middle
    send(app, *[move_to(app, over + 0.025 * k * side) for k in range(1, 5)], button(glfw.RELEASE))  # 10 cm
    for _ in range(20):
        ticks(app, 1)
        if app.sim.runtime.world.held is None:
            break
    left_at, velocity = body(app, "greenapple")
    assert app.sim.runtime.world.held is None
    assert float((left_at - start) @ side) > 0.07, left_at - start  # let go near the flick's end
    assert float(velocity @ side) > 0.5, velocity  # with the flick's speed
    ticks(app, 75)
    landed, _ = body(app, "greenapple")
    assert float((landed - start) @ side) > 0.2, landed - start  # thrown on past it


def test_a_picked_grab_and_throw_replay_bit_for_bit() -> None:
    """In a study the mouse's inputs are recorded: the jump to a picked apple, the hand passing
    through apples, the grasp and the throw's velocity replay into the same run, bit for bit."""
    from app.devices.mouse import MouseDriver
    from app.runtime import Runtime
    from app.study.recording import RecordingDriver, TickInput

    config = load_config()
    mouse = MouseDriver(config.pointer.start)
    live = Runtime(config, None, RecordingDriver(mouse))
    live.world.set_pointer_target(mouse.target)
    inputs: dict[int, TickInput] = {}
    apple = next(np.asarray(o.position) for o in config.scene.objects if o.label == "redapple")
    for k in range(1, 41):
        if k == 5:  # a press picked the apple: the hand goes just in front of it and grasps it
            mouse.target = apple + np.array([0.075, 0.0, 0.0])
            mouse.grab("redapple")
        if 10 <= k < 20:  # a swing up and to the side, let go while moving
            mouse.target = mouse.target + np.array([0.0, -0.03, 0.01])
        if k == 20:
            mouse.release()
        live.tick()
        inputs[k] = live.driver.last
    assert {action for record in inputs.values() for action, _ in record.calls} >= {"place", "solid", "grab", "release"}
    thrown = next(args["velocity"] for r in inputs.values() for a, args in r.calls if a == "release")
    assert np.linalg.norm(thrown) > 1.0  # 3 cm a 20 ms tick: a throw, not a drop
    a, b = replayed(live, inputs, 40)
    assert np.array_equal(a.obj_pos, b.obj_pos) and np.array_equal(a.link_com, b.link_com)


ARM_LEFT = ("hand_left", "lower_arm_left", "upper_arm_left")


def part_position(app, part: str) -> np.ndarray:
    """Where a body part's centre of mass is in the latest snapshot."""
    return app.sim.runtime.snapshot.state.link_com[app.sim.runtime.world.creature.part_link[part] + 1].copy()


def test_a_left_drag_on_its_hand_leads_it_and_it_feels_it_then_recovers(app) -> None:
    """A press on the creature's left hand where the window shows it picks the hand (the ray test),
    the visitor's hand goes to it and takes it; dragging leads the hand along within 8 cm of the
    visitor's, the creature's focus is the touch on that arm at least half of the drag, and after
    the button comes up the hand is back where it rested within 3 s."""
    from app.trace import bend_degrees

    runtime = app.sim.runtime
    runtime.world.remove("redapple")  # nothing it wants to reach for: what its arm does is the grip's
    runtime.reconfigure({"attention.top_down.pointer": 0.0}, "test")  # nor the visitor's hand
    app.mouse.target = np.array([0.45, 0.25, -0.05])  # the hand waits aside, over the table
    ticks(app, 40)
    rest = app.sim.runtime.snapshot.thought.motion.palms["left"].copy()
    x, y = pixel_of(app, part_position(app, "hand_left"))
    assert app.pick_at(x, y).name == "hand_left", "the window's ray meets the creature's left hand"
    send(app, Event("move", x=x, y=y), button(glfw.PRESS))
    ticks(app, 10)
    world = app.sim.runtime.world
    assert world.held == "hand_left"
    grip = app.mouse.target.copy()
    gaps, felt, led = [], 0, 0
    for k in range(1, 61):  # up and towards the visitor (+x), then across, over 2.4 s
        if k <= 30:
            at = grip + np.array([0.005, 0.0, 0.005]) * k
        else:
            at = grip + np.array([0.15, 0.0, 0.15]) + np.array([0.0, -0.005, -0.002]) * (k - 30)
        send(app, move_to(app, at))
        ticks(app, 2)
        hand = app.sim.runtime.snapshot.thought.motion.palms["left"]
        gaps.append(world.part_gap("hand_left") + world.pointer.radius)  # visitor's hand to the paw
        decision = app.sim.runtime.snapshot.thought.decision
        felt += decision.focus_kind == "touch" and decision.focus_part in ARM_LEFT
        led = max(led, float(np.linalg.norm(hand - rest)))
        assert world.held == "hand_left"
    went = float(np.linalg.norm(body(app, "pointer")[0] - grip))
    print(f"\nvisitor's hand went {went:.3f} m; led {led:.3f} m, farthest from the visitor's hand {max(gaps):.3f} m, "
          f"focus on the touch in {felt} of 60 ticks")
    assert led > 0.1, "the hand was led"
    assert max(gaps) < 0.08, "the led hand stays within 8 cm of the visitor's"
    assert felt >= 30, "the focus is the touch on that arm at least half the time"
    send(app, button(glfw.RELEASE), move_to(app, np.array([0.6, -0.3, 0.0])))  # and goes away
    ticks(app, 150)
    assert world.held is None
    back = float(np.linalg.norm(app.sim.runtime.snapshot.thought.motion.palms["left"] - rest))
    bend = bend_degrees(app.sim.runtime.snapshot, world.creature)
    print(f"3 s after letting go: {back:.3f} m from rest, upper arm bent {bend['upper_arm_left']:.1f} deg")
    assert back < 0.05 and bend["upper_arm_left"] < 5.0, "let go, it recovers"
