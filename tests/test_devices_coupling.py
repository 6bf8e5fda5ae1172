"""Virtual coupling: the force's sign, the gain cap, the workspace mapping."""

from __future__ import annotations

import numpy as np
import pytest

from app.devices.base import DeviceReading, DeviceSpec
from app.devices.coupling import Coupling, CouplingSettings, CouplingState, Workspace, device_gain

SPEC = DeviceSpec("test", True, False, True, max_force=5.0, max_stiffness=2000.0, max_damping=0.0,
                  workspace_radius=0.1)


Vec = tuple[float, float, float]


def state(position: Vec, velocity: Vec = (0.0, 0.0, 0.0)) -> CouplingState:
    return CouplingState(np.array(position, float), np.array(velocity, float), 0.0, 0.0)


def test_pointer_pushed_back_gives_a_force_against_the_penetration() -> None:
    """The device pushes 2 cm into the creature along +x; the creature holds the pointer at its
    surface, so the device is pushed back along -x (and not at all sideways)."""
    workspace = Workspace(scale=1.0, offset=(0.5, 0.0, 0.0))
    coupling = Coupling(CouplingSettings(stiffness=400.0, damping=0.0), workspace, SPEC)
    reading = DeviceReading.make((0.02, 0.0, 0.0))          # target: world x = 0.52, inside
    force = coupling.device_force(reading, state((0.50, 0.0, 0.0)))  # pointer stopped at the surface
    penetration = np.array([1.0, 0.0, 0.0])
    assert force @ penetration < 0.0
    assert force == pytest.approx(-coupling.gain * 400.0 * 0.02 * penetration)


def test_pointer_at_target_gives_no_force_and_damping_opposes_motion() -> None:
    coupling = Coupling(CouplingSettings(stiffness=400.0, damping=20.0), Workspace(), SPEC)
    at_rest = coupling.device_force(DeviceReading.make((0.01, 0.0, 0.0)), state((0.01, 0.0, 0.0)))
    assert np.allclose(at_rest, 0.0)
    moving = DeviceReading.make((0.0, 0.0, 0.0), velocity=(0.0, 0.2, 0.0))
    assert coupling.device_force(moving, state((0.0, 0.0, 0.0)))[1] < 0.0  # a held pointer drags on it


def test_gain_is_capped_by_device_stiffness_and_scale() -> None:
    """CHAI3D: gain <= k_max / (k * scale); and damping's cap where the device gives max_damping."""
    settings = CouplingSettings(stiffness=4000.0, damping=0.0, gain=1.0)
    assert device_gain(settings, Workspace(scale=2.0), SPEC) == pytest.approx(2000.0 / (4000.0 * 2.0))
    assert device_gain(CouplingSettings(stiffness=100.0, damping=0.0, gain=0.7), Workspace(), SPEC) == 0.7
    damped = DeviceSpec("d", True, False, True, max_force=5.0, max_stiffness=1e5, max_damping=2.0)
    assert device_gain(CouplingSettings(stiffness=100.0, damping=10.0), Workspace(scale=2.0), damped) == 0.1
    coupling = Coupling(CouplingSettings(stiffness=4000.0, damping=0.0), Workspace(scale=2.0), SPEC)
    pushed = DeviceReading.make((0.001, 0.0, 0.0))
    felt = np.linalg.norm(coupling.device_force(pushed, state((0.0, 0.0, 0.0))))
    assert felt / 0.001 == pytest.approx(SPEC.max_stiffness)  # stiffness felt at the handle


def test_workspace_maps_position_velocity_and_force() -> None:
    """A device frame turned 90 degrees about z: device x is world y; forces map back."""
    basis = (0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    workspace = Workspace(scale=3.0, offset=(1.0, 2.0, 3.0), basis=basis)
    assert workspace.to_world(np.array([0.1, 0.0, 0.0])) == pytest.approx([1.0, 2.3, 3.0])
    assert workspace.velocity_to_world(np.array([0.0, 0.1, 0.0])) == pytest.approx([-0.3, 0.0, 0.0])
    assert workspace.force_to_device(np.array([0.0, 1.0, 0.0])) == pytest.approx([1.0, 0.0, 0.0])


def test_settings_tables_build_from_toml_shapes() -> None:
    """The device settings build through app/settings.py: empty table = defaults, bad key named."""
    from app.devices.coupling import coupling_for_pointer
    from app.devices.loop import LoopSettings
    from app.devices.safety import SafetySettings
    from app.settings import SettingsError, build

    safety = build(SafetySettings, {"ramp_time": 1.0}, "x.toml")
    assert safety.ramp_time == 1.0 and safety.stale_after == 0.025
    assert build(Workspace, {"scale": 4.0}, "x.toml").scale == 4.0
    assert build(LoopSettings, {}, "x.toml").rate_hz == 1000.0
    with pytest.raises(SettingsError, match="safety.stale_afte"):
        build(SafetySettings, {"stale_afte": 1.0}, "x.toml", "safety")
    assert coupling_for_pointer(400.0, 1.0, 0.3).damping == pytest.approx(2.0 * (400.0 * 0.3) ** 0.5)


def test_profile_workspace_mapping_scales_moves_and_turns() -> None:
    """[workspace] keys on top of the exhibit's mapping: scale (world m per device m), offset
    (added to the exhibit's centre) and a rotation in degrees (world frame)."""
    from app.devices.driver import EXHIBIT_CENTRE, exhibit_workspace
    from app.devices.profiles import WorkspaceMapping
    from app.devices.simulated import SIMULATED_SPEC

    plain = exhibit_workspace(SIMULATED_SPEC)
    assert np.allclose(plain.to_world(np.array([0.1, 0.0, 0.0])) - EXHIBIT_CENTRE, [0.0, 0.3, 0.0])
    mapped = exhibit_workspace(SIMULATED_SPEC, mapping=WorkspaceMapping(scale=2.0, offset=(0.0, 0.0, 0.05),
                                                                       rotation=(0.0, 0.0, 90.0)))
    # device x (world +y) turned a quarter turn about world z: world -x; twice as far; 5 cm up
    assert np.allclose(mapped.to_world(np.array([0.1, 0.0, 0.0])),
                       np.asarray(EXHIBIT_CENTRE) + [-0.2, 0.0, 0.05], atol=1e-12)
    assert np.allclose(mapped.orientation_to_world(np.array([0.0, 0.0, np.sin(0.25), np.cos(0.25)])),
                       [0.0, 0.0, np.sin(0.25), np.cos(0.25)])  # a twist about z stays about z
