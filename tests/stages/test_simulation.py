"""Cycle simulation: the note's drift and closure, and checks that fail when the motion is wrong."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop, FourierFamily
from pipeline.loops.zeta import zeta_line
from pipeline.motion.drive import LoopDrive
from pipeline.settings import Conditions, SimulationSettings
from pipeline.stages import simulation
from pipeline.stages.search import search_loop
from pipeline.stages.simulation import simulate_cycles

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)
MOMENTUM_TOLERANCE = 1e-5  #: kg·m/s and kg·m²/s; the system's momentum scale along path I is ~10


def test_path_i_drifts_and_the_holonomic_loop_closes(paper_arm):
    zeta_i = zeta_line(paper_arm, ELLIPSE_I)
    drift = simulate_cycles(paper_arm, ELLIPSE_I, settings=SimulationSettings(cycles=20))
    assert np.max(np.abs(drift.theta0_change_per_cycle - zeta_i)) <= 1e-9
    assert drift.ee_drift_per_cycle > 1e-3  # visible (Fig. 3)
    holonomic = search_loop(paper_arm, ELLIPSE_I).loop
    closed = simulate_cycles(paper_arm, holonomic, settings=SimulationSettings(cycles=20))
    assert abs(closed.theta0_drift_per_cycle) <= 1e-9
    assert np.max(closed.ee_closure_per_cycle) <= 1e-8


def test_a_fourier_loop_turns_the_base_by_its_zeta(paper_arm):
    fam, p = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.3, 0.2, 0.5), 2)
    p[1] += 0.05  # a second harmonic in θ1
    loop = fam.loop(p)
    sim = simulate_cycles(paper_arm, loop, settings=SimulationSettings(cycles=3, samples_per_cycle=40))
    np.testing.assert_allclose(sim.theta0_change_per_cycle, zeta_line(paper_arm, loop, 256), atol=1e-10)


def test_momentum_stays_zero_along_a_simulated_motion(paper_arm):
    sim = simulate_cycles(paper_arm, ELLIPSE_I, settings=SimulationSettings(cycles=2, samples_per_cycle=50))
    assert sim.trajectory.max_momentum <= MOMENTUM_TOLERANCE
    assert sim.trajectory.max_com_drift <= 1e-10  # zero linear momentum: the system CoM stays put
    assert np.max(np.abs(sim.trajectory.base_velocity)) > 1e-2  # the base really moved


@pytest.mark.parametrize("integrator", ["quadrature", "ode"])
def test_the_momentum_check_sees_a_base_rate_wrong_by_a_tenth_of_a_percent(paper_arm, monkeypatch, integrator):
    settings = SimulationSettings(cycles=2, samples_per_cycle=50, integrator=integrator)
    assert simulate_cycles(paper_arm, ELLIPSE_I, settings=settings).trajectory.max_momentum <= MOMENTUM_TOLERANCE
    if integrator == "ode":
        real = simulation.base_rhs

        def wrong(arm, drive, *args):
            rhs = real(arm, drive, *args)
            return lambda t, y: 1.001 * rhs(t, y)

        monkeypatch.setattr(simulation, "base_rhs", wrong)
    else:  # the quadrature's integrand g·θ′, wrong by 0.1%
        connection = paper_arm.connection
        monkeypatch.setattr(paper_arm, "connection", lambda theta: 1.001 * connection(theta))
    sim = simulate_cycles(paper_arm, ELLIPSE_I, settings=settings)
    assert sim.trajectory.max_momentum > 10 * MOMENTUM_TOLERANCE


def test_the_quadrature_is_the_ode_solution(paper_arm):
    """The default Fourier quadrature against solve_ivp on the momentum equations, sample by sample."""
    runs = {
        i: simulate_cycles(
            paper_arm,
            ELLIPSE_I,
            SimulationSettings(cycles=5, integrator=i),
            conditions=Conditions(base=(0.3, -0.2, 0.1)),
        )
        for i in ("quadrature", "ode")
    }
    q, o = runs["quadrature"].trajectory, runs["ode"].trajectory
    assert np.max(np.abs(q.base - o.base)) <= 1e-11
    assert np.max(np.abs(q.end_effector - o.end_effector)) <= 1e-11
    assert q.max_com_drift <= 1e-14  # the base is placed where the CoM stays: exact by construction


def test_generalized_jacobian_matches_finite_differences_of_the_motion(paper_arm):
    sim = simulate_cycles(paper_arm, ELLIPSE_I, settings=SimulationSettings(cycles=1, samples_per_cycle=4000))
    traj = sim.trajectory
    h = traj.t[1] - traj.t[0]
    fd = (traj.end_effector[2:, :2] - traj.end_effector[:-2, :2]) / (2 * h)
    j_g = paper_arm.generalized_jacobian(traj.theta[1:-1], traj.base[1:-1, 2])
    predicted = np.einsum("kij,kj->ki", j_g, traj.theta_rate[1:-1])
    assert np.max(np.abs(fd - predicted)) <= 1e-5 * np.max(np.abs(predicted))


def test_base_pose_that_keeps_the_com_matches_the_integrated_base(paper_arm):
    """Algebra (CoM fixed) against integration (momentum equations) along one cycle of path I."""
    traj = simulate_cycles(
        paper_arm,
        ELLIPSE_I,
        SimulationSettings(cycles=1, samples_per_cycle=40),
        conditions=Conditions(base=(0.3, -0.2, 0.1)),
    ).trajectory
    base = paper_arm.base_for_center_of_mass(traj.theta, traj.base[:, 2], traj.center_of_mass[0, :2])
    np.testing.assert_allclose(base, traj.base, atol=1e-10)
    assert np.max(np.abs(traj.base[:, :2] - traj.base[0, :2])) > 1e-3  # the base did move


def test_loop_drive_follows_the_loop_and_the_timing_law():
    loop = EllipseLoop((0.3, 1.75, -0.15), (1, 2), 0.4, 0.25, 0.2)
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


@pytest.mark.parametrize("span", [(0.0, 1.0), None])
def test_differentiation_is_fourth_order_up_to_the_ends(span):
    from pipeline.motion.trajectory import differentiate

    def f(t):
        return np.stack([np.sin(3 * t), np.exp(t)])

    t = np.linspace(0.0, 1.0, 11)
    exact = np.stack([3 * np.cos(3 * t), np.exp(t)], 1)
    np.testing.assert_allclose(differentiate(f, t, 1e-3, span), exact, atol=1e-9)
