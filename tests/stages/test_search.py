"""The loop search: the note's numbers on its arm, any family, and failures as results."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop, FourierFamily
from pipeline.loops.zeta import zeta_line
from pipeline.model.planar import PlanarArm
from pipeline.settings import SearchSettings
from pipeline.stages.search import LINE_STEPS, search_loop

from arms import THREE, write_urdf

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)


@pytest.fixture(scope="module")
def searches(paper_arm):
    return {m: search_loop(paper_arm, ELLIPSE_I, SearchSettings(method=m)) for m in ("newton", "steepest-descent")}


@pytest.mark.parametrize("method", ["newton", "steepest-descent"])
def test_search_reaches_a_holonomic_loop(paper_arm, searches, method):
    r = searches[method]
    assert r.success, r.message
    assert abs(r.zeta) <= 1e-10
    assert abs(zeta_line(paper_arm, r.loop, 512)) <= 1e-10  # independently, with more nodes
    assert r.loop.a * r.loop.b == pytest.approx(0.1, rel=1e-12)  # the note's constraint a db + b da = 0
    assert r.check.encloses_curvature_zero and r.initial_check.encloses_curvature_zero
    assert not r.check.crosses_singularity and r.check.singularity_margin > 1e-3
    assert len(r.iterates.zeta) >= 2 and r.iterates.evaluations[-1] <= r.nfev
    assert r.iterates.zeta[0] == pytest.approx(zeta_line(paper_arm, ELLIPSE_I), abs=1e-16)


def test_both_methods_end_on_the_zeta_zero_curve_of_the_note(searches):
    """Both converged loops lie on the φ ≈ −0.04 branch of loop-curve.md (computed independently)."""
    table = {0.35: -0.03877, 0.40: -0.04125}  # a → φ of the ζ = 0 curve at ab = 0.1
    for r in searches.values():
        phi = np.interp(r.loop.a, list(table), list(table.values()))
        assert 0.35 < r.loop.a < 0.40 and r.loop.phi == pytest.approx(phi, abs=2e-4)


def test_fast_search_uses_many_times_fewer_evaluations(searches):
    assert searches["steepest-descent"].nfev >= 50 * searches["newton"].nfev


def test_a_fourier_search_keeps_the_area_and_reaches_zeta_zero(paper_arm):
    fam, p = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2), 2)
    for method in ("newton", "steepest-descent"):
        r = search_loop(paper_arm, fam.loop(p), SearchSettings(method=method))
        assert r.success, r.message
        assert abs(zeta_line(paper_arm, r.loop, 512)) <= 1e-10
        cos, sin = np.array(r.loop.cos), np.array(r.loop.sin)
        area = np.pi * np.sum(np.arange(1, 3) * (cos[0] * sin[1] - sin[0] * cos[1]))  # the closed form
        assert area == pytest.approx(np.pi * 0.1, rel=1e-12)
        assert np.max(np.abs(r.loop.params - p)) > 1e-3  # it moved the coefficients, the second harmonic too
        assert np.max(np.abs(cos[:, 1])) + np.max(np.abs(sin[:, 1])) > 1e-4


def test_failed_search_is_a_result_not_an_exception(paper_arm):
    r = search_loop(paper_arm, ELLIPSE_I, SearchSettings(method="steepest-descent", max_iterations=3))
    assert not r.success and "no convergence in 3 iterations" in r.message


def test_newton_restarts_when_its_line_holds_no_root(tmp_path):
    arm = PlanarArm(write_urdf(THREE, tmp_path / "three.urdf"))
    loop = EllipseLoop((2.0, -0.5, 0.6), (0, 1), 0.3, 0.2, 0.3)
    found = search_loop(arm, loop)
    assert found.success and abs(found.zeta) <= 1e-10
    assert LINE_STEPS < found.nit <= 3 * LINE_STEPS  # the first line ran out, a second one converged
    assert zeta_line(arm, found.loop) == pytest.approx(0.0, abs=1e-10)
    capped = search_loop(arm, loop, SearchSettings(max_iterations=LINE_STEPS))
    assert not capped.success and f"no convergence in {LINE_STEPS} Newton steps" in capped.message


def test_search_that_ends_on_a_singularity_fails(paper_arm):
    r = search_loop(paper_arm, ELLIPSE_I, SearchSettings(metric="radians"))
    assert not r.success and "dynamic singularity" in r.message


def test_a_newton_line_that_runs_off_to_an_endless_axis_is_a_collapsed_loop(paper_arm):
    """From this start the first Newton step along ln a is about 10⁴: e^x would overflow. The chart says
    the loop collapsed (b = ab₀/a far below the smallest axis), and the search says so instead of raising."""
    start = EllipseLoop((-2.748893571891069, 2.650718801466388), (0, 1), 0.4, 0.25, 0.2)
    chart = start.make_family().chart(start.params, "log")
    assert not chart.valid(np.array([710.0, 0.0])) and not chart.valid(np.array([-710.0, 0.0]))
    assert chart.valid(np.array([np.log(3.0), 0.0]))
    r = search_loop(paper_arm, start, SearchSettings(max_iterations=12))
    assert not r.success and r.message == "the loop collapsed (an axis or the area → 0)"


def test_a_fourier_search_of_64_harmonics_converges_holonomic_by_the_closed_form(paper_arm):
    """255 chart coordinates: the gradient's integrands carry harmonics up to 64 + the loop's own, which
    64 nodes alias; with enough nodes Newton converges, and ζ by the closed-form connection is zero."""
    from pipeline.run.stage_runs import comparison_too_large

    from arms import PAPER, closed_form

    fam, p = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2), 64)
    r = search_loop(paper_arm, fam.loop(p))
    assert r.success, r.message
    t = np.arange(2048) / 2048
    theta, tangent = r.loop.points(t), r.loop.plane_tangent(t)
    assert abs(np.mean([closed_form(PAPER, th)[0] @ tan for th, tan in zip(theta, tangent)])) <= 1e-9
    # its comparison by central differences (255 coordinates × 5000 steps) is not run, and says why
    steepest = SearchSettings(method="steepest-descent")
    assert "255 chart coordinates could take 2555000 ζ evaluations" in comparison_too_large(steepest, r.loop)
    two, q = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2), 2)
    assert comparison_too_large(steepest, two.loop(q)) is None
