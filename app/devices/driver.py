"""The device as the runtime's Driver: the hand follows the device while it is connected, the
mouse otherwise.

`DeviceDriver` lives where the Runtime runs (the physics process, or the window's process for
tests).  Every physics step it publishes the hand's state to the device loop (through the
World's step observer, from the values the World read anyway); every control tick it reads
the loop's latest sample and sets the hand's target from it.  When the device goes away
(unplugged, reset, the loop stopped) the mouse takes over at the next control tick, the hand
staying where the device left it until the mouse moves, and the status says so; when the
device is back it drives again.  Nothing here imports pybullet: the World comes in as an
argument.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from app.devices.base import DeviceSpec
from app.devices.choice import DeviceChoice
from app.devices.coupling import Workspace, coupling_for_pointer
from app.devices.loop import DeviceLoop, DeviceSample, LoopSettings
from app.devices.profiles import WorkspaceMapping
from app.rotations import quat_to_matrix, rotvec_to_quat

if TYPE_CHECKING:
    from app.devices.mouse import MouseDriver
    from app.runtime import Clock
    from app.world.scene import World

LOST = "device lost: using the mouse"
"""The status (and the visitors' notice) while a device that was driving the hand is gone."""

#: Where the device's workspace sits in the world: its centre in front of the creature, over the
#: table, so that the hand reaches the apples, the table top and (at the far edge, 2 cm past
#: the chest's front at x = 0.01 + the hand's radius) can push the creature's chest and head.
EXHIBIT_CENTRE = (0.32, 0.0, -0.12)
#: World metres the device's workspace radius spans (the hand's reach around EXHIBIT_CENTRE).
EXHIBIT_REACH = 0.3
#: The visitor stands at +x looking at the creature (-x): device x (right) is world +y, device y
#: (away from the user) is world -x, device z (up) is world z.  Row-major; columns are the
#: device axes in the world.
EXHIBIT_BASIS = (0.0, -1.0, 0.0,
                 1.0, 0.0, 0.0,
                 0.0, 0.0, 1.0)


def start_device_loop(choice: DeviceChoice, pointer: Any, gain: float = 1.0,
                      settings: LoopSettings | None = None) -> DeviceLoop:
    """Start the device loop for `choice`, its coupling the same spring as the simulation's hand
    (`pointer`: config.pointer) and its workspace on the exhibit (with the profile's [workspace]
    mapping); DeviceError if it cannot start."""
    coupling = coupling_for_pointer(pointer.stiffness, pointer.damping_ratio, pointer.mass, gain)
    mapping = choice.profile.workspace if choice.profile is not None else None
    loop = DeviceLoop(choice, exhibit_workspace(choice.spec, mapping=mapping), coupling, settings=settings)
    loop.start()
    return loop


def exhibit_workspace(spec: DeviceSpec, centre: tuple[float, ...] = EXHIBIT_CENTRE,
                      reach: float = EXHIBIT_REACH, mapping: WorkspaceMapping | None = None) -> Workspace:
    """The device's workspace mapped onto the exhibit: its radius spans `reach` around `centre`,
    as the visitor facing the creature sees it; a profile's `mapping` scales (world m per device
    m), moves (offset added to the centre) and turns (a rotation vector in degrees, world frame)
    the device frame on top of that."""
    mapping = mapping or WorkspaceMapping()
    scale = mapping.scale if mapping.scale > 0.0 else reach / spec.workspace_radius
    turn = quat_to_matrix(rotvec_to_quat(np.radians(np.array(mapping.rotation, dtype=float))))
    basis = turn @ np.array(EXHIBIT_BASIS, dtype=float).reshape(3, 3)
    offset = np.asarray(centre, dtype=float) + np.asarray(mapping.offset, dtype=float)
    return Workspace(scale=scale, offset=tuple(float(v) for v in offset),
                     basis=tuple(float(v) for v in basis.ravel()))


class SampleSource(Protocol):
    """The simulation's side of a device loop (`DeviceLoop` or its `DeviceLink`)."""

    def publish_state(self, position: Any, velocity: Any, sim_time: float, paused: bool = False) -> None:
        """The hand's state, for the coupling."""
        ...

    def latest(self) -> DeviceSample | None:
        """The loop's latest sample."""
        ...


class DeviceDriver:
    """A runtime Driver: the device's target for the hand while it is connected, else the mouse's."""

    def __init__(self, link: SampleSource, mouse: MouseDriver, spec: DeviceSpec) -> None:
        self.link = link
        self.mouse = mouse
        self.spec = spec
        self.name = spec.name
        self.using_device = False
        self.was_connected = False   # the device drove the hand at some point
        self.switches = 0            # device -> mouse and back, counted
        self.paused = False
        self.sample: DeviceSample | None = None
        self._clock: Clock | None = None
        self._last: tuple[Any, Any] | None = None
        self._grabbed = False        # the device's grab button holds what the hand holds

    def attach(self, world: World, clock: Clock) -> None:
        """Publish the hand's state to the loop after every physics step of `world`."""
        self._clock = clock
        world.step_observer = self.observe

    def observe(self, position: tuple[float, float, float], velocity: tuple[float, float, float]) -> None:
        """The World's step observer: hand the hand's state to the device loop."""
        self._last = (position, velocity)
        self.link.publish_state(position, velocity, self._clock.t if self._clock is not None else 0.0, self.paused)

    def publish_paused(self) -> None:
        """While paused, keep publishing the hand's last state, marked paused (the loop sends no
        force and says why, rather than finding the state stale)."""
        if self._last is not None:
            self.link.publish_state(*self._last, self._clock.t if self._clock is not None else 0.0, True)

    def set_paused(self, paused: bool) -> None:
        """Whether the simulation is paused (published with every state)."""
        self.paused = paused

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Set the hand's target (and, for a 6-DOF device, its turn; the grab button grasps) from
        the device if it is connected, else from the mouse."""
        sample = self.sample = self.link.latest()
        live = sample is not None and sample.connected and sample.reading is not None and not sample.stopped
        if live:
            if not self.using_device:
                self.switches += self.was_connected
            self.using_device = self.was_connected = True
            world.set_pointer_target(sample.target, sample.target_velocity)  # type: ignore[union-attr]
            if self.spec.has_rotation:
                world.set_pointer_orientation(sample.target_orientation)  # type: ignore[union-attr]
            self._apply_grasp(world, sample.grasp)  # type: ignore[union-attr]
            world.set_pointer_solid(True)  # a device's hand feels the apples (the mouse's may pass through)
            return {}
        if self.using_device:  # lost it: the mouse takes over where the device left the hand
            self.using_device = False
            self.switches += 1
            world.set_pointer_orientation(None)
            self._apply_grasp(world, False)  # nobody holds the button any more: let go
            self.mouse.hold(world.pointer_target)
        return self.mouse.before_tick(t, world, rng)

    def _apply_grasp(self, world: World, wanted: bool) -> None:
        """While the grab button asks for it, grasp the apple or body part in reach (as soon as
        there is one: the nearest); when it no longer does, let go of what it grasped."""
        from app.devices.mouse import nearest_to_grab  # the mouse's rule for what is in reach
        from app.world.scene import GrabError

        if wanted:
            if world.held is None and (name := nearest_to_grab(world)) is not None:
                try:
                    world.grab(name)
                    self._grabbed = True
                except GrabError:  # out of reach after all: try again next tick
                    pass
        elif self._grabbed:
            self._grabbed = False
            world.release()

    @property
    def status(self) -> str:
        """What drives the hand, for the status line."""
        if self.using_device:
            sample = self.sample
            if self.spec.has_force and sample is not None and sample.reason != "ok":
                return f"{self.name} (force: {sample.reason})"
            return self.name
        if self.was_connected:
            return LOST
        return f"mouse (waiting for {self.name})"
