"""Shared fixtures: scenario runs are cached per session, since several tests read one run."""

from __future__ import annotations

import json
import subprocess
import sys
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"


@cache
def trace_of(name: str) -> tuple[dict, ...]:
    """Run a shipped scenario in-process and return its trace lines."""
    from app.headless import configure, play
    from app.scenario import load_scenario
    from app.trace import trace_line

    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    config = configure(scenario)
    return tuple(json.loads(json.dumps(trace_line(s, r.world.creature))) for r, s in play(scenario, config))


def vcreature(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run the real command line."""
    return subprocess.run([sys.executable, "-m", "app", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=300)
