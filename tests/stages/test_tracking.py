"""Workspace tracking with J_G⁺: C_W retraces C_J for n = 2, the circle drifts, singularities stop it."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.loops.timing import timing_law
from pipeline.model.planar import PlanarArm
from pipeline.motion.laws import pseudoinverse_rhs, resolved_rates
from pipeline.motion.workspace_paths import Circle, LoopImage
from pipeline.settings import Conditions, SimulationSettings, TrackingSettings
from pipeline.stages.search import search_loop
from pipeline.stages.simulation import simulate_cycles
from pipeline.stages.tracking import track

from arms import THREE, write_urdf

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)


@pytest.fixture(scope="module")
def holonomic(paper_arm):
    return search_loop(paper_arm, ELLIPSE_I).loop


def test_tracking_c_w_retraces_the_loop(paper_arm, holonomic):
    result = track(
        paper_arm,
        LoopImage(paper_arm, holonomic),
        holonomic.start,
        TrackingSettings(cycles=10),
    )
    assert result.success and result.cycles == 10 and result.stop is None
    assert np.max(np.abs(result.joint_drift)) <= 1e-7
    assert result.max_tracking_error <= 1e-6
    assert result.trajectory.max_momentum <= 1e-5  # from the rates of the integrated motion


def test_tracking_a_circle_drifts(paper_arm, holonomic):
    start = paper_arm.end_effector_position(np.array(holonomic.start), np.zeros(3))
    result = track(paper_arm, Circle(start, start + [0.0, -0.05]), holonomic.start, TrackingSettings(cycles=3))
    assert result.success and result.max_tracking_error <= 1e-6
    assert np.max(np.abs(result.joint_drift)) > 1e-4


@pytest.mark.parametrize("n", [2, 3, 5])
def test_resolved_rates_are_the_pseudoinverse(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        j_g, xdot = rng.normal(size=(2, n)), rng.normal(size=2)
        np.testing.assert_allclose(resolved_rates(j_g, xdot), np.linalg.pinv(j_g) @ xdot, rtol=1e-10, atol=1e-12)


def test_tracking_stops_at_a_dynamic_singularity(paper_arm):
    start = paper_arm.end_effector_position(np.array([1.75, -0.15]), np.zeros(3))
    result = track(paper_arm, Circle(start, start + [0.1, 0.0]), (1.75, -0.15), TrackingSettings(cycles=2))
    stop = result.stop
    assert not result.success and stop is not None
    assert "dynamic singularity reached at t = " in result.message
    # the stop is on the threshold, and it is where the samples end
    j_g = paper_arm.generalized_jacobian(np.array(stop.theta), stop.theta0)
    assert abs(np.linalg.det(j_g)) == pytest.approx(1e-3, rel=1e-6)
    assert result.min_singularity_margin == pytest.approx(1e-3, rel=1e-6)
    assert result.trajectory.t[-1] == stop.t and np.all(np.diff(result.trajectory.t) > 0)
    np.testing.assert_allclose(result.trajectory.theta[-1], stop.theta, atol=1e-15)
    assert result.cycles == int(stop.t // 1.0) == len(result.state_per_cycle) - 1
    # near the stop the joint rates grow as the margin falls; the momentum check, from the rates of the
    # integrated motion, keeps its level there: at the stop the rates are J_G⁺ ẋ_d (numpy's pseudoinverse)
    path = Circle(start, start + [0.1, 0.0])
    exact = np.linalg.pinv(j_g) @ np.array(path.velocity(stop.t))
    assert np.linalg.norm(exact) > 5  # rad/s, against about 1 along the rest of the circle
    np.testing.assert_allclose(result.trajectory.theta_rate[-1], exact, rtol=1e-6)
    assert result.trajectory.max_momentum <= 1e-4  # kg·m/s, with rates of 1e3 rad/s at the stop (1e-7 elsewhere)


def test_three_link_joints_drift_under_the_pseudoinverse(tmp_path):
    arm = PlanarArm(write_urdf(THREE, tmp_path / "three.urdf"))
    loop = EllipseLoop((2.0, -0.5, 0.6), (0, 1), 0.3, 0.2, 0.3)
    found = search_loop(arm, loop)
    assert found.success, found.message
    closed = simulate_cycles(arm, found.loop, settings=SimulationSettings(cycles=2))
    assert abs(closed.theta0_drift_per_cycle) <= 1e-9  # a holonomic loop of the 3-link arm ...
    result = track(arm, LoopImage(arm, found.loop), loop.start, TrackingSettings(cycles=3))
    assert result.success and result.max_tracking_error <= 1e-6
    per_cycle = np.abs(np.diff(result.state_per_cycle, axis=0))
    assert np.all(per_cycle.max(axis=1) > 1e-5)  # ... but J_G⁺ does not retrace it: drift every cycle


def test_the_loop_image_is_the_end_effector_of_an_integrated_cycle(paper_arm, holonomic):
    """C_W as a Fourier series against x_E along one cycle integrated by solve_ivp (the momentum equations)."""
    image = LoopImage(paper_arm, holonomic, 1.5, conditions=Conditions(base=(0.3, -0.2, 0.1)))
    sim = simulate_cycles(
        paper_arm,
        holonomic,
        SimulationSettings(cycles=1, period=1.5, samples_per_cycle=200, integrator="ode"),
        conditions=Conditions(base=(0.3, -0.2, 0.1)),
    )
    traj = sim.trajectory
    np.testing.assert_allclose(image.position(traj.t), traj.end_effector[:, :2], rtol=0, atol=2e-11)
    h = 1e-5
    for t in traj.t[1:-1:17]:
        fd = (image.position(t + h) - image.position(t - h)) / (2 * h)
        np.testing.assert_allclose(image.velocity(t), fd, rtol=0, atol=1e-8)


def test_the_repetitive_law_retraces_the_three_link_loop(tmp_path):
    """Pseudoinverse tracking of C_W drifts every cycle on a redundant arm; the repetitive law does not."""
    arm = PlanarArm(write_urdf(THREE, tmp_path / "three.urdf"))
    loop = search_loop(arm, EllipseLoop((2.0, -0.5, 0.6), (0, 1), 0.3, 0.2, 0.3)).loop
    image = LoopImage(arm, loop)
    drift = {}
    for law in ("pseudoinverse", "repetitive"):
        r = track(arm, image, loop.start, TrackingSettings(cycles=10, samples_per_cycle=40, law=law))
        assert r.success and r.cycles == 10 and r.max_tracking_error <= 1e-8  # both track the end-effector path
        drift[law] = np.abs(np.diff(r.state_per_cycle, axis=0)).max(axis=1)  # (θ0, θ) change per cycle
    assert np.all(drift["pseudoinverse"] > 1e-3)
    assert np.all(drift["repetitive"] <= 1e-8)  # every cycle, from the first
    np.testing.assert_allclose(  # and the joints are back on the loop at each cycle's start
        track(arm, image, loop.start, TrackingSettings(cycles=3, law="repetitive")).state_per_cycle[:, 1:],
        [loop.start] * 4,
        atol=1e-9,
    )


def test_the_float_right_hand_side_is_eq_12(paper_arm, holonomic):
    """The pseudoinverse's right-hand side on Python floats against numpy's pseudoinverse of J_G, and the
    loop image's velocity by repeated products against its Fourier series evaluated by numpy."""
    image = LoopImage(paper_arm, holonomic)
    rhs = pseudoinverse_rhs(paper_arm, image)
    rng = np.random.default_rng(3)
    for t in rng.uniform(0.0, 3.0, 12):
        y = np.concatenate([[rng.uniform(-1, 1)], np.array(holonomic.start) + rng.normal(0, 0.2, 2)])
        g, j_g = paper_arm.base_velocity_map_and_jacobian_at(y[1:], y[0])
        rate = np.linalg.pinv(j_g) @ np.array(image.velocity(t))
        np.testing.assert_allclose(rhs(t, y), [g[2] @ rate, *rate], rtol=1e-11, atol=1e-13)
        s, ds = timing_law(t)
        np.testing.assert_allclose(image.velocity(t), image._series(np.asarray(s), True) * ds, rtol=0, atol=1e-14)
