"""Headless runs: a scenario played as fast as the machine allows, tick by tick."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

from app.config import Config, load_config
from app.runtime import Runtime, Snapshot
from app.scenario import Scenario, ScenarioDriver, load_scenario
from app.settings import SettingsError


def configure(scenario: Scenario, profile: str | None = None, seed: int | None = None) -> Config:
    """The config a scenario runs with: profile (CLI over file), `[set]`, then the seed."""
    config = load_config(profile or scenario.profile)
    if scenario.set:
        config = config.with_overrides(scenario.set, f"{scenario.source} [set]")
    chosen = seed if seed is not None else scenario.seed
    config = replace(config, seed=chosen) if chosen is not None else config
    check_scenario(scenario, config)
    return config


def check_scenario(scenario: Scenario, config: Config) -> None:
    """Refuse at load time what would fail mid-run: unknown kinds, bad `set` keys or values."""
    trial = config
    for i, event in enumerate(scenario.events):
        if event.set:
            trial = trial.with_overrides(event.set, f"{scenario.source} events[{i}].set")
    known = ", ".join(config.scene.kinds)
    placed = [(f"objects[{i}].label", o.label) for i, o in enumerate(scenario.objects or ())]
    spawned = [(f"events[{i}].spawn.label", e.spawn.label) for i, e in enumerate(scenario.events) if e.spawn]
    for key, label in placed + spawned:
        if label not in config.scene.kinds:
            raise SettingsError(scenario.source, key, f"unknown label {label!r}; known: {known}")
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


def play(scenario: Scenario, config: Config) -> Iterator[tuple[Runtime, Snapshot]]:
    """Yield the runtime and its snapshot at t=0 and after every control tick to the end."""
    driver = ScenarioDriver(scenario, config.pointer.start)
    runtime = Runtime(config, scenario.objects, driver)
    try:
        start = driver.target(0.0)
        runtime.world.set_pointer_target(start)
        runtime.physics.resetBasePositionAndOrientation(runtime.world.pointer.body_id, list(start), [0, 0, 0, 1])
        ticks = round(scenario.duration / config.physics.control_dt)
        for _ in range(ticks):
            yield runtime, runtime.tick()
    finally:
        runtime.close()


def run_file(path: Path, profile: str | None = None, seed: int | None = None,
             on_tick: Callable[[Runtime, Snapshot], None] | None = None) -> Scenario:
    """Load and play a scenario file, calling `on_tick` after every tick."""
    scenario = load_scenario(path)
    config = configure(scenario, profile, seed)
    for runtime, snapshot in play(scenario, config):
        if on_tick is not None:
            on_tick(runtime, snapshot)
    return scenario
