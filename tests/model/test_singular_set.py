"""The clearance as a distance: against the contours of the closed-form det J_G, the note's loop curve from an
independent model, a critical point of det J_G (where the first-order estimate is meaningless), and a plane
that holds no singular configuration at all."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial import cKDTree

from pipeline.loops import EllipseLoop
from pipeline.model.planar import PlanarArm
from pipeline.model.singular_set import SingularSet, loop_clearances, point_clearances

from arms import PAPER, closed_form, write_urdf
from reference import main_branch
from specs import ROOT

START = (1.75, -0.15)


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return PlanarArm(write_urdf(PAPER, tmp_path_factory.mktemp("arm") / "paper.urdf"))


def closed_det(theta: np.ndarray) -> np.ndarray:
    """det J_G (...) of the paper's arm at joint angles (..., 2), by the closed form (no Pinocchio)."""
    flat = theta.reshape(-1, 2)
    return np.array([np.linalg.det(closed_form(PAPER, t)[1]) for t in flat]).reshape(theta.shape[:-1])


def contour(centre: np.ndarray, half: float, step: float) -> np.ndarray:
    """Points of det J_G = 0 (K, 2) within ``half`` of ``centre``: the closed form on a grid of ``step``, each
    sign change of a grid edge located by the secant through its ends (O(step²) off the curve)."""
    axis = np.arange(-half, half + step / 2, step)
    grid = np.stack(np.meshgrid(centre[0] + axis, centre[1] + axis, indexing="ij"), -1)
    det = closed_det(grid)
    found = []
    for shift in ((1, 0), (0, 1)):
        a, b = det[: det.shape[0] - shift[0], : det.shape[1] - shift[1]], det[shift[0] :, shift[1] :]
        pa = grid[: det.shape[0] - shift[0], : det.shape[1] - shift[1]]
        pb = grid[shift[0] :, shift[1] :]
        cross = np.sign(a) != np.sign(b)
        w = (a / (a - b))[cross][:, None]
        found.append(pa[cross] + w * (pb[cross] - pa[cross]))
    return np.concatenate(found)


def test_the_clearance_of_a_loop_is_its_distance_to_the_closed_forms_contour(paper):
    """Three loops through the note's start, near and far from det J_G = 0: the distance from the loop (8192
    samples) to the closed form's zero contour (a 0.0005 rad grid around the foot) equals the clearance to 1e-6
    rad (the contour's own error), the foot found is singular by the closed form (|det J_G| ≤ 1e-13), and the
    loop's point nearest to it looks at it along the closed form's gradient (to 1e-9 in the cosine)."""
    loops = [EllipseLoop(START, (0, 1), a, b, phi) for a, b, phi in ((0.4, 0.25, -0.04), (0.5, 0.2, -0.045))]
    loops.append(EllipseLoop(START, (0, 1), 0.2, 0.1, 1.0))
    zset = SingularSet.of(paper, (0, 1), loops[0].start)
    found = zset.loop_distances(loops)
    for loop, d, foot in zip(loops, found.distance, found.foot):
        assert 0.0 < d < math.pi * math.sqrt(2)
        t = np.arange(8192) / 8192
        points = loop.plane_points(t)
        ref = cKDTree(contour(foot, 0.04, 0.0005)).query(points)[0].min()
        assert d == pytest.approx(ref, abs=1e-6)
        assert abs(closed_det(foot[None])[0]) <= 1e-13
        k = np.argmin(np.linalg.norm(points - foot, axis=1))
        nearest = minimize_scalar(
            lambda s, loop=loop, foot=foot: np.linalg.norm(loop.plane_points(np.array([s]))[0] - foot),
            bounds=(t[k] - 1 / 8192, t[k] + 1 / 8192),
            method="bounded",
            options={"xatol": 1e-14},
        )
        offset = loop.plane_points(np.array([nearest.x]))[0] - foot
        assert np.linalg.norm(offset) == pytest.approx(d, abs=1e-10)
        h = 1e-20
        gradient = np.array([closed_det(foot + 1j * h * e).imag / h for e in np.eye(2)])
        cosine = abs(offset @ gradient) / np.linalg.norm(offset) / np.linalg.norm(gradient)
        assert cosine == pytest.approx(1.0, abs=1e-9)


def test_the_note_curves_loops_have_the_independent_models_clearances(paper):
    """loop-curve.md's main branch: the clearance of each holonomic loop (an independent model's distance to
    the sign changes of det J_G on a 0.005 rad grid, given to 0.001 rad) within 0.001 rad (0.0004 found)."""
    branch = main_branch()
    loops = [EllipseLoop(START, (0, 1), a, 0.1 / a, phi) for a, (phi, _) in branch.items()]
    got = loop_clearances(paper, loops, [False] * len(loops))
    for (a, (_, ref)), d in zip(branch.items(), got):
        assert d == pytest.approx(ref, abs=0.001), a


def test_the_same_loop_gets_the_same_clearance_however_it_is_sampled(paper):
    """The loop's distance is its curve's: below the smallest exact distance of 4096 samples by their spacing's
    order at most, never above it, and the same for the loop met as a traced point or as a converged one."""
    loop = EllipseLoop(START, (0, 1), 0.43877, 0.1 / 0.43877, -0.0405)
    zset = SingularSet.of(paper, (0, 1), loop.start)
    d = zset.loop_distances([loop]).distance[0]
    sampled = zset.nearest(loop.plane_points(np.arange(4096) / 4096)).distance.min()
    assert d <= sampled <= d + 1e-7
    again = loop_clearances(paper, [loop, loop], [False, False])
    assert again[0] == again[1] == d


def test_where_the_margin_has_a_critical_point_the_distance_is_still_the_contours(paper):
    """At a critical point of det J_G (∇ det J_G = 0, found by scipy on the closed form) the first-order
    |m|/|∇m| is unbounded; the clearance is the distance to the closed form's contour."""
    objective = lambda z: float(np.sum(np.array([closed_det(z + 1j * 1e-20 * e).imag / 1e-20 for e in np.eye(2)]) ** 2))
    best = min(
        (
            minimize(objective, np.array(z0), method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-30})
            for z0 in ((0.0, 0.5), (3.0, 0.5), (1.5, 2.5), (0.0, -2.5))
        ),
        key=lambda r: r.fun,
    )
    critical = best.x
    assert best.fun < 1e-16 and abs(closed_det(critical[None])[0]) > 1e-6
    theta = np.array([critical[0], critical[1]])
    d = point_clearances(paper, theta[None], (0, 1), closed_det(critical[None]))[0]
    coarse = contour(np.zeros(2), math.pi, 0.02)  # the whole torus, then a fine window where it comes nearest
    offsets = coarse - critical
    offsets -= 2 * math.pi * np.round(offsets / (2 * math.pi))
    near = critical + offsets[np.argmin(np.linalg.norm(offsets, axis=1))]
    ref = np.linalg.norm(contour(near, 0.03, 0.0005) - critical, axis=1).min()
    assert d == pytest.approx(ref, abs=1e-6)
    assert d <= math.pi * math.sqrt(2)


def test_a_plane_without_singular_configurations_has_no_clearance():
    """The dual arm's loop plane (one shoulder of each arm, four J_G rows on four joints): σ_min(J_G) stays above
    0.01 m/rad there (a 120 × 120 grid of the torus, then scipy's minimum from its five lowest points), so no
    configuration of it is singular: no distance, the reason in words, and the spec's loop is safe with a null
    clearance in results.json."""
    from pipeline.run.experiment import build, run_stages
    from pipeline.run.spec import load_spec
    from pipeline.serialize import to_json

    arm = PlanarArm(ROOT / "robots" / "dual_arm.urdf", end_effector=["right_tool", "left_tool"])
    start = np.array([0.0, 1.0, 0.3, -1.0])
    plane = (0, 2)

    def sigma(z):
        theta = np.broadcast_to(start, np.shape(z)[:-1] + (4,)).copy()
        theta[..., 0], theta[..., 2] = z[..., 0], z[..., 1]
        return np.linalg.svd(arm.generalized_jacobian(theta), compute_uv=False)[..., -1]

    axis = np.linspace(-math.pi, math.pi, 120, endpoint=False)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
    values = sigma(grid)
    lowest = min(minimize(lambda z: float(sigma(z)), grid[k], method="Nelder-Mead").fun for k in np.argsort(values)[:5])
    assert lowest > 0.01

    zset = SingularSet.of(arm, plane, start)
    assert zset.empty and "holds no singular configuration" in zset.reason
    res = build(load_spec(ROOT / "experiments" / "dual_arm.toml"))
    run_stages(res, progress=lambda _: None, only=("search",))
    selection = res.search.selection
    assert selection.outcome == "safe" and math.isinf(selection.clearance)
    doc = to_json(res.search)
    assert doc["converged"]["clearance"] is None and doc["start_clearance"] is None
    assert "no singular configuration" in selection.summary
