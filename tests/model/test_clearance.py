"""Clearance against the independent model of loop-curve.md and against a contour-distance computation."""

import contourpy
import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.model.clearance import path_clearance
from pipeline.model.singularity import singularity_margin

from reference import loop_curve
from shapes import random_ellipses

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


ARMS = {
    "paper_2link": ("paper_2link.urdf", None, (0, 1), (0.0, 0.0)),
    "three_link": ("three_link.urdf", None, (0, 1), (0.0, 0.0, 0.7)),  # σ_min: J_G is 2 × 3
    "dual_arm": ("dual_arm.urdf", ["right_tool", "left_tool"], (0, 2), (0.0, 0.3, 0.0, -0.5)),
}


def _arm(name):
    from pipeline.model.planar import PlanarArm

    from specs import ROOT

    urdf, tools, plane, start = ARMS[name]
    arm = PlanarArm(ROOT / "robots" / urdf) if tools is None else PlanarArm(ROOT / "robots" / urdf, tools)
    return arm, plane, start


@pytest.mark.parametrize("name", ARMS)
def test_the_gradient_bound_holds_over_the_plane(name):
    """G ≥ |∇m| at random points of the torus, ∇m by central differences of the margin written here."""
    from pipeline.plane_tables.gradient_bound import MarginGradientBound

    arm, (p, q), start = _arm(name)
    bound = MarginGradientBound(arm, start, (p, q))
    points = np.random.default_rng(5).uniform(-4, 4, (40000, 2))
    theta = np.tile(np.asarray(start, float), (len(points), 1))
    theta[:, p], theta[:, q] = points[:, 0], points[:, 1]
    h = 1e-5
    grad = []
    for joint in (p, q):
        up, down = theta.copy(), theta.copy()
        up[:, joint] += h
        down[:, joint] -= h
        m_up = singularity_margin(arm.generalized_jacobian(up))
        m_down = singularity_margin(arm.generalized_jacobian(down))
        grad.append((m_up - m_down) / (2 * h))
    assert np.all(np.hypot(*grad) <= bound(points))


@pytest.mark.parametrize("name", ARMS)
def test_pruned_clearances_are_the_full_ones(name):
    """The bound only leaves out samples that cannot be nearest: every clearance is the same number."""
    from pipeline.loops.family import points_of
    from pipeline.model.clearance import clearances
    from pipeline.plane_tables.gradient_bound import MarginGradientBound

    arm, plane, start = _arm(name)
    loops = random_ellipses(start, plane, 150, seed=6)
    theta = points_of(loops, np.arange(256) / 256)
    full_margins, full = clearances(arm, theta, plane)
    margins, pruned = clearances(arm, theta, plane, MarginGradientBound(arm, start, plane))
    assert np.count_nonzero(full) > 20  # enough loops off the singular set to prune
    np.testing.assert_array_equal(margins, full_margins)
    np.testing.assert_array_equal(pruned, full)


@pytest.mark.parametrize("size", [32, 512])
@pytest.mark.parametrize("name", ["paper_2link", "dual_arm"])
def test_clearances_from_the_margin_table_are_the_full_ones(name, size):
    """The margin's table (det J_G within its bound) decides the loops that surely cross the singular set
    and the samples that cannot be nearest; the model the rest: every clearance is the same number, on
    loops of both kinds the table decides; with a coarse table (32², a wide band), on many loops
    the table cannot decide too."""
    from pipeline.loops.family import points_of
    from pipeline.model.clearance import clearances, path_margins
    from pipeline.model.singularity import SINGULAR_THRESHOLD, crossings
    from pipeline.plane_tables.gradient_bound import MarginGradientBound
    from pipeline.plane_tables.table import PlaneTable

    arm, plane, start = _arm(name)
    if name == "dual_arm":
        plane = (0, 1)  # the right arm's two joints: its elbow's singular set crosses this plane
    table = PlaneTable(arm, start, plane, "margin", size=size)
    loops = random_ellipses(start, plane, 200, seed=12)
    theta = points_of(loops, np.arange(64) / 64)
    bound = MarginGradientBound(arm, start, plane)

    def same(theta):
        margins, full = clearances(arm, theta, plane)
        got = path_margins(arm, theta, plane, table, bound=bound, least=True)
        np.testing.assert_array_equal(got.clearance, full)
        np.testing.assert_array_equal(got.crosses, crossings(margins))
        np.testing.assert_array_equal(got.least, np.abs(margins).min(axis=1))
        np.testing.assert_array_equal(path_margins(arm, theta, plane, table, bound=bound).clearance, full)
        return full

    full = same(theta)
    m = table(theta[..., list(plane)])
    surely_crossing = (np.any(m > table.bound, 1) & np.any(m < -table.bound, 1)) | (
        np.abs(m).min(1) + table.bound < SINGULAR_THRESHOLD
    )
    surely_clear = (np.abs(m).min(1) - table.bound >= SINGULAR_THRESHOLD) & (
        np.all(m > table.bound, 1) | np.all(m < -table.bound, 1)
    )
    assert surely_crossing.sum() > 20 and surely_clear.sum() > 20
    assert size == 512 or (~surely_crossing & ~surely_clear).sum() > 10
    # loops that graze the singular set: crossing ellipses shrunk about their start (bisection on the
    # scale of both axes) until they just touch it, then just inside and just outside that scale
    from pipeline.loops import EllipseLoop

    def shrunk(loop, scale):
        return EllipseLoop(loop.start, loop.plane, loop.a * scale, loop.b * scale, loop.phi)

    def crosses(loop):
        return crossings(clearances(arm, points_of([loop], np.arange(64) / 64), plane)[0])[0]

    grazing = []
    for loop in [loop for loop, c in zip(loops, full) if c == 0][:25]:
        low, high = 0.0, 1.0
        if crosses(shrunk(loop, 1e-3)):
            continue  # a start on the singular set
        for _ in range(30):
            mid = 0.5 * (low + high)
            low, high = (low, mid) if crosses(shrunk(loop, mid)) else (mid, high)
        grazing += [shrunk(loop, low * (1 - 1e-6)), shrunk(loop, high * (1 + 1e-6))]
    assert len(grazing) > 20
    same(points_of(grazing, np.arange(64) / 64))
