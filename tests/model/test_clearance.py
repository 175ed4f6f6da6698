"""The crossing test of sampled loops (a loop that meets or crosses det J_G = 0 has no clearance), with and
without the plane's margin table; the clearance itself is tested in test_singular_set.py."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop

from shapes import random_ellipses


@pytest.mark.parametrize("a, phi", [(0.30, -0.03523), (0.35, -0.03877), (0.4, -3.05)])
def test_loops_that_cross_the_singular_set_have_no_clearance(paper_arm, a, phi):
    """loop-curve.md's loops that touch or cross det J_G = 0 (its clearances ≤ 0.002): clearance 0."""
    from pipeline.stages.search import check_loop

    check = check_loop(paper_arm, EllipseLoop((1.75, -0.15), (0, 1), a, 0.1 / a, phi))
    assert check.crosses_singularity and check.clearance == 0.0


ARMS = {
    "paper_2link": ("paper_2link.urdf", None, (0, 1), (0.0, 0.0)),
    "dual_arm": ("dual_arm.urdf", ["right_tool", "left_tool"], (0, 2), (0.0, 0.3, 0.0, -0.5)),
}


def _arm(name):
    from pipeline.model.planar import PlanarArm

    from specs import ROOT

    urdf, tools, plane, start = ARMS[name]
    arm = PlanarArm(ROOT / "robots" / urdf) if tools is None else PlanarArm(ROOT / "robots" / urdf, tools)
    return arm, plane, start


@pytest.mark.parametrize("size", [32, 512])
@pytest.mark.parametrize("name", ["paper_2link", "dual_arm"])
def test_crossings_from_the_margin_table_are_the_models(name, size):
    """The margin's table (det J_G within its bound) decides the loops that surely cross the singular set
    or surely keep clear of it, and where their smallest margin can be; the model the rest: every crossing
    and smallest margin is the model's at every sample, on loops of both kinds the table decides; with a
    coarse table (32², a wide band), on many loops the table cannot decide too."""
    from pipeline.loops.family import points_of
    from pipeline.model.clearance import path_margins
    from pipeline.model.singularity import SINGULAR_THRESHOLD, crossings, singularity_margin
    from pipeline.plane_tables.table import PlaneTable

    arm, plane, start = _arm(name)
    if name == "dual_arm":
        plane = (0, 1)  # the right arm's two joints: its elbow's singular set crosses this plane
    table = PlaneTable(arm, start, plane, "margin", size=size)
    loops = random_ellipses(start, plane, 200, seed=12)
    theta = points_of(loops, np.arange(64) / 64)

    def margins_of(theta):
        return singularity_margin(arm.generalized_jacobian(theta.reshape(-1, arm.n))).reshape(theta.shape[:2])

    def same(theta):
        margins = margins_of(theta)
        got = path_margins(arm, theta, plane, table, least=True)
        np.testing.assert_array_equal(got.crosses, crossings(margins))
        np.testing.assert_array_equal(got.least, np.abs(margins).min(axis=1))
        np.testing.assert_array_equal(path_margins(arm, theta, plane, table).crosses, crossings(margins))
        return crossings(margins)

    crossed = same(theta)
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
        return crossings(margins_of(points_of([loop], np.arange(64) / 64)))[0]

    grazing = []
    for loop in [loop for loop, c in zip(loops, crossed) if c][:25]:
        low, high = 0.0, 1.0
        if crosses(shrunk(loop, 1e-3)):
            continue  # a start on the singular set
        for _ in range(30):
            mid = 0.5 * (low + high)
            low, high = (low, mid) if crosses(shrunk(loop, mid)) else (mid, high)
        grazing += [shrunk(loop, low * (1 - 1e-6)), shrunk(loop, high * (1 + 1e-6))]
    assert len(grazing) > 20
    same(points_of(grazing, np.arange(64) / 64))
