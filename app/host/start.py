"""Starting the exhibit's sim: in this process (`local_sim`) or in a physics process (`start_sim`)."""

from __future__ import annotations

from pathlib import Path

from app.config import Config, load_config
from app.devices.choice import DeviceChoice
from app.devices.driver import DeviceDriver, start_device_loop
from app.devices.loop import DeviceLoop, LoopSettings
from app.devices.mouse import MouseDriver
from app.host.local import LocalSim, LocalStudySim
from app.host.remote import RemoteSim, RemoteStudySim
from app.kiosk.scene_reset import ResettableDriver
from app.runtime import Runtime
from app.study.live import LiveStudy, StudySpec


def study_config(spec: StudySpec) -> Config:
    """The config a study's runtime runs with (its protocol's profile and seed), for the window's mirror."""
    from app.study.protocol import load_protocol
    from app.study.session import setup_for

    return setup_for(load_protocol(Path(spec.protocol)), None, spec.seed).config


def local_sim(config: Config, device: DeviceLoop | None = None,
              study: StudySpec | None = None) -> LocalSim | LocalStudySim:
    """The default scene's runtime in this process, the mouse (or `device`, the mouse its fallback)
    as the player's hand; with `study`, a session logging every tick (its config the protocol's)."""
    live = LiveStudy(study) if study is not None else None
    if live is not None:
        config = live.config
    mouse = MouseDriver(config.pointer.start)
    driver = DeviceDriver(device, mouse, device.choice.spec) if device is not None else None
    hand = driver or mouse
    if live is not None:
        runtime = live.build_runtime(hand)
        runtime.world.set_pointer_target(mouse.target)
        return LocalStudySim(live, runtime, mouse, device, driver)
    runtime = Runtime(config, None, ResettableDriver(hand, mouse))
    runtime.world.set_pointer_target(mouse.target)
    return LocalSim(runtime, mouse, device, driver)


def start_sim(profile: str | None, physics: str = "process", device: DeviceChoice | None = None,
              loop_settings: LoopSettings | None = None,
              study: StudySpec | None = None) -> LocalSim | LocalStudySim | RemoteSim | RemoteStudySim:
    """The sim a window runs: 'process' (its own physics process) or 'inline'; with a `device`
    that needs one, its device loop is started first (a child of this process, at its priority);
    with `study`, the session runs with the runtime."""
    config = study_config(study) if study is not None else load_config(profile)
    loop = None
    if device is not None and device.uses_loop:
        loop = start_device_loop(device, config.pointer, settings=loop_settings)
    try:
        if physics == "inline":
            return local_sim(config, loop, study)
        mouse = MouseDriver(config.pointer.start)
        if study is not None:
            return RemoteStudySim(study, config, mouse, loop)
        return RemoteSim(profile, config, mouse, loop)
    except BaseException:
        if loop is not None:
            loop.stop()
        raise
