"""The Pinocchio model against an independent closed form, conservation laws and Stokes."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.model.planar import PlanarArm
from pipeline.model.reference import centroidal_by_pinocchio, kinematics_by_pinocchio

from arms import OFFSET, PAPER, THREE, closed_form, closed_form_curvature, planar_arms, write_urdf

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("params", [PAPER, OFFSET, THREE], ids=lambda p: p.name)
def test_model_matches_closed_form(tmp_path, params):
    arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf"))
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
    arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf"))
    for theta, theta0 in zip(RNG.uniform(-np.pi, np.pi, (10, params.n)), RNG.uniform(-np.pi, np.pi, 10)):
        g, j_g = arm.base_velocity_map_and_jacobian_at(theta, theta0)
        g_ref, j_ref = closed_form(params, theta)
        rot = np.array([[np.cos(theta0), -np.sin(theta0)], [np.sin(theta0), np.cos(theta0)]])
        np.testing.assert_allclose(g[2], g_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(j_g, rot @ j_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(g, arm.base_velocity_map(theta, theta0), rtol=0, atol=1e-14)
        # the whole map: with the base moving at G θ̇, Pinocchio's centroidal momentum is zero
        rates = RNG.normal(size=params.n)
        momentum = arm.momentum(
            theta, np.array([0.2, -0.1, theta0]), arm.base_velocity_map_and_jacobian_at(theta, theta0)[0] @ rates, rates
        )
        np.testing.assert_allclose(momentum, 0.0, atol=1e-10)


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


def test_continuous_joints_give_the_same_model(tmp_path):
    params = PAPER
    params_c = type(PAPER)(**{**PAPER.__dict__, "joint_types": ["continuous", "continuous"]})
    a = PlanarArm(write_urdf(params, tmp_path / "a.urdf"))
    b = PlanarArm(write_urdf(params_c, tmp_path / "b.urdf"))
    theta = np.array([0.3, -1.2])
    np.testing.assert_allclose(a.connection(theta), b.connection(theta), atol=1e-14)
    np.testing.assert_allclose(a.curvature(theta), b.curvature(theta), atol=1e-12)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(params=planar_arms(), seed=st.integers(0, 2**31))
def test_random_arms_match_the_closed_form(tmp_path, params, seed):
    """Any planar arm the strategy draws: Pinocchio's g, J_G and F against the barycentric closed form."""
    arm = PlanarArm(write_urdf(params, tmp_path / "random.urdf"))
    theta = np.random.default_rng(seed).uniform(-np.pi, np.pi, params.n)
    g_ref, j_ref = closed_form(params, theta)
    np.testing.assert_allclose(arm.connection(theta), g_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.generalized_jacobian(theta), j_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(arm.curvature_matrix(theta), closed_form_curvature(params, theta), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize(
    "edit",
    [{}, {"joint_axis": "0 0 -1"}, {"joint_rpy": "0 0 0.3"}, {"continuous": True}],
    ids=["plain", "minus-z", "yawed-origin", "continuous"],
)
def test_batched_kinematics_is_pinocchios_forward_kinematics(tmp_path, edit):
    params = (
        OFFSET
        if not edit.get("continuous")
        else type(OFFSET)(**{**OFFSET.__dict__, "joint_types": ["continuous", "continuous"]})
    )
    arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf", **{k: v for k, v in edit.items() if k != "continuous"}))
    thetas = RNG.uniform(-np.pi, np.pi, (20, 2))
    bases = RNG.uniform(-2, 2, (20, 3))
    kin, ref = arm.kinematics(thetas, bases), kinematics_by_pinocchio(arm, thetas, bases)
    np.testing.assert_allclose(kin.end_effector, ref.end_effector, rtol=0, atol=1e-13)
    np.testing.assert_allclose(kin.center_of_mass, ref.center_of_mass, rtol=0, atol=1e-13)
    np.testing.assert_allclose(kin.link_poses, ref.link_poses, rtol=0, atol=1e-13)


@pytest.mark.parametrize("edit", [{"joint_axis": "0 0 -1"}, {"joint_rpy": "0 0 0.3"}], ids=["minus-z", "yawed-origin"])
def test_both_closed_forms_are_pinocchios_centroidal_map_on_edited_joints(tmp_path, edit):
    """Batches and single configurations against computeCentroidalMap, with −z axes and yawed joint origins."""
    arm = PlanarArm(write_urdf(OFFSET, tmp_path / "arm.urdf", **edit))
    thetas = RNG.uniform(-np.pi, np.pi, (6, 2))
    ref = centroidal_by_pinocchio(arm, thetas)
    np.testing.assert_allclose(arm.generalized_jacobian(thetas), ref.jacobian, rtol=0, atol=1e-12)
    for k, theta in enumerate(thetas):
        g_at, j_at = arm.base_velocity_map_and_jacobian_at(theta, 0.0)
        np.testing.assert_allclose(g_at, np.vstack([ref.base_linear[k], ref.connection[k]]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(j_at, ref.jacobian[k], rtol=0, atol=1e-12)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(params=planar_arms(), seed=st.integers(0, 2**31))
def test_batched_closed_form_is_pinocchios_centroidal_map(tmp_path, params, seed):
    """The batch's closed form against Pinocchio's computeCentroidalMap and its derivatives, per configuration."""
    arm = PlanarArm(write_urdf(params, tmp_path / "random.urdf"))
    theta = np.random.default_rng(seed).uniform(-np.pi, np.pi, (7, params.n))
    ref = centroidal_by_pinocchio(arm, theta)
    np.testing.assert_allclose(arm.connection(theta), ref.connection, rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.base_velocity_map(theta)[:, :2], ref.base_linear, rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.generalized_jacobian(theta), ref.jacobian, rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.curvature_matrix(theta), ref.curvature, rtol=1e-9, atol=1e-11)
    for k, q in enumerate(theta):  # the single-configuration floats, against the same reference
        g_at, j_at = arm.base_velocity_map_and_jacobian_at(q, 0.0)
        np.testing.assert_allclose(g_at[2], ref.connection[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(g_at[:2], ref.base_linear[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(j_at, ref.jacobian[k], rtol=0, atol=1e-12)
