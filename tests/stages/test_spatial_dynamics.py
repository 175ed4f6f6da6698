"""A spatial arm under full dynamics: MuJoCo's free joint as an independent plant.

Never MuJoCo against itself: its mass matrix against Pinocchio's CRBA of the URDF (the free joint's
coordinates mapped), its tool against Pinocchio's frame, its base's rotation per cycle against the kinematic
engine (the fourth-order Magnus product of the connection), its momentum (by Pinocchio, from MuJoCo's states)
against conservation.
"""

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.model.spatial import SpatialArm
from pipeline.settings import SimulationSettings
from pipeline.stages.dynamics import Controller, MujocoArm, MujocoEngine
from pipeline.stages.spatial_simulation import simulate_spatial_cycles

from spatial_trees import write_random_tree
from specs import ROOT

START = (0.6, 1.59, 1.24, -1.32)
LOOP = np.array([-0.16, 0.3, -0.4, 0.26, 0.24, -0.03])
IDENTITY = np.array([0.0, 0, 0, 0, 0, 0, 1])


def _arms(tmp_path):
    yield SpatialArm(ROOT / "robots" / "bus_arm.urdf", "tool")
    yield SpatialArm(ROOT / "robots" / "ur5_on_bus.urdf", "tool0")
    for seed in (3, 8):
        info = write_random_tree(tmp_path / f"tree{seed}.urdf", seed)
        yield SpatialArm(tmp_path / f"tree{seed}.urdf", info["tool"])


def test_mujocos_mass_matrix_is_pinocchios_crba(tmp_path):
    """M(q) of the generated MJCF equals Pinocchio's CRBA at random poses and joints, with v_pin = T v_mj:
    the base origin's velocity turned into base coordinates (R0ᵀ), ω0 and the joints as they are; and the
    tool's site is Pinocchio's frame."""
    import mujoco

    rng = np.random.default_rng(5)
    for arm in _arms(tmp_path):
        plant = MujocoArm(arm)
        m, d = plant.model, plant.data
        for _ in range(4):
            quat = Rotation.random(random_state=int(rng.integers(1 << 30))).as_quat()
            base = np.concatenate([rng.normal(size=3), quat])
            theta = np.clip(rng.uniform(-1, 1, arm.n), arm.joint_limits[:, 0], arm.joint_limits[:, 1])
            plant.reset(base, theta, np.zeros(arm.n))
            mass = np.zeros((m.nv, m.nv))
            mujoco.mj_fullM(m, d, mass)
            reference = pin.crba(arm.model, arm.data, arm.configuration(theta, base))
            reference = np.triu(reference) + np.triu(reference, 1).T
            change = np.zeros((arm.model.nv, m.nv))
            change[:3, :3], change[3:6, 3:6] = Rotation.from_quat(quat).as_matrix().T, np.eye(3)
            change[arm.velocity_columns, plant.v] = 1.0
            np.testing.assert_allclose(mass, change.T @ reference @ change, rtol=0, atol=1e-10 * np.abs(mass).max())
            tool = d.site(arm.end_effector).xpos
            np.testing.assert_allclose(tool, arm.poses(theta, base).end_effectors[0], atol=1e-12)


def test_a_moving_start_has_zero_momentum_by_pinocchio(tmp_path):
    """The base velocity MuJoCo's own mass matrix gives for the joint rates (M_bb v_b = −M_bj θ̇) has zero
    linear and angular momentum by Pinocchio's centroidal momentum of the same state."""
    arm = next(_arms(tmp_path))
    plant = MujocoArm(arm)
    rng = np.random.default_rng(2)
    base = np.concatenate([[0.3, -0.2, 0.1], Rotation.random(random_state=4).as_quat()])
    theta, rate = np.array(START), rng.normal(size=arm.n)
    plant.reset(base, theta, rate)
    _, _, pose, twist = plant.state()
    np.testing.assert_allclose(pose, base, atol=1e-15)
    momentum = arm.momentum(theta, pose, twist, rate)
    assert np.abs(momentum).max() < 1e-12 * arm.total_mass


@pytest.fixture(scope="module")
def bus():
    arm = SpatialArm(ROOT / "robots" / "bus_arm.urdf", "tool")
    return arm, JointFourierFamily(START, (0, 1, 2), 1).loop(LOOP)


def test_a_loops_rotation_under_full_dynamics_is_the_kinematic_one(bus):
    """10 s cycles, RK4 at 1 ms, computed torque: the base's rotation vector over each cycle equals the kinematic
    engine's (the connection's Magnus product) to 1e-7 rad; the joints follow to 2e-6 rad; the momentum of
    MuJoCo's states stays zero by Pinocchio."""
    arm, loop = bus
    settings = SimulationSettings(cycles=1, period=10.0, samples_per_cycle=50, engine="mujoco")
    engine = MujocoEngine(arm, Controller(), 1e-3, 10.0, 50)
    run = engine(loop, IDENTITY, 1, "loop")
    kinematic = simulate_spatial_cycles(arm, loop, settings)
    assert np.linalg.norm(kinematic.rotation_per_cycle[0]) > 0.1  # a loop that turns the bus
    np.testing.assert_allclose(run.rotation_per_cycle, kinematic.rotation_per_cycle, rtol=0, atol=1e-7)
    assert run.max_joint_error < 2e-6
    assert run.trajectory.max_momentum < 1e-10
    assert run.torques is not None and run.torques.shape == (51, arm.n)


def test_pd_without_feed_forward_tracks_worse_and_turns_the_base_otherwise(bus):
    """The PD controller alone lags the loop by orders of magnitude more than computed torque, and its base
    rotation per cycle is off the kinematic one accordingly: the comparison sees the controller."""
    arm, loop = bus
    settings = SimulationSettings(cycles=1, period=10.0, samples_per_cycle=50)
    kinematic = simulate_spatial_cycles(arm, loop, settings)
    run = MujocoEngine(arm, Controller("pd"), 1e-3, 10.0, 50)(loop, IDENTITY, 1, "loop")
    assert run.max_joint_error > 1e-4
    assert np.abs(run.rotation_per_cycle - kinematic.rotation_per_cycle).max() > 1e-6
