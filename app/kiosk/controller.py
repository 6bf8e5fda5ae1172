"""The kiosk's per-frame brain: idle handling, resets, self-repair, counters, watchdog, operator keys.

The window loop (or the headless kiosk loop) owns the frame; each frame it calls
`controller.advance(dt)` (the runtime's catch-up, with exceptions repaired) and then
`controller.frame(inputs)`, passing input events,
and `controller.key(press, now)` for every key press (all of them: in a kiosk the window acts
on no key of its own).  `frame` returns a `FrameResult` telling the window what to show and do.
The runtime's driver is a `KioskDriver`, which wraps the visitor's driver (the mouse, a device,
or a simulated visitor) and, while idle or resetting, takes the hand over.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.config import Config, ObjectSpec, load_config
from app.kiosk.counters import Counters
from app.kiosk.guard import InstabilityGuard, Trouble
from app.kiosk.idle import IdleBehaviour, IdleMonitor, Input
from app.kiosk.kiosk_config import KioskConfig
from app.kiosk.notify import Heartbeat, NullNotifier, watchdog_interval
from app.kiosk.operator import KeyPress, MenuView, OperatorMenu, is_quit_key
from app.kiosk.reset import InitialScene, SceneReset, joint_deviation_deg, restored
from app.runtime import Driver, NoInput, Runtime
from app.settings import SettingsError, get_dotted
from app.world.scene import World

log = logging.getLogger("vcreature.kiosk")
#: More than MAX_CRASHES exceptions from the simulation within CRASH_WINDOW wall seconds end the program.
MAX_CRASHES = 5
CRASH_WINDOW = 60.0
#: A body not yet home after the settle time is given this much longer (s) before the runtime is rebuilt.
SETTLE_GRACE = 1.0


class KioskDriver:
    """The runtime's driver in a kiosk: the visitor's driver, unless the kiosk has the hand.

    Modes: 'active' (visitor only), 'idle' (visitor's driver runs, then `IdleBehaviour` parks
    the hand), 'reset' (only the `SceneReset` runs).  Config keys the kiosk changes are
    restored to the values they had before, once no mode wants them."""

    def __init__(self, inner: Driver | None = None) -> None:
        self.inner: Driver = inner or NoInput()
        self.idle: IdleBehaviour | None = None
        self.reset: SceneReset | None = None
        self._base: dict[str, Any] = {}
        self._applied: dict[str, Any] = {}

    @property
    def mode(self) -> str:
        """'reset', 'idle' or 'active'."""
        if self.reset is not None:
            return "reset"
        return "idle" if self.idle is not None else "active"

    @property
    def visitor_drives(self) -> bool:
        """Whether the hand's motion is the visitor's."""
        return self.mode == "active"

    def _base_value(self, world: World, key: str) -> Any:
        return self._base[key] if key in self._base else get_dotted(world.config, key)

    def before_tick(self, t: float, world: World, rng: np.random.Generator) -> Mapping[str, Any]:
        """Run whoever has the hand now; return config changes (the visitor's and the kiosk's)."""
        changes: dict[str, Any] = {}
        if self.reset is not None:
            self.reset.before_tick(t, world, rng)
            wanted = dict(self.reset.overrides)
        else:
            changes.update(self.inner.before_tick(t, world, rng))
            wanted = {}
            if self.idle is not None:
                self.idle.before_tick(t, world, rng)
                wanted = dict(self.idle.overrides(lambda key: self._base_value(world, key)))
        for key, value in wanted.items():
            if key not in self._base:
                self._base[key] = get_dotted(world.config, key)
            if self._applied.get(key) != value:
                changes[key] = self._applied[key] = value
        for key in [k for k in self._applied if k not in wanted]:
            changes[key] = self._base.pop(key)
            del self._applied[key]
        return changes

    def forget(self) -> None:
        """Drop all kiosk state (the runtime was rebuilt with a fresh config)."""
        self.idle, self.reset = None, None
        self._base.clear()
        self._applied.clear()


@dataclass(frozen=True)
class FrameResult:
    """What the window should do after a frame."""

    mode: str                        # 'active', 'idle' or 'reset'
    caption: str | None = None       # attract caption to show, if any
    menu: MenuView | None = None     # operator prompt or menu to draw, if any
    rebuilt: bool = False            # the runtime was replaced: draw `controller.runtime` from now on
    reset_started: bool = False
    reset_done: bool = False         # the scene is home again (the window may re-centre its mouse hand)
    quit: bool = False               # the operator chose Quit: close the window
    show_overlay: bool = False       # the operator wants the overlay shown
    profile: str | None = None       # the operator switched to this profile (already applied)
    device: str | None = None        # the operator chose this input device: the window switches to it
    trouble: Trouble | None = None   # what was repaired this frame


@dataclass
class KioskStats:
    """Running totals of this process, for the status view and the soak report."""

    frames: int = 0
    idle_resets: int = 0
    operator_resets: int = 0
    rebuilds: int = 0
    instability: list[str] = field(default_factory=list)
    failed_restores: list[str] = field(default_factory=list)
    restores: list[tuple[float, float]] = field(default_factory=list)  # (object m, joint deg) per reset


class KioskController:
    """Owns the runtime in kiosk operation; call `frame` once per frame and `key` per key press."""

    def __init__(self, config: Config, kiosk: KioskConfig, inner: Driver | None = None,
                 objects: Sequence[ObjectSpec] | None = None, counters: Counters | None = None,
                 notifier: NullNotifier | None = None, profiles: Sequence[str] = ("default",),
                 devices: Sequence[str] = ("mouse",), clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self.kiosk = kiosk
        self.objects = objects
        self.counters = counters
        self.clock = clock
        self.profiles = list(profiles)
        self.devices = list(devices)
        self.profile = self.profiles[0] if self.profiles else "default"
        self.device = self.devices[0] if self.devices else "mouse"
        self.driver = KioskDriver(inner)
        self.runtime = Runtime(config, objects, self.driver)
        self.initial = InitialScene.capture(self.runtime.snapshot.state)
        self.guard = InstabilityGuard(kiosk.stability, self.initial)
        self.monitor = IdleMonitor(kiosk.idle, 0.0)
        self.menu = OperatorMenu(kiosk.operator)
        self.heartbeat = Heartbeat(notifier or NullNotifier(), watchdog_interval(kiosk.watchdog.interval))
        self.stats = KioskStats()
        self.show_overlay = False
        self.owns_resources = False  # set by open_controller: close() then closes counters, notifier, logs
        self._last_reset = 0.0    # kiosk time the last reset ended
        self._offset = 0.0        # kiosk time = offset + runtime time, monotonic across rebuilds
        self._last_flush = clock()
        self._pending: dict[str, Any] = {}
        self._crash_rebuilt = False
        self._crashes: list[float] = []
        if counters is not None:
            counters.add("restarts")
        log.info("kiosk started: profile %s, idle reset after %.0f s", self.profile, kiosk.idle.reset_after)

    # -- time ----------------------------------------------------------------------------------
    @property
    def now(self) -> float:
        """Kiosk time: simulated seconds since start, continuing across rebuilds."""
        return self._offset + self.runtime.snapshot.state.t

    @property
    def mode(self) -> str:
        """'active', 'idle' or 'reset'."""
        return self.driver.mode

    def _count(self, name: str, amount: float = 1.0) -> None:
        if self.counters is not None and amount:
            self.counters.add(name, amount)

    # -- advancing the runtime ------------------------------------------------------------------
    def advance(self, wall_seconds: float) -> int:
        """`runtime.advance`, but an exception inside the simulation (a solver or IK failure on a
        broken state) rebuilds the runtime instead of ending the exhibit; returns ticks run."""
        try:
            return self.runtime.advance(wall_seconds)
        except Exception as error:  # noqa: BLE001 - anything the simulation throws is repaired, not shown
            self._crashed(error)
            return 0

    def advance_steps(self, wall_seconds: float) -> int:
        """`runtime.advance_steps` (physics steps against the wall clock, for a device loop),
        protected like `advance`; returns control ticks completed."""
        try:
            return self.runtime.advance_steps(wall_seconds)
        except Exception as error:  # noqa: BLE001 - as in advance
            self._crashed(error)
            return 0

    def tick(self) -> None:
        """One control tick, protected like `advance` (the headless loop's step)."""
        try:
            self.runtime.tick()
        except Exception as error:  # noqa: BLE001 - as in advance
            self._crashed(error)

    def _crashed(self, error: Exception) -> None:
        """Rebuild after an exception; one that keeps coming is re-raised, so that the process
        ends and systemd starts a fresh one (a rebuild cannot cure a broken driver)."""
        wall = self.clock()
        self._crashes = [t for t in self._crashes if wall - t < CRASH_WINDOW] + [wall]
        if len(self._crashes) > MAX_CRASHES:
            log.critical("the simulation raised %d times within %.0f s; giving up", len(self._crashes), CRASH_WINDOW)
            raise error
        self.stats.instability.append(f"{self.now:.1f}s exception: {type(error).__name__}: {error}")
        self._count("instability_resets")
        log.exception("the simulation raised %s; rebuilding", type(error).__name__)
        self._rebuild(f"exception {type(error).__name__}")
        self._crash_rebuilt = True

    # -- keys ----------------------------------------------------------------------------------
    def key(self, press: KeyPress, wall: float | None = None) -> bool:
        """Handle one key press; True when the kiosk consumed it (in a kiosk every key is consumed:
        quit keys are ignored unless chosen in the operator menu)."""
        wall = self.clock() if wall is None else wall
        action = self.menu.key(press, wall)
        if action is None and is_quit_key(press) and not self.menu.open:
            log.info("quit key %s ignored", "+".join([*sorted(press.mods), press.key]))
        if action is not None:
            self._pending[action] = True
        return True

    def _operator(self, wall: float) -> dict[str, Any]:
        """Carry out what the operator chose since the last frame."""
        done: dict[str, Any] = {}
        pending, self._pending = self._pending, {}
        if "reset" in pending:
            self.stats.operator_resets += 1
            self._count("operator_resets")
            self._start_reset("operator")
            done["reset_started"] = True
        if "profile" in pending and self.profiles:
            chosen = self.profiles[(self.profiles.index(self.profile) + 1) % len(self.profiles)]
            try:
                self.config = load_config(chosen)
            except SettingsError as error:  # a broken site profile must not stop the exhibit
                log.error("profile %s not loaded: %s", chosen, error)
            else:
                self.profile = chosen
                self._rebuild(f"operator chose profile {self.profile}")
                done["profile"], done["rebuilt"] = self.profile, True
        if "device" in pending and self.devices:
            self.device = self.devices[(self.devices.index(self.device) + 1) % len(self.devices)]
            log.info("operator chose input device %s", self.device)
            done["device"] = self.device
        if "overlay" in pending:
            self.show_overlay = not self.show_overlay
        if "quit" in pending:
            log.info("operator quit the exhibit")
            done["quit"] = True
        return done

    def device_started(self, name: str) -> None:
        """The input device the window's side could start (the one chosen, or the old one if the
        chosen one failed): remembered, and said in the operator menu."""
        if name != self.device:
            self.menu.message = f"input device {self.device} could not start; still {name}"
        else:
            self.menu.message = f"input device: {name}"
        self.device = name

    # -- repairs -------------------------------------------------------------------------------
    def _rebuild(self, why: str) -> None:
        """Replace the runtime with a fresh one of the same config and objects."""
        self._offset = self.now
        inner = self.driver.inner
        self.runtime.close()
        self.driver.forget()
        self.driver.inner = inner
        self.runtime = Runtime(self.config, self.objects, self.driver)
        self.initial = InitialScene.capture(self.runtime.snapshot.state)
        self.guard = InstabilityGuard(self.kiosk.stability, self.initial)
        self.monitor.rebase()
        self.stats.rebuilds += 1
        log.warning("runtime rebuilt: %s", why)

    def _start_reset(self, why: str) -> None:
        if self.driver.reset is not None:
            return
        self.driver.idle = None
        self.driver.reset = SceneReset(self.initial, self.kiosk.idle.blend, self.kiosk.idle.settle)
        log.info("scene reset started (%s)", why)

    def status_lines(self) -> list[str]:
        """A few lines for the operator's status view and systemd's STATUS=."""
        totals = self.counters.totals() if self.counters is not None else {}
        return [f"mode {self.mode}, idle {self.monitor.idle_for(self.now):.0f} s, profile {self.profile}, "
                f"device {self.device}",
                f"this run: {self.stats.idle_resets} idle resets, {self.stats.rebuilds} rebuilds, "
                f"{len(self.stats.instability)} instability events",
                "stored: " + ", ".join(f"{k} {int(v)}" for k, v in totals.items() if k != "uptime_s")]

    # -- the frame -----------------------------------------------------------------------------
    def frame(self, inputs: Sequence[Input] = (), wall: float | None = None) -> FrameResult:
        """One frame, after the runtime advanced: repair, idle handling, counters, watchdog."""
        wall = self.clock() if wall is None else wall
        self.stats.frames += 1
        self.menu.tick(wall)
        done = self._operator(wall)
        if self._crash_rebuilt:
            done["rebuilt"], self._crash_rebuilt = True, False
        for event in inputs:
            if event.kind == "device_lost":
                self._count("device_disconnects")
                log.warning("input device lost: %s", event.device or "?")
            elif event.kind == "device_found":
                log.info("input device found: %s", event.device or "?")
        state = self.runtime.snapshot.state
        trouble = self.guard.check(state, resetting=self.driver.reset is not None)
        if trouble is not None:
            self.stats.instability.append(f"{self.now:.1f}s {trouble.kind}: {trouble.detail}")
            self._count("objects_lost" if trouble.kind == "object-lost" else "instability_resets")
            log.warning("instability (%s): %s; %s", trouble.kind, trouble.detail,
                        "rebuilding" if trouble.action == "rebuild" else "resetting the scene")
            if trouble.action == "rebuild" or self.driver.reset is not None:
                self._rebuild(trouble.kind)
                done["rebuilt"] = True
            else:
                self._start_reset(trouble.kind)
                done["reset_started"] = True
            self.guard.forget()
            state = self.runtime.snapshot.state
        now = self.now
        activity = self.monitor.observe(now, state, inputs, self.driver.visitor_drives)
        self._count("touches", activity.touches)
        self._count("grabs", activity.grabs)
        self._count("throws", activity.throws)
        self._count("sessions", int(activity.new_session))
        idle = self.kiosk.idle
        idle_for = self.monitor.idle_for(now)
        reset = self.driver.reset
        ok, why = False, ""
        if reset is not None and reset.holding:
            ok, why = restored(state, self.initial, idle.object_tolerance, idle.joint_tolerance_deg)
        if reset is not None and reset.holding and (ok or reset.held_for(state.t) >= idle.settle + SETTLE_GRACE):
            self.stats.restores.append((self.initial.displacement(state), joint_deviation_deg(state)))
            reset.finish(self.runtime.world)
            self.driver.reset = None
            self.monitor.interacted_since_reset = False
            done["reset_done"] = True
            self._last_reset = now
            if not ok:
                self.stats.failed_restores.append(f"{now:.1f}s {why}")
                log.warning("scene reset did not restore the start-up scene (%s); rebuilding", why)
                self._rebuild("reset incomplete")
                done["rebuilt"] = True
            else:
                log.info("scene reset done")
            if idle_for >= idle.behaviour_after:
                self.driver.idle = IdleBehaviour(idle, self.initial.pointer)
        elif reset is None:
            if activity.interacted and self.driver.idle is not None:
                self.driver.idle = None
            elif self.driver.idle is None and idle_for >= idle.behaviour_after:
                self.driver.idle = IdleBehaviour(idle, self.initial.pointer)
            quiet = min(idle_for, now - self._last_reset)
            if quiet >= idle.reset_after and (self.monitor.interacted_since_reset or
                                                 self.initial.displacement(state) > idle.object_tolerance):
                self.stats.idle_resets += 1
                self._count("idle_resets")
                self._start_reset(f"idle for {idle_for:.0f} s")
                done["reset_started"] = True
        self._housekeeping(wall)
        caption = None
        if self.kiosk.attract.enabled and idle_for >= self.kiosk.attract.after:
            caption = self.kiosk.attract.caption
        return FrameResult(mode=self.mode, caption=caption, menu=self.menu.view(self.status_lines()),
                           show_overlay=self.show_overlay, trouble=trouble, **done)

    def _housekeeping(self, wall: float) -> None:
        """Watchdog ping and counters flush, at their rates."""
        if not self.heartbeat.is_ready:
            self.heartbeat.ready("running")
        self.heartbeat.beat(wall, f"{self.mode}; {self.stats.idle_resets} idle resets, {self.stats.rebuilds} rebuilds")
        if self.counters is not None and wall - self._last_flush >= self.kiosk.counters.flush_every:
            self.counters.flush()
            self._last_flush = wall

    def close(self) -> None:
        """Flush the counters, tell systemd we are stopping, release the runtime (and, when
        `open_controller` made them, the counters file, the notify socket and the log files)."""
        self.heartbeat.notifier.stopping()
        if self.counters is not None:
            self.counters.flush()
        self.runtime.close()
        log.info("kiosk stopped")
        if self.owns_resources:
            from app.kiosk.logs import close_logging

            if self.counters is not None:
                self.counters.close()
            self.heartbeat.notifier.close()
            close_logging()


def open_controller(config: Config, kiosk: KioskConfig, inner: Driver | None = None,
                    objects: Sequence[ObjectSpec] | None = None, profiles: Sequence[str] = ("default",),
                    devices: Sequence[str] = ("mouse",), echo_log: bool = False,
                    notifier: NullNotifier | None = None) -> KioskController:
    """A controller with everything a real exhibit has: rotating logs, the counters file from the
    kiosk settings, and the systemd notifier from $NOTIFY_SOCKET unless `notifier` is given
    (all closed by `close`)."""
    from app.kiosk.logs import setup_logging
    from app.kiosk.notify import notifier_from_env

    setup_logging(kiosk.log_dir, kiosk.logs.max_bytes, kiosk.logs.backups, echo=echo_log)
    counters = Counters(kiosk.counters_path, kiosk.counters.retention_days)
    controller = KioskController(config, kiosk, inner, objects, counters, notifier or notifier_from_env(), profiles,
                                 devices)
    controller.owns_resources = True
    return controller
