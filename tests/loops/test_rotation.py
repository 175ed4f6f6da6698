"""The net rotation of a loop: the twin rotor's closed form, the Magnus product's order, a planar arm in
the 3-D model (R_z(ζ)), the gradient against finite differences, and the angle near zero."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from pipeline.loops.ellipse import EllipseFamily
from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.loops.rotation import net_rotation, net_rotation_gradient, rotation_angle
from pipeline.loops.zeta import zeta_line
from pipeline.model.planar import PlanarArm
from pipeline.model.spatial import SpatialArm

from spatial_trees import ode_net_rotation
from specs import ROOT

TWIN = ROOT / "robots" / "twin_rotor.urdf"
CIRCLE = np.array([1.0, 0.0, 0.0, 1.0])  # cos = [[1], [0]], sin = [[0], [1]]: radius 1 rad


def twin_closed_form(c: float, r: float) -> float:
    """The body's turn [rad] for a circle of radius r [rad] in the rotor angles, 𝒜 = −c[e_x, e_y]."""
    return 2 * math.pi * (math.sqrt(1 + c * c * r * r) - 1)


@pytest.mark.parametrize("radius", [1.0, 0.5, 2.0])
def test_the_twin_rotor_turns_by_its_closed_form(radius):
    arm = SpatialArm(TWIN)
    loop = JointFourierFamily((0.0, 0.0), (0, 1), 1).loop(radius * CIRCLE)
    expected = twin_closed_form(0.1, radius)
    got = net_rotation(arm, loop)
    assert abs(got.angle - expected) <= 1e-10 * expected
    if radius == 1.0:
        assert abs(got.angle - 3.133777698e-2) <= 1e-11  # the number of the issue and the stack notes
        assert abs(got.angle - math.pi * 0.01) > 2e-5  # the second-order estimate πc²r² is off by 2.5e-3 relative


def test_the_magnus_product_is_fourth_order():
    """Halving the step divides the error by 16 (h⁴) on the twin rotor's closed form."""
    arm = SpatialArm(TWIN)
    loop = JointFourierFamily((0.0, 0.0), (0, 1), 1).loop(CIRCLE)
    expected = twin_closed_form(0.1, 1.0)
    errors = [abs(net_rotation(arm, loop, nodes).angle - expected) for nodes in (25, 50, 100)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14 < r < 18 for r in ratios), ratios


def test_a_planar_arm_in_the_3d_model_turns_about_z_by_zeta():
    """The paper's arm forced into the 3-D model: ellipse I's net rotation is R_z(ζ) with the planar ζ."""
    spatial = SpatialArm(ROOT / "robots" / "paper_2link.urdf")
    planar = PlanarArm(ROOT / "robots" / "paper_2link.urdf")
    loop = EllipseFamily((1.75, -0.15), (0, 1)).loop(np.array([0.4, 0.25, 0.2]))
    got = net_rotation(spatial, loop).vector
    assert np.all(np.abs(got[:2]) <= 1e-12)
    assert abs(got[2] - zeta_line(planar, loop)) <= 1e-15
    assert round(got[2], 7) == 1.621e-3  # the note's ζ of ellipse I


def test_the_net_rotation_is_the_ode_solution():
    """solve_ivp of q' = ½ q ⊗ (0, ξ) on the unit quaternion (DOP853, 1e-13) along the loop agrees."""
    arm = SpatialArm(ROOT / "robots" / "bus_arm.urdf", "tool")
    loop = JointFourierFamily((0.6, 1.59, 1.24, -1.32), (0, 1, 2), 1).loop(
        np.array([-0.16, 0.3, -0.4, 0.26, 0.24, -0.03])
    )

    expected = ode_net_rotation(arm.connection, loop)
    assert np.max(np.abs(net_rotation(arm, loop).vector - expected)) <= 1e-11


def test_the_gradient_is_the_finite_difference_of_the_product():
    arm = SpatialArm(ROOT / "robots" / "bus_arm.urdf", "tool")
    family = JointFourierFamily((0.4, 0.6, -1.2, 0.3), (0, 1, 2), 2)
    p = np.random.default_rng(0).uniform(-0.2, 0.2, 12)
    got = net_rotation_gradient(arm, family, p)
    h = 1e-6
    for k in range(len(p)):
        step = np.zeros(len(p))
        step[k] = h
        up, down = (net_rotation(arm, family.loop(p + s)).matrix for s in (step, -step))
        difference = (pin.log3(got.matrix.T @ up) - pin.log3(got.matrix.T @ down)) / (2 * h)
        assert np.max(np.abs(got.gradient[:, k] - difference)) <= 1e-8


def test_the_angle_is_exact_near_zero():
    for angle in (1e-12, 1e-8, 0.3, 3.0):
        matrix = Rotation.from_rotvec(angle * np.array([0.6, 0.0, 0.8])).as_matrix()
        assert abs(rotation_angle(matrix) - angle) <= 1e-15 + 1e-14 * angle
