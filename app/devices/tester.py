"""`vcreature devices --test NAME`: one device's live readings on one updating line.

The device runs in the real device loop (its process, coupling and safety filter).  For a
force device a stand-in simulation holds the pointer just off the device's target so that the
coupling asks for a gentle force, slowly swinging left and right along the device's x axis;
it starts at zero, so the safety filter engages and ramps it in as it would in the exhibit.
Ctrl-C (or --seconds) stops the loop, which sends zero force and closes the device.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from typing import TextIO

import numpy as np

from app.devices.base import DeviceError
from app.devices.choice import choose_device
from app.devices.coupling import Coupling, CouplingSettings, Workspace
from app.devices.loop import DeviceLoop, DeviceSample

#: The test force: amplitude (N, at most this share of the device's max force) and frequency (Hz).
TEST_FORCE = 0.5
TEST_FORCE_SHARE = 0.25
TEST_HZ = 0.25
#: Line refreshes per second.
REFRESH_HZ = 20.0


def trial_force(t: float, max_force: float) -> float:
    """The test force along device x at `t` s: a slow sine starting at zero."""
    return min(TEST_FORCE, TEST_FORCE_SHARE * max_force) * math.sin(2.0 * math.pi * TEST_HZ * t)


def _interrupt(signum: int, frame: object) -> None:
    """SIGTERM as Ctrl-C: stop the test the same clean way."""
    raise KeyboardInterrupt


def describe(sample: DeviceSample | None, has_force: bool) -> str:
    """One status line for a sample."""
    if sample is None:
        return "starting..."
    if not sample.connected or sample.reading is None:
        return "not connected (plug it in; retrying)"
    r = sample.reading
    pos = " ".join(f"{v * 1e3:+7.1f}" for v in r.position)
    turn = " ".join(f"{v:+.2f}" for v in r.orientation)
    text = f"pos mm [{pos}]  quat [{turn}]  buttons {r.buttons:#04x}"
    if math.isfinite(sample.battery):
        text += f"  battery {sample.battery:.0f}%"
    if has_force:
        force = " ".join(f"{v:+.2f}" for v in sample.force)
        text += f"  force N [{force}] ({sample.reason}, ramp {sample.level:.2f})"
    return text + f"  loop {sample.stats.rate_hz:5.0f} Hz"


def run_device_test(name: str, seconds: float | None = None, out: TextIO = sys.stdout) -> int:
    """Run the device `name` until Ctrl-C (or `seconds`), printing its readings; exit code."""
    choice = choose_device(name)
    spec = choice.spec
    if not choice.uses_loop:
        raise DeviceError(f"--test {name!r}: that is the mouse; name a device (see `vcreature devices`)")
    workspace = Workspace()
    coupling = CouplingSettings()
    gain = Coupling(coupling, workspace, spec).gain
    loop = DeviceLoop(choice, workspace, coupling)
    peak = trial_force(0.25 / TEST_HZ, spec.max_force)
    force = f"up to {spec.max_force:.1f} N (test force {peak:.2f} N)" if spec.has_force else "no"
    print(f"testing {spec.name}: position {'yes' if spec.has_position else 'no'}, rotation "
          f"{'yes' if spec.has_rotation else 'no'}, force {force}; Ctrl-C stops", file=out, flush=True)
    width = 0
    previous = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, _interrupt)  # a TERM stops as cleanly as Ctrl-C
    try:
        loop.start()
        # --seconds counts from when the loop runs: its start (a new process) can take longer
        # than a short test on a busy machine, which then showed no reading at all.
        start = next_line = time.monotonic()
        while seconds is None or time.monotonic() - start < seconds:
            now = time.monotonic()
            sample = loop.latest()
            if spec.has_force and sample is not None and sample.reading is not None and gain > 0.0:
                # The pointer sits off the target so the coupling pulls it with k*offset; the device
                # feels minus that times the gain, along its x: offset = -F / (gain k), in the world.
                push = trial_force(now - start, spec.max_force)
                offset = workspace.matrix @ np.array([push / (gain * coupling.stiffness), 0.0, 0.0])
                loop.publish_state(sample.target + offset, sample.target_velocity, now - start)
            if now >= next_line:
                next_line = now + 1.0 / REFRESH_HZ
                line = describe(sample, spec.has_force)
                out.write("\r" + line.ljust(width))
                out.flush()
                width = len(line)
            time.sleep(0.001)
        out.write("\r" + describe(loop.latest(), spec.has_force).ljust(width))  # the last reading
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        code = loop.stop()
        final = loop.latest()
        sent = "zero force sent" if final is None or not final.force.any() else f"last force {final.force}"
        out.write(f"\nstopped: {sent}, device closed (loop exit code {code})\n")
        out.flush()
    return 0
