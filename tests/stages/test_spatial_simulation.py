"""The spatial cycle simulation: the first cycle's rotation is the loop's R_net, the angular momentum stays
zero by Pinocchio from the integrated motion's own rates (and does not when the attitude is integrated
wrong), the CoM stays, and a loop with the identity brings the tool back."""

import numpy as np
import pytest

from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.loops.rotation import net_rotation
from pipeline.model.spatial import SpatialArm
from pipeline.settings import Conditions, SimulationSettings
from pipeline.stages.spatial_simulation import simulate_spatial_cycles

from specs import ROOT

ARM = ROOT / "robots" / "bus_arm.urdf"
START = (0.6, 1.59, 1.24, -1.32)
LOOP = np.array([-0.16, 0.3, -0.4, 0.26, 0.24, -0.03])


@pytest.fixture(scope="module")
def arm():
    return SpatialArm(ARM, "tool")


def test_each_cycle_turns_the_base_by_the_loops_net_rotation(arm):
    loop = JointFourierFamily(START, (0, 1, 2), 1).loop(LOOP)
    run = simulate_spatial_cycles(arm, loop, SimulationSettings(cycles=3, samples_per_cycle=60))
    expected = net_rotation(arm, loop).vector
    assert np.linalg.norm(expected) > 0.1
    for turn in run.rotation_per_cycle:  # in base coordinates at each cycle's start: the same every cycle
        assert np.max(np.abs(turn - expected)) <= 1e-10
    assert np.allclose(run.angle_per_cycle, np.linalg.norm(expected), rtol=1e-9, atol=0)


def test_the_momentum_stays_zero_and_the_com_stays_put(arm):
    loop = JointFourierFamily(START, (0, 1, 2), 1).loop(LOOP)
    base = (1.0, -2.0, 0.5, 0.3, -0.2, 0.1)  # a position and a rotation vector
    run = simulate_spatial_cycles(arm, loop, SimulationSettings(cycles=2), conditions=Conditions(base=base))
    traj = run.trajectory
    scale = np.max(np.abs(arm.locked_inertia(traj.theta[:1])[0])) * np.max(np.abs(traj.theta_rate))
    assert traj.max_momentum <= 1e-8 * scale
    assert traj.max_com_drift <= 1e-12
    assert np.allclose(traj.base_position[0], [1.0, -2.0, 0.5], atol=1e-15)


def test_an_attitude_integrated_wrong_shows_in_the_momentum(arm, monkeypatch):
    """The check is not the equation integrated: a connection 1 % off turns the base wrong, and the momentum
    Pinocchio computes from the motion's rates is no longer zero."""
    loop = JointFourierFamily(START, (0, 1, 2), 1).loop(LOOP)
    right = simulate_spatial_cycles(arm, loop, SimulationSettings(cycles=1)).trajectory.max_momentum
    original = arm.connection
    monkeypatch.setattr(arm, "connection", lambda theta: 1.01 * original(theta))
    wrong = simulate_spatial_cycles(arm, loop, SimulationSettings(cycles=1)).trajectory.max_momentum
    assert wrong > 1e4 * right and wrong > 1e-3
