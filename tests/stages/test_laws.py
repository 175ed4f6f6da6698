"""The repetitive law on a redundant arm: from a start off the loop, and on a path that is no loop's image."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.model.planar import PlanarArm
from pipeline.model.reference import centroidal_by_pinocchio
from pipeline.motion.repetitive import RepetitiveTable, amplitude_correction
from pipeline.motion.workspace_paths import Circle, LoopImage
from pipeline.settings import TrackingSettings
from pipeline.stages.search import search_loop
from pipeline.stages.tracking import start_on_path, track

from arms import THREE, write_urdf

PER = 40  #: samples per cycle


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    arm = PlanarArm(write_urdf(THREE, tmp_path_factory.mktemp("three") / "three.urdf"))
    loop = search_loop(arm, EllipseLoop((2.0, -0.5, 0.6), (0, 1), 0.3, 0.2, 0.3)).loop
    return arm, loop, LoopImage(arm, loop)


def turn_by_quadrature(arm, run, first_cycle):
    """θ0's change from cycle ``first_cycle`` to the end, by the trapezoid rule on Pinocchio's g(θ)·θ̇ at the
    samples: spectrally accurate once the motion repeats (a periodic integrand), and independent of the
    integrated θ0."""
    traj = run.trajectory
    k = first_cycle * PER
    g = centroidal_by_pinocchio(arm, traj.theta[k:]).connection
    rate = np.einsum("ti,ti->t", g, traj.theta_rate[k:])
    return float(np.sum((rate[1:] + rate[:-1]) / 2 * np.diff(traj.t[k:])))


def test_start_on_path_holds_the_moved_joint(three):
    arm, loop, image = three
    start = start_on_path(arm, image, np.add(loop.start, [0.0, 0.0, -0.05]), np.zeros(3), held=[2])
    assert start[2] == pytest.approx(loop.start[2] - 0.05, abs=1e-15)
    assert np.linalg.norm(arm.end_effector_position(start, np.zeros(3)) - image.position(0.0)) <= 1e-12
    with pytest.raises(ValueError, match="start_offset"):  # a joint 3 so far out that joints 1–2 cannot reach
        start_on_path(arm, image, np.add(loop.start, [0.0, 0.0, 1.0]), np.zeros(3), held=[2])


def test_the_correction_makes_a_perturbed_start_repeat_and_turns_the_base_back(three):
    """From a start 0.05 rad off the loop in joint 3, the pseudoinverse's base turns ≥ 1e-4 rad every cycle;
    the repetitive law with its correction repeats to 1e-10 rad per cycle and returns the base."""
    arm, loop, image = three
    start = start_on_path(arm, image, np.add(loop.start, [0.0, 0.0, 0.05]), np.zeros(3), held=[2])
    settings = TrackingSettings(cycles=36, samples_per_cycle=PER, law="repetitive")
    rep = track(arm, image, start, settings)
    pinv = track(arm, image, start, TrackingSettings(cycles=30, samples_per_cycle=PER))
    assert rep.success and pinv.success and rep.max_tracking_error <= 1e-8 and pinv.max_tracking_error <= 1e-8
    c = rep.correction
    assert c is not None and c.repeat_cycle is not None and c.repeat_cycle <= 6  # measured: 5
    assert c.reoriented_cycle is not None and c.reoriented_cycle <= 30  # measured: 28
    tail = np.abs(rep.theta0_change_per_cycle[-3:])
    assert np.all(tail <= 1e-10)
    assert np.min(np.abs(pinv.theta0_change_per_cycle)) >= 1e-6 and np.abs(pinv.theta0_change_per_cycle[-1]) >= 1e-4
    assert np.abs(pinv.theta0_change_per_cycle[-1]) >= 1e4 * np.max(tail)  # far more than 100× less drift
    assert abs(rep.state_per_cycle[-1, 0] - rep.state_per_cycle[0, 0]) <= 1e-9  # the base is back where it started
    np.testing.assert_allclose(rep.state_per_cycle[-1, 1:], rep.state_per_cycle[-2, 1:], atol=1e-8)  # joints too
    assert abs(turn_by_quadrature(arm, rep, 33)) <= 1e-8  # θ0 over the last 3 cycles, from g and the joints alone
    assert rep.trajectory.max_momentum <= 1e-5


def test_without_the_correction_the_offset_start_keeps_drifting(three):
    """The joint feedback alone (the repetitive law's ``correct = false``) leaves a base offset and with it a
    drift of about 1e-4 rad per cycle: the correction is what removes it."""
    arm, loop, image = three
    start = start_on_path(arm, image, np.add(loop.start, [0.0, 0.0, 0.05]), np.zeros(3), held=[2])
    runs = {
        correct: track(
            arm,
            image,
            start,
            TrackingSettings(cycles=8, samples_per_cycle=PER, law="repetitive"),
            law_table=RepetitiveTable(correct=correct),
        )
        for correct in (True, False)
    }
    assert runs[False].correction is None and runs[True].correction is not None
    assert np.abs(runs[False].theta0_change_per_cycle[-1]) >= 1e-5
    repeat = runs[True].correction.repeat_cycle  # then it turns the base back, max_turn per cycle
    assert repeat is not None and repeat <= 8 and np.abs(runs[True].theta0_change_per_cycle[repeat - 1]) <= 1e-10


def test_the_correction_alone_makes_a_circle_repeat(three):
    """A circle is no holonomic loop's image: the pseudoinverse's joints and base drift; the repetitive law (the
    start held still in the null space, plus the correction) brings joints and base back every cycle."""
    arm, loop, image = three
    first = image.position(0.0)
    circle = Circle(first, first + [0.0, -0.05])
    pinv = track(arm, circle, loop.start, TrackingSettings(cycles=20, samples_per_cycle=PER))
    rep = track(arm, circle, loop.start, TrackingSettings(cycles=20, samples_per_cycle=PER, law="repetitive"))
    assert pinv.success and rep.success and rep.max_tracking_error <= 1e-8
    assert np.max(np.abs(np.diff(pinv.state_per_cycle[-2:], axis=0))) >= 1e-4
    assert rep.correction is not None and rep.correction.reoriented_cycle is not None
    assert np.max(np.abs(np.diff(rep.state_per_cycle[-2:], axis=0))) <= 1e-8
    assert abs(rep.state_per_cycle[-1, 0] - rep.state_per_cycle[0, 0]) <= 1e-9


def test_the_cycle_correction_on_a_linear_cycle_map():
    """Δθ0(a, e) = d + c·e + S·a, the slope known to 30 %: secants find S and both phases finish."""
    d, c, s = 3e-4, 0.03, -0.005
    corr = amplitude_correction(tolerance=1e-10, max_turn=5e-4)
    corr.start(1.3 * s)
    e, a = 0.0, 0.0
    for _ in range(40):
        change = d + c * e + s * a
        e += change
        a = corr.update(a, change, e)
    assert corr.repeat_cycle is not None and corr.reoriented_cycle is not None
    assert corr.slope == pytest.approx(s, rel=0.1)  # secants across cycles whose e moved a little
    assert abs(e) <= 1e-10 and abs(d + c * e + s * a) <= 1e-10
    # the amplitude that holds e = 0 is −d/S, from the map alone
    assert a == pytest.approx(-d / s, rel=1e-6)
