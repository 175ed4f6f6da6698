"""Clearance against the independent model of loop-curve.md and against a contour-distance computation."""

import contourpy
import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.model.clearance import path_clearance
from pipeline.model.singularity import singularity_margin

from reference import loop_curve

#: (a, b, φ, clearance) from loop-curve.md (tests/data): an independent closed-form model, sign changes at 0.005 rad
LOOP_CURVE = [(r["a"], r["b"], r["phi"], r["clearance"]) for r in loop_curve() if r["clearance"] > 0.002]


def samples(loop, n=256):
    return loop.points(np.arange(n) / n)


@pytest.mark.parametrize("a, b, phi, reference", LOOP_CURVE)
def test_clearance_matches_the_independent_model(paper_arm, a, b, phi, reference):
    loop = EllipseLoop((1.75, -0.15), (0, 1), a, b, phi)
    assert path_clearance(paper_arm, samples(loop), (0, 1)) == pytest.approx(reference, abs=0.003)


@pytest.mark.parametrize("a, phi", [(0.30, -0.03523), (0.35, -0.03877), (0.4, -3.05)])
def test_loops_that_cross_the_singular_set_have_no_clearance(paper_arm, a, phi):
    loop = EllipseLoop((1.75, -0.15), (0, 1), a, 0.1 / a, phi)
    assert path_clearance(paper_arm, samples(loop), (0, 1)) == 0.0


@pytest.mark.parametrize(
    "start, a, b, phi",
    [((1.75, -0.15), 0.45, 0.22, -0.04), ((0.9, 0.4), 0.2, 0.1, 1.0), ((1.75, -0.15), 0.6, 0.167, -0.05)],
)
def test_clearance_is_the_distance_to_the_zero_contour(paper_arm, start, a, b, phi):
    """First-order estimate against the exact distance from the loop to det J_G = 0 traced by contourpy."""
    loop = EllipseLoop(start, (0, 1), a, b, phi)
    theta = samples(loop, 512)
    lo, hi = theta.min(axis=0) - 0.4, theta.max(axis=0) + 0.4
    x, y = np.linspace(lo[0], hi[0], 400), np.linspace(lo[1], hi[1], 400)
    tx, ty = np.meshgrid(x, y)
    det = singularity_margin(paper_arm.generalized_jacobian(np.stack([tx, ty], -1)))
    lines = contourpy.contour_generator(x, y, det, line_type=contourpy.LineType.Separate).lines(0.0)
    contour = np.vstack(lines)
    exact = np.min(np.linalg.norm(theta[:, None, :] - contour[None, :, :], axis=-1))
    estimate = path_clearance(paper_arm, samples(loop), (0, 1))
    assert 0 < exact < 0.35
    assert estimate == pytest.approx(exact, rel=0.05, abs=0.003)
