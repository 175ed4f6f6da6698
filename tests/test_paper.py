"""The note's numbers (Sec. V) on the paper's arm: ζ, the searches, the cycles, the tracking."""

import numpy as np
import pytest
from arms import THREE, write_urdf

from pipeline.arm import FreeFloatingArm
from pipeline.loop import EllipticalLoop
from pipeline.search import LINE_STEPS, search_loop
from pipeline.simulation import LoopDrive, simulate_cycles
from pipeline.tracking import Circle, LoopImage, resolved_rates, track
from pipeline.zeta import zeta_gradient, zeta_line, zeta_surface

ELLIPSE_I = EllipticalLoop((1.75, -0.15), 0.4, 0.25, 0.2)
ELLIPSE_II = ELLIPSE_I.with_params(0.49696, 0.20122, -0.04531)


def test_zeta_of_ellipse_i_is_the_notes_value(paper_arm):
    zeta = zeta_line(paper_arm, ELLIPSE_I)
    assert f"{zeta:.3e}" == "1.621e-03"


def test_ellipse_ii_is_holonomic(paper_arm):
    assert abs(zeta_line(paper_arm, ELLIPSE_II)) < 1e-7


@pytest.mark.parametrize("loop", [ELLIPSE_I, ELLIPSE_II])
def test_line_and_surface_integrals_agree(paper_arm, loop):
    assert abs(zeta_line(paper_arm, loop) - zeta_surface(paper_arm, loop)) <= 1e-10


def test_exact_gradient_matches_finite_differences(paper_arm):
    grad = zeta_gradient(paper_arm, ELLIPSE_I)
    h = 1e-6
    za = (zeta_line(paper_arm, ELLIPSE_I.with_params(0.4 + h, 0.1 / (0.4 + h), 0.2))
          - zeta_line(paper_arm, ELLIPSE_I.with_params(0.4 - h, 0.1 / (0.4 - h), 0.2))) / (2 * h)
    zp = (zeta_line(paper_arm, ELLIPSE_I.with_params(0.4, 0.25, 0.2 + h))
          - zeta_line(paper_arm, ELLIPSE_I.with_params(0.4, 0.25, 0.2 - h))) / (2 * h)
    np.testing.assert_allclose([grad.d_a, grad.d_phi], [za, zp], rtol=1e-6)


@pytest.fixture(scope="module")
def searches(paper_arm):
    return {m: search_loop(paper_arm, ELLIPSE_I, m) for m in ("newton", "steepest-descent")}


@pytest.mark.parametrize("method", ["newton", "steepest-descent"])
def test_search_reaches_a_holonomic_loop(paper_arm, searches, method):
    r = searches[method]
    assert r.success, r.message
    c = r.converged
    assert abs(c.zeta) <= 1e-10
    assert abs(zeta_line(paper_arm, r.loop, 512)) <= 1e-10  # independently, with more nodes
    assert c.a * c.b == pytest.approx(0.1, rel=1e-12)
    assert r.check.encloses_curvature_zero and r.initial_check.encloses_curvature_zero
    assert not r.check.crosses_singularity and r.check.min_abs_det_jacobian > 1e-3
    assert len(r.iterates.zeta) >= 2 and r.iterates.evaluations[-1] <= r.zeta_evaluations


def test_fast_search_uses_many_times_fewer_evaluations(searches):
    assert searches["steepest-descent"].zeta_evaluations >= 50 * searches["newton"].zeta_evaluations


def test_failed_search_is_a_result_not_an_exception(paper_arm):
    r = search_loop(paper_arm, ELLIPSE_I, "steepest-descent", max_iterations=3)
    assert not r.success and "no convergence in 3 iterations" in r.message


def test_newton_restarts_when_its_line_holds_no_root(tmp_path):
    arm = FreeFloatingArm(write_urdf(THREE, tmp_path / "three.urdf"))
    loop = EllipticalLoop((2.0, -0.5, 0.6), 0.3, 0.2, 0.3)
    found = search_loop(arm, loop)
    assert found.success and abs(found.converged.zeta) <= 1e-10
    assert LINE_STEPS < found.iterations <= 3 * LINE_STEPS  # the first line ran out, a second one converged
    assert zeta_line(arm, found.loop) == pytest.approx(0.0, abs=1e-10)
    capped = search_loop(arm, loop, max_iterations=LINE_STEPS)
    assert not capped.success and f"no convergence in {LINE_STEPS} Newton steps" in capped.message


def test_search_that_ends_on_a_singularity_fails(paper_arm):
    r = search_loop(paper_arm, ELLIPSE_I, "newton", metric="radians")
    assert not r.success and "dynamic singularity" in r.message


def test_path_i_drifts_and_the_holonomic_loop_closes(paper_arm, searches):
    zeta_i = zeta_line(paper_arm, ELLIPSE_I)
    drift = simulate_cycles(paper_arm, ELLIPSE_I, cycles=20)
    assert np.max(np.abs(drift.theta0_change_per_cycle - zeta_i)) <= 1e-9
    assert drift.ee_drift_per_cycle > 1e-3  # visible (Fig. 3)
    closed = simulate_cycles(paper_arm, searches["newton"].loop, cycles=20)
    assert abs(closed.theta0_drift_per_cycle) <= 1e-9
    assert np.max(closed.ee_closure_per_cycle) <= 1e-8
    assert max(drift.max_momentum, closed.max_momentum) <= 1e-10


def test_tracking_c_w_retraces_the_loop(paper_arm, searches):
    loop = searches["newton"].loop
    result = track(paper_arm, LoopImage(paper_arm, loop, np.zeros(3)), loop.start, np.zeros(3), cycles=10)
    assert result.success and result.cycles == 10
    assert np.max(np.abs(result.joint_drift)) <= 1e-7
    assert result.max_tracking_error <= 1e-6


def test_tracking_a_circle_drifts(paper_arm, searches):
    loop = searches["newton"].loop
    start = paper_arm.end_effector_position(np.array(loop.start), np.zeros(3))
    result = track(paper_arm, Circle(start, start + [0.0, -0.05]), loop.start, np.zeros(3), cycles=3)
    assert result.success and result.max_tracking_error <= 1e-6
    assert np.max(np.abs(result.joint_drift)) > 1e-4


def test_loop_drive_follows_eq_8_and_the_timing_law():
    loop = EllipticalLoop((0.3, 1.75, -0.15), 0.4, 0.25, 0.2, plane=(1, 2))
    drive = LoopDrive(loop, period=1.7)
    t = np.linspace(0.0, 3.4, 41)
    theta, rate = drive(t)
    np.testing.assert_allclose(theta[[0, 20, 40]], [loop.start] * 3, atol=1e-15)  # back at the start each cycle
    np.testing.assert_allclose(rate[[0, 20, 40]], 0.0, atol=1e-15)  # and at rest there
    np.testing.assert_allclose(theta[:, 0], 0.3)  # the joint outside the plane stays
    h = 1e-6
    np.testing.assert_allclose(rate, (drive(t + h)[0] - drive(t - h)[0]) / (2 * h), atol=1e-8)
    for k, tk in enumerate(t):  # the one-time path gives the same numbers
        one_theta, one_rate = drive.at(float(tk))
        np.testing.assert_allclose(one_theta, theta[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(one_rate, rate[k], rtol=0, atol=1e-13)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_resolved_rates_are_the_pseudoinverse(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        j_g, xdot = rng.normal(size=(2, n)), rng.normal(size=2)
        np.testing.assert_allclose(resolved_rates(j_g, xdot), np.linalg.pinv(j_g) @ xdot, rtol=1e-10, atol=1e-12)


def test_tracking_stops_at_a_dynamic_singularity(paper_arm):
    start = paper_arm.end_effector_position(np.array([1.75, -0.15]), np.zeros(3))
    result = track(paper_arm, Circle(start, start + [0.1, 0.0]), (1.75, -0.15), np.zeros(3), cycles=2)
    assert not result.success
    assert "dynamic singularity reached at t = " in result.message and "θ = (" in result.message
    # the samples end where the motion stopped, on the threshold
    assert result.min_abs_det_jacobian == pytest.approx(1e-3, rel=1e-6)
    t_hit = float(result.message.split("t = ")[1].split(" s")[0])
    assert result.trajectory.t[-1] == pytest.approx(t_hit, abs=1e-4) and np.all(np.diff(result.trajectory.t) > 0)
    assert result.cycles == int(t_hit // 1.0) == len(result.state_per_cycle) - 1


def test_three_link_joints_drift_under_the_pseudoinverse(tmp_path):
    arm = FreeFloatingArm(write_urdf(THREE, tmp_path / "three.urdf"))
    loop = EllipticalLoop((2.0, -0.5, 0.6), 0.3, 0.2, 0.3)
    found = search_loop(arm, loop)
    assert found.success, found.message
    closed = simulate_cycles(arm, found.loop, cycles=2)
    assert abs(closed.theta0_drift_per_cycle) <= 1e-9  # a holonomic loop of the 3-link arm ...
    result = track(arm, LoopImage(arm, found.loop, np.zeros(3)), loop.start, np.zeros(3), cycles=3)
    assert result.success and result.max_tracking_error <= 1e-6
    per_cycle = np.abs(np.diff(result.state_per_cycle, axis=0))
    assert np.all(per_cycle.max(axis=1) > 1e-5)  # ... but J_G⁺ does not retrace it: drift every cycle
