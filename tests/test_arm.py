"""The Pinocchio model against an independent closed form, conservation laws and Stokes."""

import numpy as np
import pinocchio as pin
import pytest
from arms import OFFSET, PAPER, THREE, closed_form, closed_form_curvature, write_urdf

from pipeline.arm import FreeFloatingArm
from pipeline.loop import EllipticalLoop
from pipeline.simulation import simulate_cycles
from pipeline.zeta import zeta_line, zeta_surface

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("params", [PAPER, OFFSET, THREE], ids=lambda p: p.name)
def test_model_matches_closed_form(tmp_path, params):
    arm = FreeFloatingArm(write_urdf(params, tmp_path / "arm.urdf"))
    thetas = RNG.uniform(-np.pi, np.pi, (25, params.n))
    g = arm.connection(thetas)
    j_g = arm.generalized_jacobian(thetas)
    f = arm.curvature_matrix(thetas)
    for k, theta in enumerate(thetas):
        g_ref, j_ref = closed_form(params, theta)
        f_ref = closed_form_curvature(params, theta)
        np.testing.assert_allclose(g[k], g_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(j_g[k], j_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(f[k], f_ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("params", [PAPER, OFFSET, THREE], ids=lambda p: p.name)
def test_single_configuration_path_matches_the_closed_form(tmp_path, params):
    arm = FreeFloatingArm(write_urdf(params, tmp_path / "arm.urdf"))
    for theta, theta0 in zip(RNG.uniform(-np.pi, np.pi, (10, params.n)), RNG.uniform(-np.pi, np.pi, 10)):
        g, j_g = arm.momentum_map_at(theta, theta0, jacobian=True)
        g_ref, j_ref = closed_form(params, theta)
        rot = np.array([[np.cos(theta0), -np.sin(theta0)], [np.sin(theta0), np.cos(theta0)]])
        np.testing.assert_allclose(g[2], g_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(j_g, rot @ j_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(g, arm.base_velocity_map(theta, theta0), rtol=0, atol=1e-14)
        assert arm.momentum_map_at(theta, theta0)[1] is None


def test_jacobian_rotates_with_the_base(paper_arm):
    theta = np.array([1.75, -0.15])
    _, j_ref = closed_form(PAPER, theta)
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    np.testing.assert_allclose(paper_arm.generalized_jacobian(theta, 0.7), rot @ j_ref, atol=1e-10)


def test_connection_does_not_depend_on_the_base_pose(paper_arm):
    m, d = paper_arm.model, paper_arm.data
    theta = np.array([0.4, 1.1])
    rows = [0, 1, 5]
    ref = paper_arm.connection(theta)
    for base in RNG.uniform(-3, 3, (10, 3)):
        q = paper_arm.configuration(theta, base)
        a = pin.computeCentroidalMap(m, d, q)[rows]
        g = -np.linalg.solve(a[:, :3], a[:, 3:])[2]
        np.testing.assert_allclose(g, ref, atol=1e-13)


def test_batches_keep_their_shape(paper_arm):
    thetas = RNG.uniform(-3, 3, (4, 5, 2))
    assert paper_arm.connection(thetas).shape == (4, 5, 2)
    assert paper_arm.generalized_jacobian(thetas).shape == (4, 5, 2, 2)
    assert paper_arm.curvature(thetas).shape == (4, 5)
    np.testing.assert_allclose(paper_arm.connection(thetas)[2, 3], paper_arm.connection(thetas[2, 3]))


def test_momentum_stays_zero_along_a_simulated_motion(paper_arm):
    loop = EllipticalLoop((1.75, -0.15), 0.4, 0.25, 0.2)
    sim = simulate_cycles(paper_arm, loop, cycles=2, samples_per_cycle=50)
    assert sim.max_momentum <= 1e-10
    assert sim.max_com_drift <= 1e-10  # zero linear momentum: the system CoM stays put
    assert np.max(np.abs(sim.trajectory.base_rate)) > 1e-2  # the base really moved


def test_generalized_jacobian_matches_finite_differences_of_the_motion(paper_arm):
    loop = EllipticalLoop((1.75, -0.15), 0.4, 0.25, 0.2)
    sim = simulate_cycles(paper_arm, loop, cycles=1, samples_per_cycle=4000)
    traj = sim.trajectory
    h = traj.t[1] - traj.t[0]
    fd = (traj.end_effector[2:] - traj.end_effector[:-2]) / (2 * h)
    j_g = paper_arm.generalized_jacobian(traj.theta[1:-1], traj.base[1:-1, 2])
    predicted = np.einsum("kij,kj->ki", j_g, traj.theta_rate[1:-1])
    assert np.max(np.abs(fd - predicted)) <= 1e-5 * np.max(np.abs(predicted))


def test_stokes_on_a_small_loop(paper_arm):
    loop = EllipticalLoop((0.3, 0.9), 0.02, 0.01, 0.5)
    line = zeta_line(paper_arm, loop)
    surface = zeta_surface(paper_arm, loop)
    assert abs(line) > 1e-7
    assert abs(line - surface) <= 1e-10 * max(1.0, abs(line)) and abs(line - surface) / abs(line) < 1e-8


def test_continuous_joints_give_the_same_model(tmp_path):
    params = PAPER
    params_c = type(PAPER)(**{**PAPER.__dict__, "joint_types": ["continuous", "continuous"]})
    a = FreeFloatingArm(write_urdf(params, tmp_path / "a.urdf"))
    b = FreeFloatingArm(write_urdf(params_c, tmp_path / "b.urdf"))
    theta = np.array([0.3, -1.2])
    np.testing.assert_allclose(a.connection(theta), b.connection(theta), atol=1e-14)
    np.testing.assert_allclose(a.curvature(theta), b.curvature(theta), atol=1e-12)


def test_base_pose_that_keeps_the_com_matches_the_integrated_base(paper_arm):
    """Algebra (CoM fixed) against integration (momentum equations) along one cycle of path I."""
    loop = EllipticalLoop((1.75, -0.15), 0.4, 0.25, 0.2)
    traj = simulate_cycles(paper_arm, loop, base0=(0.3, -0.2, 0.1), cycles=1, samples_per_cycle=40).trajectory
    com0 = traj.center_of_mass[0]
    base = paper_arm.base_for_center_of_mass(traj.theta, traj.base[:, 2], com0)
    np.testing.assert_allclose(base, traj.base, atol=1e-10)
    assert np.max(np.abs(traj.base[:, :2] - traj.base[0, :2])) > 1e-3  # the base did move
