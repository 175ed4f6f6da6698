"""The spatial model against derivations that do not use it: textbook momentum sums written without
Pinocchio (tests/spatial_trees.py), Pinocchio's own one-configuration path, finite differences, a small
loop's holonomy, and the twin rotor's closed form."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.loops.rotation import net_rotation
from pipeline.model.load import load_arm
from pipeline.model.planar import PlanarArm
from pipeline.model.reference import spatial_by_pinocchio
from pipeline.model.spatial import SpatialArm

from spatial_trees import TreeModel, write_random_tree
from specs import ROOT

PUBLISHED = ROOT / "robots" / "ur5_on_bus.urdf"
BUS_ARM = ROOT / "robots" / "bus_arm.urdf"


@pytest.fixture(scope="module", params=[11, 12, 13])
def random_tree(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("tree") / "tree.urdf"
    wrote = write_random_tree(path, request.param)
    return path, wrote


def _configurations(arm, count, seed=0):
    lo = np.where(np.isfinite(arm.joint_limits[:, 0]), arm.joint_limits[:, 0], -3.0)
    hi = np.where(np.isfinite(arm.joint_limits[:, 1]), arm.joint_limits[:, 1], 3.0)
    return np.random.default_rng(seed).uniform(0.9 * lo, 0.9 * hi, (count, arm.n))


def test_the_connection_is_the_textbook_momentum_sums_on_random_trees(random_tree):
    path, wrote = random_tree
    arm = SpatialArm(path, wrote["tool"])
    model = TreeModel(path)
    assert list(arm.joint_names) == model.moving
    theta = _configurations(arm, 4)
    got = arm.connection(theta)
    for k in range(len(theta)):
        expected = model.connection(theta[k])
        assert np.max(np.abs(got[k] - expected)) <= 1e-10 * max(1.0, np.max(np.abs(expected)))


def test_the_generalized_jacobian_is_the_textbook_tool_velocity(random_tree):
    path, wrote = random_tree
    arm = SpatialArm(path, wrote["tool"])
    model = TreeModel(path)
    theta = _configurations(arm, 3, seed=1)
    got = arm.generalized_jacobian(theta)
    for k in range(len(theta)):
        expected = model.jacobian(theta[k], "tool")
        assert np.max(np.abs(got[k] - expected)) <= 1e-10 * max(1.0, np.max(np.abs(expected)))


@pytest.mark.parametrize("urdf, tool, locked", [(PUBLISHED, "tool0", {}), (BUS_ARM, "tool", {"wrist_roll": 0.7})])
def test_real_and_locked_arms_against_the_textbook_sums(urdf, tool, locked):
    """A URDF as published (a massless world root, zero-mass frames, transmissions, gazebo tags, meshes
    that are not there), and a locked joint (its body merged at its value)."""
    arm = SpatialArm(urdf, tool, locked=locked)
    model = TreeModel(urdf, locked)
    assert list(arm.joint_names) == model.moving and arm.n == len(model.moving)
    for theta in _configurations(arm, 3, seed=2):
        expected = model.connection(theta)
        assert np.max(np.abs(arm.connection(theta) - expected)) <= 1e-10 * np.max(np.abs(expected))
        j_expected = model.jacobian(theta, tool)
        assert np.max(np.abs(arm.generalized_jacobian(theta) - j_expected)) <= 1e-10 * np.max(np.abs(j_expected))


@pytest.mark.parametrize("urdf, tool", [(PUBLISHED, "tool0"), (BUS_ARM, "tool")])
def test_the_batched_model_is_pinocchios_own_path(urdf, tool):
    """𝒜, G's linear rows, I_lock, the CoM, J_G and ∂𝒜 of the closed form against computeCentroidalMap, its
    derivatives, centerOfMass and frame Jacobians, one configuration at a time, to 1e-12."""
    arm = SpatialArm(urdf, tool)
    theta = _configurations(arm, 5, seed=3)
    batch = arm.evaluate(theta, jacobian=True, derivative=True)
    reference = spatial_by_pinocchio(arm, theta)
    for name in ("connection", "base_linear", "locked_inertia", "center_of_mass", "jacobian", "derivative"):
        got, expected = getattr(batch, name), getattr(reference, name)
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, np.max(np.abs(expected))), name


def test_the_connection_does_not_depend_on_the_base_attitude_and_j_g_turns_with_it():
    arm = SpatialArm(BUS_ARM, "tool")
    theta = _configurations(arm, 4, seed=4)
    attitude = Rotation.random(4, random_state=5).as_quat()
    turned = spatial_by_pinocchio(arm, theta, attitude)  # Pinocchio at the turned base
    level = spatial_by_pinocchio(arm, theta)
    assert np.max(np.abs(turned.connection - level.connection)) <= 1e-14
    assert np.max(np.abs(arm.generalized_jacobian(theta, attitude) - turned.jacobian)) <= 1e-13


def test_the_derivative_is_the_central_difference():
    arm = SpatialArm(BUS_ARM, "tool")
    theta = _configurations(arm, 2, seed=6)
    _, derivative = arm.connection_derivative(theta)
    h = 1e-6
    for i in range(arm.n):
        step = np.zeros(arm.n)
        step[i] = h
        difference = (arm.connection(theta + step) - arm.connection(theta - step)) / (2 * h)
        assert np.max(np.abs(derivative[:, i] - difference)) <= 1e-8


def test_a_small_loop_turns_the_base_by_its_area_times_the_curvature():
    """Sign and size of F_ij = ∂_i𝒜_j − ∂_j𝒜_i + 𝒜_i × 𝒜_j: a circle of radius ε (area πε²) about θ_c in the
    (θ_i, θ_j) plane, counter-clockwise, turns the base by πε² F_ij(θ_c) + O(ε³)."""
    arm = SpatialArm(BUS_ARM, "tool")
    centre = np.array([0.4, 0.6, -1.2, 0.3])
    curvature = arm.curvature_matrix(centre)
    for i, j in [(0, 1), (1, 2), (0, 2)]:
        errors = []
        for eps in (0.02, 0.01):
            start = centre.copy()
            start[i] += eps  # the circle through the start, centred at θ_c
            cos, sin = np.zeros((2, 1)), np.zeros((2, 1))
            cos[0, 0], sin[1, 0] = eps, eps
            loop = JointFourierFamily(start, (i, j), 1).loop(np.concatenate([cos.ravel(), sin.ravel()]))
            turn = net_rotation(arm, loop).vector / (math.pi * eps**2)
            errors.append(np.linalg.norm(turn - curvature[i, j]))
        assert errors[1] < 0.6 * errors[0] and errors[1] < 0.02 * np.linalg.norm(curvature[i, j])


def test_the_twin_rotors_connection_is_its_closed_form():
    """I ω + J(θ̇_x e_x + θ̇_y e_y) = 0 with I = 10 kg·m² isotropic, J = 1: 𝒜 = −0.1 [e_x, e_y] everywhere, and the
    locked inertia 10·1 (the rotors are axisymmetric and at the CoM)."""
    arm = SpatialArm(ROOT / "robots" / "twin_rotor.urdf")
    theta = np.random.default_rng(7).uniform(-3, 3, (6, 2))
    expected = np.zeros((3, 2))
    expected[0, 0] = expected[1, 1] = -0.1
    assert np.max(np.abs(arm.connection(theta) - expected)) <= 1e-15
    assert np.max(np.abs(arm.locked_inertia(theta) - 10 * np.eye(3))) <= 1e-13


def test_a_planar_arm_in_the_3d_model_is_the_planar_model():
    """Every joint about z, every origin in the plane: 𝒜's x and y rows vanish exactly, its z row is g, and
    F_12's z component is the planar F."""
    planar = PlanarArm(ROOT / "robots" / "paper_2link.urdf")
    spatial = SpatialArm(ROOT / "robots" / "paper_2link.urdf")
    theta = np.random.default_rng(8).uniform(-2, 2, (10, 2))
    connection = spatial.connection(theta)
    assert np.all(connection[:, :2] == 0.0)
    assert np.max(np.abs(connection[:, 2] - planar.connection(theta))) <= 1e-15
    assert np.max(np.abs(spatial.curvature_matrix(theta)[:, 0, 1, 2] - planar.curvature(theta))) <= 1e-15


def test_auto_picks_the_model_and_spatial_forces_it():
    paper = ROOT / "robots" / "paper_2link.urdf"
    assert load_arm(paper).kind == "planar"
    assert load_arm(paper, model="spatial").kind == "spatial"
    assert load_arm(BUS_ARM, "tool").kind == "spatial"


def test_momentum_from_the_state_is_pinocchios_and_vanishes_on_the_connection():
    """The base twist of the connection (and G's linear rows), turned into the inertial frame, carries no
    momentum by Pinocchio's computeCentroidalMomentum: the model's G is the zero-momentum map."""
    arm = SpatialArm(BUS_ARM, "tool")
    theta = _configurations(arm, 3, seed=9)
    rates = np.random.default_rng(10).normal(size=(3, arm.n))
    attitude = Rotation.random(3, random_state=11)
    g = arm.base_velocity_map(theta)
    local = np.einsum("kij,kj->ki", g, rates)
    twist = np.concatenate([attitude.apply(local[:, :3]), attitude.apply(local[:, 3:])], 1)
    base = np.concatenate([np.zeros((3, 3)), attitude.as_quat()], 1)
    assert np.max(np.abs(arm.momentum(theta, base, twist, rates))) <= 1e-12
    assert np.max(np.abs(arm.momentum(theta, base, twist * 1.01, rates))) > 1e-3  # a wrong twist shows


def test_the_curvature_from_first_derivatives_is_that_of_the_derivative(random_tree):
    """F from first derivatives alone (the second derivatives cancel) equals ∂_i𝒜_j − ∂_j𝒜_i + 𝒜_i × 𝒜_j
    of the exact ∂𝒜 (itself equal to Pinocchio's derivatives)."""
    path, wrote = random_tree
    arm = SpatialArm(path, wrote["tool"])
    theta = _configurations(arm, 6, seed=12)
    fast = arm.evaluate(theta, curvature=True).curvature
    exact = arm.evaluate(theta, derivative=True).curvature
    assert np.max(np.abs(fast - exact)) <= 1e-12 * max(1.0, np.max(np.abs(exact)))


def test_the_turns_by_a_velocity_pass_are_the_connection_times_the_rates(random_tree):
    """ξ = 𝒜θ̇ of the velocity pass down the tree (the net rotation's Gauss points) against 𝒜 from the column
    sums times the rates, and the curvature beside it against the curvature alone."""
    path, wrote = random_tree
    arm = SpatialArm(path, wrote["tool"])
    theta = _configurations(arm, 9, seed=13)
    rates = np.random.default_rng(14).normal(size=(5, arm.n))
    turns, curvature = arm._momentum.turns_and_curvature(theta, rates, 5)
    expected = np.einsum("gij,gj->gi", arm.connection(theta[:5]), rates)
    assert np.max(np.abs(turns - expected)) <= 1e-13 * max(1.0, np.max(np.abs(expected)))
    assert np.max(np.abs(curvature - arm.curvature_matrix(theta[5:]))) <= 1e-13
