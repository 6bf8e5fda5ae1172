"""Shared fixtures: scenario runs are cached per session, since several tests read one run; an Xvfb
server for the tests that open a real window."""

from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import Any

import pytest

import app  # noqa: F401  (first, before any test module imports numpy: the package's arithmetic, app/arithmetic.py)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"


@cache
def trace_of(name: str, seed: int | None = None) -> tuple[dict, ...]:
    """Run a shipped scenario in-process (with its own seed, or `seed`) and return its trace lines."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    config = configure(scenario, seed=seed)
    return tuple(json.loads(json.dumps(trace_line(s, r.world.creature))) for r, s in play(scenario, config))


def replayed(live: Any, inputs: dict, ticks: int) -> tuple[Any, Any]:
    """Replay a live run's recorded tick inputs in a fresh Runtime of the same config from the
    pointer's start; both runs' last world states (the live run's and the replay's), both closed."""
    from app.runtime import Runtime
    from app.study.recording import ReplayDriver

    again = Runtime(live.config, None, ReplayDriver(inputs))
    again.world.set_pointer_target(live.config.pointer.start)
    for _ in range(ticks):
        again.tick()
    states = live.snapshot.state, again.snapshot.state
    live.close()
    again.close()
    return states


def vcreature(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run the real command line."""
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=300)


@pytest.fixture(autouse=True, scope="session")
def config_home(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A config folder of the tests' own ($XDG_CONFIG_HOME, inherited by the windows the tests
    start), so no test reads or writes the user's panel layouts."""
    folder = tmp_path_factory.mktemp("config-home")
    old = os.environ.get("XDG_CONFIG_HOME")
    os.environ["XDG_CONFIG_HOME"] = str(folder)
    yield folder
    if old is None:
        os.environ.pop("XDG_CONFIG_HOME", None)
    else:
        os.environ["XDG_CONFIG_HOME"] = old


@pytest.fixture()
def null_exhibit() -> Iterator[Callable[..., object]]:
    """Makes ExhibitApps on the null (EGL) backend over a LocalSim of the default profile, the
    runtime at `.runtime`; skips where EGL has no OpenGL 3.3.  Closed after the test."""
    from app.config import load_config
    from app.host.start import local_sim
    from app.window.app import ExhibitApp, Options
    from app.window.backends import WindowUnavailable, open_window

    made: list[tuple[object, object]] = []

    def make(size: tuple[int, int] = (480, 270), max_frames: int = 1) -> object:
        try:
            window = open_window("null", size)
        except WindowUnavailable as exc:
            pytest.skip(str(exc))
        sim = local_sim(load_config())
        exhibit = ExhibitApp(sim, window, Options(max_frames=max_frames))
        exhibit.runtime = sim.runtime  # the tests look into the runtime directly
        made.append((exhibit, sim))
        return exhibit

    yield make
    for exhibit, sim in made:
        exhibit.close()
        sim.close()


XVFB_DISPLAYS_PER_WORKER = 50  # display numbers each pytest-xdist worker draws from, so no two share one


def _start_xvfb(number: int) -> subprocess.Popen | None:
    """Xvfb on display `number`, once it answers a client; None if it did not come up."""
    read_end, write_end = os.pipe()
    # -noreset: an X server resets when its last client disconnects, and a client connecting just
    # then can be refused (1 of 1,100 connections, two clients at a time; none of 1,100 with it).  The
    # check below is such a last client: a study window once found its display gone right after.
    proc = subprocess.Popen(["Xvfb", f":{number}", "-displayfd", str(write_end), "-screen", "0", "1024x640x24",
                             "-nolisten", "tcp", "-noreset"], pass_fds=(write_end,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_end)
    said = b""
    deadline = time.monotonic() + 60.0
    while not said.endswith(b"\n") and time.monotonic() < deadline:
        ready, _, _ = select.select([read_end], [], [], 1.0)
        if ready:
            chunk = os.read(read_end, 16)
            if not chunk:
                break
            said += chunk
    os.close(read_end)
    answered = said.strip() == str(number).encode() and proc.poll() is None and subprocess.run(
        ["xdotool", "getdisplaygeometry"], capture_output=True, timeout=30,
        env={**os.environ, "DISPLAY": f":{number}"}).returncode == 0
    if answered:
        return proc
    proc.kill()
    proc.wait(timeout=10)
    return None


@pytest.fixture()
def xvfb() -> Iterator[str]:
    """An Xvfb server started and stopped by the test, on a display number from this worker's own
    range (`-displayfd` alone let a worker take the number another worker's server was still giving
    up, and the display then failed to open), checked to answer before the test gets it."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb xdotool)")
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed (apt-get install xdotool)")
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    first = 100 + XVFB_DISPLAYS_PER_WORKER * (int(worker) if worker.isdigit() else 0)
    proc, number = None, first
    for number in range(first, first + XVFB_DISPLAYS_PER_WORKER):
        if Path(f"/tmp/.X{number}-lock").exists():
            continue
        proc = _start_xvfb(number)
        if proc is not None:
            break
    if proc is None:
        raise RuntimeError(f"Xvfb did not start on any display :{first}..:{number}")
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)
