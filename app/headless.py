"""Headless runs: a scenario played as fast as the machine allows, tick by tick.

`run_headless` is the one loop of every run without a window: `vcreature run --headless`, a
headless study session (`app.study.session.run_session`) and the kiosk's soak with simulated
visitors (`app.kiosk.headless.soak`) each hand it what one tick does and when to stop.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import replace

from app.config import Config, check_live, check_objects, load_config
from app.runtime import Driver, Runtime, Snapshot
from app.scenario import Scenario, ScenarioDriver
from app.settings import SettingsError
from app.world.scene import SpawnError


def resolve_config(profile: str | None, scenario: Scenario | None, seed: int | None) -> Config:
    """The one way a run's config is set up: the profile, a scenario's `[set]`, then the seed
    (None: the profile's); checked against the scenario (`check_scenario`)."""
    config = load_config(profile)
    if scenario is not None and scenario.set:
        config = config.with_overrides(scenario.set, f"{scenario.source} [set]")
    if seed is not None:
        config = replace(config, seed=seed)
    if scenario is not None:
        check_scenario(scenario, config)
    return config


def configure(scenario: Scenario, profile: str | None = None, seed: int | None = None) -> Config:
    """The config a scenario runs with: profile (CLI over file), `[set]`, then the seed (CLI over file)."""
    return resolve_config(profile or scenario.profile, scenario, seed if seed is not None else scenario.seed)


def check_scenario(scenario: Scenario, config: Config) -> None:
    """Refuse at load time what would fail or mean nothing mid-run: a run shorter than one tick,
    unknown kinds, taken or reserved names, objects inside the table or each other, removals of
    objects that are not there, `set` keys that cannot change while running."""
    source = scenario.source
    dt = config.physics.control_dt
    if scenario.duration < dt - 1e-12:
        raise SettingsError(source, "duration", f"{scenario.duration} s is shorter than one control tick "
                            f"({dt:g} s): nothing would run")
    trial = config
    for i, event in enumerate(scenario.events):
        if event.set:
            check_live(list(event.set), source, f"events[{i}].set")
            trial = trial.with_overrides(event.set, f"{source} events[{i}].set")
    if scenario.objects is not None:
        names = check_objects([(f"objects[{i}]", o) for i, o in enumerate(scenario.objects)], config.scene, source)
    else:
        names = check_objects([(f"scene.objects[{i}]", o) for i, o in enumerate(config.scene.objects)],
                              config.scene, config.source)
    for i, event in enumerate(scenario.events):
        key = f"events[{i}]"
        if event.spawn is not None:
            check_objects([(f"{key}.spawn", event.spawn)], config.scene, source, names, each_other=False)
        # (a grab's target is checked when it happens: the hand may also take hold of other things)
        if event.remove is not None:
            if event.remove not in names - {"pointer", "table"}:
                raise SettingsError(source, f"{key}.remove", f"no object named {event.remove!r} at t={event.t}; "
                                    f"there are: {', '.join(sorted(names - {'pointer', 'table'})) or 'none'}")
            names.discard(event.remove)

    check_impulses(scenario, config)


def check_impulses(scenario: Scenario, config: Config) -> None:
    """An impulse must name an object that exists by then: placed, or spawned earlier."""
    names: list[str] = ["pointer"]

    def add(label: str, name: str | None) -> None:
        if name is None:
            name, n = label, 2
            while name in names:
                name, n = f"{label}-{n}", n + 1
        names.append(name)

    for spec in scenario.objects if scenario.objects is not None else config.scene.objects:
        add(spec.label, spec.name)
    for i, event in enumerate(scenario.events):
        if event.spawn is not None:
            add(event.spawn.label, event.spawn.name)
        if event.impulse is not None and event.impulse.name not in names:
            raise SettingsError(scenario.source, f"events[{i}].impulse.name",
                                f"no object named {event.impulse.name!r} at t={event.t}; known: {', '.join(names)}")


def start_runtime(scenario: Scenario | None, config: Config, driver: Driver) -> Runtime:
    """The runtime with the scenario's objects (or the profile's); an object that would start inside
    the creature or another body is a SettingsError naming the file and the object."""
    objects = scenario.objects if scenario is not None else None
    try:
        return Runtime(config, objects, driver)
    except SpawnError as error:
        if objects is not None and scenario is not None:
            source, key = scenario.source, f"objects[{error.index}].position"
        else:
            source, key = config.source, "scene.floor" if error.index is None else f"scene.objects[{error.index}]"
        raise SettingsError(source, key, str(error)) from None


def scenario_runtime(scenario: Scenario, config: Config) -> Runtime:
    """The runtime a scenario starts: its objects, its inputs driving, the hand where they start it."""
    driver = ScenarioDriver(scenario, config.pointer.start)
    runtime = start_runtime(scenario, config, driver)
    runtime.world.place_pointer(driver.target(0.0))
    return runtime


def run_headless(tick: Callable[[], object], done: Callable[[], bool], pace: float | None = None) -> int:
    """Run `tick()` (one control tick and what follows it: logging, a frame) until `done()`,
    which is asked before every tick (so nothing runs after a halt or the end); with `pace`
    (wall seconds a tick) no faster than the wall clock, else as fast as the machine allows.
    Returns how many ticks ran."""
    start = time.monotonic()
    ticks = 0
    while not done():
        tick()
        ticks += 1
        if pace is not None:
            wait = start + ticks * pace - time.monotonic()
            if wait > 0:
                time.sleep(wait)
    return ticks


def for_ticks(runtime: Runtime, ticks: int) -> Callable[[], bool]:
    """`run_headless`'s `done` for `ticks` control ticks of `runtime` from now, or its halt."""
    end = runtime.clock.step + ticks * runtime.clock.control_steps
    return lambda: runtime.halted is not None or runtime.clock.step >= end


def play(scenario: Scenario, config: Config) -> Iterator[tuple[Runtime, Snapshot]]:
    """Yield the runtime and its snapshot at t=0 and after every control tick to the end."""
    runtime = scenario_runtime(scenario, config)
    try:
        ticks = round(scenario.duration / config.physics.control_dt)
        for _ in range(ticks):
            yield runtime, runtime.tick()
    finally:
        runtime.close()
