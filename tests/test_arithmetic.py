"""The package computes with numpy's baseline kernels wherever it runs (app/arithmetic.py), and its
tick without BLAS (whose kernels OpenBLAS picks per CPU), so a run is the same run on every x86-64
machine: in a fresh process, in this test process, and not over a choice the user made."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import ROOT, SCENARIOS

from app.arithmetic import ENV, numpy_kernels

KERNELS = "import app, numpy, json; from app.arithmetic import numpy_kernels; print(json.dumps(numpy_kernels()))"


def kernels_in_a_fresh_process(env: dict[str, str]) -> dict:
    result = subprocess.run([sys.executable, "-c", KERNELS], capture_output=True, text=True, cwd=ROOT,
                            env=env, check=True)
    return json.loads(result.stdout)


def test_a_fresh_process_and_this_one_compute_with_numpys_baseline_kernels() -> None:
    env = {k: v for k, v in os.environ.items() if k != ENV}
    assert kernels_in_a_fresh_process(env)["dispatched"] == []
    assert numpy_kernels()["dispatched"] == []  # the tests compute as the app does


def test_a_kernel_choice_made_before_the_package_loads_is_kept() -> None:
    env = {**os.environ, ENV: "X86_V4"}
    assert os.environ.get(ENV) != "X86_V4"
    fresh = kernels_in_a_fresh_process(env)
    assert "X86_V4" not in fresh["dispatched"]
    result = subprocess.run([sys.executable, "-c", "import app, os; print(os.environ['NPY_DISABLE_CPU_FEATURES'])"],
                            capture_output=True, text=True, cwd=ROOT, env=env, check=True)
    assert result.stdout.strip() == "X86_V4"


def test_a_scenario_run_here_and_by_the_command_line_is_the_same_run(tmp_path) -> None:  # noqa: ANN001
    """The same trace, bit for bit, from the test process and from `vcreature scenario` (a test
    module that loaded numpy before the package would compute with other kernels)."""
    from conftest import trace_of, vcreature

    out = tmp_path / "trace.jsonl"
    result = vcreature("scenario", str(SCENARIOS / "hand_over_apple.toml"), "--trace", str(out))
    assert result.returncode == 0, result.stderr
    here = [json.dumps(line, separators=(",", ":"), allow_nan=False) for line in trace_of("hand_over_apple")]
    assert out.read_text(encoding="utf-8").splitlines() == here


def test_a_run_does_not_depend_on_which_blas_kernels_the_cpu_gets(tmp_path) -> None:  # noqa: ANN001
    """OpenBLAS picks its kernels by the CPU (or OPENBLAS_CORETYPE), and they round small matrix
    products differently; the tick computes without BLAS (`app.rotations.dot`, the compiled IK
    step), so feeding an apple with the generic kernels (Prescott: any x86-64) is the same run,
    bit for bit, as with the ones this machine gets."""
    traces = []
    for core in (os.environ.get("OPENBLAS_CORETYPE"), "Prescott"):
        env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
        if core:
            env["OPENBLAS_CORETYPE"] = core
        out = tmp_path / f"trace-{core}.jsonl"
        result = subprocess.run([sys.executable, "-m", "app", "scenario", str(SCENARIOS / "feed_apple.toml"),
                                 "--trace", str(out)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
        assert result.returncode == 0, result.stderr
        traces.append(out.read_text(encoding="utf-8"))
    assert len(traces[0].splitlines()) == 700
    assert traces[0] == traces[1]
