"""The mouse as the player's hand: a Driver that moves the pointer target once per tick.

The window feeds mouse positions and wheel notches in; the hand moves on the plane through
the hand that faces the camera (so it stays under the cursor whatever the view), or with
Shift on the horizontal plane through it, and the wheel moves it along the camera's view
direction.  The target is kept in a box around the table so that a wild flick cannot throw
the hand out of reach of the creature.

The left button grasps: `grab` and `release` are requests that `before_tick` applies where
the world is (the physics process, or this one with a LocalSim).  A press on what the visitor
sees names it: the window picks it with a ray from the camera (`World.pick`) and `aim` sets the
target just in front of the point the ray met; at its next tick the hand is put there at once
(on screen it stays under the cursor, only its depth changes; it never sweeps into the apple
and pushes it away) and grasps what was picked, and carries on from that depth.  However late
the tick (a loaded machine), the grasp comes before any move the visitor made after the press.
A press on nothing names nothing: the grab takes the nearest apple within the gap once the hand
is at its target (ARRIVED).  Either tries for up to GRAB_WINDOW_S; nothing in reach, or a grasp
the world refuses (a body part the world cannot hold), is no error.  A release lets go
with the velocity the visitor gave the hand's target over the last THROW_WINDOW_S before the
button came up (a throw when it moved, a placing when still), not the hand's velocity at that
instant: a flick slows before the button is let go.  The window measures it on its side, from
the input events' own times (`point`, `aim` and `push` take them; `throw_velocity_at` reads
them), so a slow window or physics behind real time does not change it, and hands it over with
the release as one number of the simulation's input (a recorded session replays it); input
without times (a script) falls back to the target's path over the last ticks.  The apple
leaves once the hand has carried out the moves that came before the release (at most
RELEASE_WAIT_S later): a slow frame that brings a whole flick and the release together still
throws from where the flick ended, not drops the apple where it began.  With the button up the
hand passes through the apples (it still touches the creature): moving to an apple never pushes
it out of reach.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.render.camera import Camera
from app.world.scene import GrabError, Pick, World

#: Reach box of the hand (world frame, metres): over the table, in front of the creature.
BOX_LOW = np.array([0.05, -0.6, -0.28])
BOX_HIGH = np.array([1.0, 0.6, 0.35])
#: Metres per wheel notch.
WHEEL_STEP = 0.02
#: Seconds a grab request keeps looking for an apple in reach (the hand crosses the table in about 0.3 s).
GRAB_WINDOW_S = 0.5
#: Metres from its target within which the hand counts as there (it trails a fast input by ~1 cm).
ARRIVED = 0.03
#: Seconds of the target's motion a release's throw velocity is measured over: long enough to
#: span three frames of a 30 fps window, short enough that the flick, not the carry, counts.
THROW_WINDOW_S = 0.1
#: Seconds a release waits at most for the hand to catch up with the target: a window that draws
#: slowly (a loaded machine) hands over a whole flick and the button's release in one frame, and
#: letting go at once would drop the apple where the flick began.  Twice the hand's ~0.1 s to
#: cover a flick; a hand held back (by the creature) lets go then anyway.
RELEASE_WAIT_S = 0.2
#: Fastest throw (m/s): a wild flick still lands the apple on the table's scale, not across the
#: room: let go 10-20 cm over the top at 2 m/s it comes down 30-40 cm on and rolls to the rim (the
#: top is 70 x 100 cm); a visitor's quick swing across the table is 0.5-1.5 m/s.
THROW_MAX_SPEED = 2.0
#: Seconds of timed moves kept for a throw: more than THROW_WINDOW_S, so the move before the
#: window's start is there to say where the target was then.
MOVES_KEPT_S = 1.0
#: Seconds a move is taken to have travelled over at most: a moving mouse reports at 60-1000 Hz,
#: so a longer gap between two moves means the cursor stood still, then moved just before the
#: later one (a swing after a pause starts then, not at the pause's start).
MOVE_SPAN_S = 0.05
#: Metres between the hand's surface and the point a press picked: the hand stops short of it,
#: inside the grasp gap, so it grasps without touching (and pushing away) what it came for.
APPROACH_GAP = 0.01
#: Metres a press may miss an apple's outline by and still pick it (World.pick's slack): about
#: 12 px at 1280x720 across the table, a fingertip's imprecision on a touch screen.
PICK_SLACK = 0.02


class MouseDriver:
    """Holds where the mouse wants the hand and hands it to the world every control tick."""

    def __init__(self, start: Sequence[float]) -> None:
        self.target = np.clip(np.asarray(start, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent: np.ndarray | None = None
        self.device = "mouse"
        self._grab_left: float | None = None  # seconds a pending grab still tries; None: no grab asked
        self._grab_name: str | None = None  # what a pending grab is for (picked on screen); None: nearest
        self._jump: np.ndarray | None = None  # where a pending picked grab puts the hand first
        self._release = False
        self._throw: np.ndarray | None = None  # a release's throw velocity, kept while the hand catches up
        self._release_wait = 0.0  # seconds a release has waited for the hand to reach the target
        self._jump_m = 0.0  # metres the target moved in the last tick (more than ARRIVED: moves came in a batch)
        self._button = False  # the button is down: the hand bumps into apples (World.set_pointer_solid)
        self._path: deque[tuple[float, np.ndarray]] = deque()  # (t, target) of recent ticks
        self._moves: deque[tuple[float, np.ndarray]] = deque()  # (input time s, target) of recent timed moves
        self._given: np.ndarray | None = None  # a release's velocity measured from timed input

    def hold(self, position: Sequence[float]) -> None:
        """Take over the hand where it is (after a device let go of it): no jump, no fling, and no
        grasp asked for while the device drove (a release still applies: the button is up)."""
        self.target = np.clip(np.asarray(position, dtype=float), BOX_LOW, BOX_HIGH)
        self._sent = self.target.copy()
        self._grab_left = None
        self._moves.clear()

    def point(self, camera: Camera, pixel: tuple[float, float], size: tuple[int, int],
              horizontal: bool = False, at: float | None = None) -> None:
        """Put the hand where the ray through `pixel` meets the camera-facing plane through it, or
        with `horizontal` (Shift) the level plane through it, so that it keeps its height; `at` is
        the move event's time (s, the window's input clock), None for an untimed one."""
        origin, direction = camera.ray(pixel, size)
        forward = -camera.view[2, :3].astype(float)  # the camera looks along -z of its view frame
        if horizontal:
            forward = np.array([0.0, 0.0, 1.0 if direction[2] >= 0.0 else -1.0])
        denom = float(direction @ forward)
        if denom < 1e-6:
            return
        depth = float((self.target - origin) @ forward)
        if depth <= 0.0:  # the plane is behind the viewer (Shift, with the hand above the camera)
            return
        hit = origin + direction * (depth / denom)
        self.target = np.clip(hit, BOX_LOW, BOX_HIGH)
        self.note_move(at)

    def aim(self, pick: Pick, direction: Sequence[float], hand_radius: float, at: float | None = None) -> None:
        """Send the hand along the viewer's ray (unit `direction` (3,)) to just short of the point
        `pick` met: its surface APPROACH_GAP in front of it, at the depth the visitor saw, but its
        underside no lower than the object's (`Pick.bottom`): a press low on an apple would put the
        hand into the table, which pushes it up with the apple in its grasp, and the apple set down
        again would hang from a hand resting on the table.  The press's time `at` starts the timed
        moves afresh (a jump in depth is no motion to throw with)."""
        d = np.asarray(direction, dtype=float)
        target = pick.point - d * (hand_radius + APPROACH_GAP)
        if pick.bottom is not None:
            target[2] = max(target[2], pick.bottom + hand_radius)
        self.target = np.clip(target, BOX_LOW, BOX_HIGH)
        self._moves.clear()
        self.note_move(at)

    def push(self, camera: Camera, notches: float, at: float | None = None) -> None:
        """Move the hand along the view direction: wheel up (positive) moves it away from the
        viewer; `at` is the wheel event's time."""
        forward = -camera.view[2, :3].astype(float)
        self.target = np.clip(self.target + forward * WHEEL_STEP * notches, BOX_LOW, BOX_HIGH)
        self.note_move(at)

    def note_move(self, at: float | None) -> None:
        """Keep the target as a timed move at input time `at` (never before the last one kept); None:
        an untimed move, not kept."""
        if at is None:
            return
        at = max(float(at), self._moves[-1][0]) if self._moves else float(at)
        self._moves.append((at, self.target.copy()))
        while len(self._moves) > 2 and self._moves[1][0] < at - MOVES_KEPT_S:
            self._moves.popleft()

    def _moved_to(self, t: float) -> np.ndarray:
        """Where the timed moves put the target at input time `t`: the last move before it, on
        the way to the next one over at most MOVE_SPAN_S before that one arrived."""
        moves = self._moves
        if t <= moves[0][0]:
            return moves[0][1]
        for (t0, p0), (t1, p1) in zip(list(moves)[:-1], list(moves)[1:], strict=True):
            if t < t1:
                start = max(t0, t1 - MOVE_SPAN_S)
                share = 0.0 if t <= start else (t - start) / max(t1 - start, 1e-9)
                return p0 + (p1 - p0) * share
        return moves[-1][1]

    def throw_velocity_at(self, at: float) -> np.ndarray | None:
        """Velocity (3,) m/s the timed moves gave the target over the THROW_WINDOW_S of input time
        before `at` (the release event's time), capped at THROW_MAX_SPEED; None with no timed move."""
        if not self._moves:
            return None
        velocity = (self._moved_to(at) - self._moved_to(at - THROW_WINDOW_S)) / THROW_WINDOW_S
        return capped(velocity)

    def grab(self, name: str | None = None, at: Sequence[float] | None = None) -> None:
        """Ask to grasp `name` (an apple or body part picked on screen), the hand put at `at` (3,)
        first (default: the target now, as `aim` set it), or with None the nearest apple in reach
        (the left button went down)."""
        self._grab_left = GRAB_WINDOW_S
        self._grab_name = name
        self._jump = None if name is None else np.asarray(self.target if at is None else at, dtype=float)
        self._release, self._throw, self._release_wait = False, None, 0.0  # (pressed again: it keeps holding)
        self._given = None
        self._button = True

    def release(self, velocity: Sequence[float] | None = None) -> None:
        """Ask to let go (the left button came up), with `velocity` (3,) m/s measured from timed
        input (`throw_velocity_at`), or None: the target's path over the last ticks; a grab still
        pending is dropped."""
        self._grab_left = None
        self._grab_name = None
        self._jump = None
        self._release = True
        self._given = None if velocity is None else capped(np.asarray(velocity, dtype=float))
        self._button = False

    def throw_velocity(self) -> np.ndarray:
        """Velocity (3,) m/s of the target over the last THROW_WINDOW_S of ticks, capped at
        THROW_MAX_SPEED; zeros before two ticks have passed (untimed input's throw)."""
        if len(self._path) < 2:
            return np.zeros(3)
        t1, p1 = self._path[-1]
        t0, p0 = self._path[0]
        return capped((p1 - p0) / max(t1 - t0, 1e-9))

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Send the target and how fast it moved since the last tick, then apply a pending grab or
        release; no config changes."""
        dt = world.config.physics.control_dt
        velocity = np.zeros(3) if self._sent is None else (self.target - self._sent) / dt
        self._jump_m = float(np.linalg.norm(velocity)) * dt  # how far the target moved since the last tick
        world.set_pointer_target(self.target, velocity)
        world.set_pointer_solid(self._button)
        self._sent = self.target.copy()
        self._path.append((t, self.target.copy()))
        while len(self._path) > 2 and self._path[1][0] <= t - THROW_WINDOW_S + 1e-9:
            self._path.popleft()
        if self._release:
            self._let_go(world, dt)
        if self._grab_left is not None:
            if self._jump is not None:  # where the press was, even if later moves arrived with it
                world.place_pointer(self._jump)
                self._path.clear()  # a jump in depth is no motion to throw with
                self._path.append((t, self._jump))
                self._jump = None
            if world.held is None:
                name = self._grab_name
                if name is None:
                    hand = world.hand_position()
                    name = nearest_apple(world) if float(np.linalg.norm(hand - self.target)) <= ARRIVED else None
                if name is not None:
                    try:
                        world.grab(name)
                    except GrabError:  # not in reach yet (or a grasp the world refuses): try again next tick
                        pass
            self._grab_left -= dt
            if world.held is not None or self._grab_left <= 0.0:
                self._grab_left = None
                self._grab_name = None
        return {}


    def _let_go(self, world: World, dt: float) -> None:
        """Apply a release: with the throw velocity of the motion before it (measured when the
        release came); when the release came with a batch of moves (the target jumped more than
        ARRIVED in one tick), once the hand has carried them out (within ARRIVED of the target) or
        RELEASE_WAIT_S has passed, so the apple leaves from where the flick ended."""
        if world.held is None:
            self._release, self._throw, self._release_wait, self._given = False, None, 0.0, None
            world.release(None)
            return
        if self._throw is None:
            self._throw = self._given if self._given is not None else self.throw_velocity()
            if self._jump_m <= ARRIVED:  # the hand has followed the moves (it trails by ~1 cm): let go now
                self._release_wait = RELEASE_WAIT_S
        hand = world.hand_position()
        if float(np.linalg.norm(hand - self.target)) > ARRIVED and self._release_wait < RELEASE_WAIT_S - 1e-9:
            self._release_wait += dt
            return
        world.release(self._throw)
        self._release, self._throw, self._release_wait, self._given = False, None, 0.0, None


def capped(velocity: np.ndarray) -> np.ndarray:
    """`velocity` (3,) m/s scaled down to THROW_MAX_SPEED where it is faster."""
    speed = float(np.linalg.norm(velocity))
    return velocity * (THROW_MAX_SPEED / speed) if speed > THROW_MAX_SPEED else velocity


def nearest_to_grab(world: World) -> str | None:
    """The apple or body part whose surface is nearest the hand's, within its grasp gap, or None:
    what a device's grab button takes (it has no picking ray; the hand is where it is)."""
    kinds = world.config.scene.kinds
    gaps = [(world.gap(name), name) for name in world.object_names if world.thing(name).label in kinds
            and name not in world.held_still]
    part = world.nearest_part()
    if part is not None:
        gaps.append((part[1], part[0]))
    gaps = [g for g in gaps if g[0] <= world.config.pointer.grab_gap]
    return min(gaps)[1] if gaps else None


def nearest_apple(world: World) -> str | None:
    """The name of the apple (any spawned object: not the hand, not the table) nearest the hand
    and within its grasp gap, or None."""
    kinds = world.config.scene.kinds
    gaps = [(world.gap(name), name) for name in world.object_names if world.thing(name).label in kinds]
    gaps = [g for g in gaps if g[0] <= world.config.pointer.grab_gap]
    return min(gaps)[1] if gaps else None
