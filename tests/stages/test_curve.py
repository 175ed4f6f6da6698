"""The traced ζ = target set and the selection: loop-curve.md, the closed form, random arms, limits."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.errors import UrdfError
from pipeline.loops import EllipseLoop
from pipeline.loops.ellipse_set import trace_zeta_curve, wrap
from pipeline.loops.zeta import zeta_line
from pipeline.model.planar import PlanarArm
from pipeline.settings import SearchSettings, SimulationSettings
from pipeline.stages.search import search_loop
from pipeline.stages.selection import select_loop
from pipeline.stages.simulation import simulate_cycles

from arms import PAPER, ArmParameters, closed_form, planar_arms, write_urdf
from reference import main_branch

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)
#: the main branch of loop-curve.md: a → (φ, clearance), an independent closed-form model (tests/data)
MAIN_BRANCH = main_branch()


@pytest.fixture(scope="module")
def traced(paper_arm):
    first = search_loop(paper_arm, ELLIPSE_I)
    return first, trace_zeta_curve(paper_arm, ELLIPSE_I, SearchSettings(), [first.loop])


def test_the_traced_set_is_the_curve_of_loop_curve_md(paper_arm, traced):
    _, curve = traced
    main = [
        b
        for b in curve.branches
        if any(0.3 < p.a < 0.9 for p in b) and all(abs(p.phi) < 0.2 for p in b if 0.3 < p.a < 0.9)
    ]
    assert len(main) == 1
    branch = sorted((p for p in main[0] if 0.3 < p.a < 0.9), key=lambda p: p.a)
    a = np.array([p.a for p in branch])
    for a_ref, (phi_ref, clearance_ref) in MAIN_BRANCH.items():
        assert np.interp(a_ref, a, [p.phi for p in branch]) == pytest.approx(phi_ref, abs=2e-4)
        assert np.interp(a_ref, a, [p.clearance for p in branch]) == pytest.approx(clearance_ref, abs=0.006)
    # the mirror branch, φ ≈ −3.06, hugs the singular set everywhere
    mirror = [p for p in curve.points if abs(wrap(p.phi + 3.055)) < 0.05 and 0.3 < p.a < 0.8]
    assert len(mirror) >= 5 and all(p.clearance <= 0.002 for p in mirror)


def test_every_traced_loop_is_holonomic_and_keeps_the_area(paper_arm, traced):
    _, curve = traced
    lo, hi = curve.aspect
    for p in curve.points[::3]:
        loop = EllipseLoop((1.75, -0.15), (0, 1), p.a, p.b, p.phi)
        assert abs(zeta_line(paper_arm, loop, 512)) <= 1e-10  # independently, with 8× the nodes
        assert p.a * p.b == pytest.approx(0.1, rel=1e-12)
        assert lo * (1 - 1e-9) <= p.b / p.a <= hi * (1 + 1e-9)


def test_nearest_selects_a_safe_loop_nearer_than_the_notes(paper_arm, traced):
    first, curve = traced
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=SearchSettings())
    assert chosen.success and chosen.outcome == "safe"
    assert chosen.clearance >= 0.05 and chosen.check.within_limits and chosen.check.encloses_curvature_zero
    assert abs(zeta_line(paper_arm, chosen.loop, 512)) <= 1e-14  # polished to rounding
    # it is on the edge of the safe part: clearance 0.05, between the first root (0.016) and ellipse II (0.075)
    assert chosen.clearance == pytest.approx(0.05, abs=2e-4)
    assert first.loop.a < chosen.loop.a < 0.49696


def test_safest_selects_the_largest_clearance(paper_arm, traced):
    first, curve = traced
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=SearchSettings(select="safest"))
    assert chosen.success and chosen.clearance == pytest.approx(0.105, abs=0.004)  # loop-curve.md: 0.105 at a ≈ 0.65
    assert 0.58 < chosen.loop.a < 0.68


def test_first_is_the_methods_root(paper_arm, traced):
    first, curve = traced
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=SearchSettings(select="first"))
    assert chosen.loop == first.loop and chosen.clearance == pytest.approx(0.017, abs=0.003)


def test_a_reorientation_loop_turns_the_base_by_its_target(paper_arm):
    target = 1e-3
    s = SearchSettings(target_zeta=target)
    first = search_loop(paper_arm, ELLIPSE_I, s)
    assert first.success and abs(first.zeta - target) <= 1e-10
    curve = trace_zeta_curve(paper_arm, ELLIPSE_I, s, [first.loop])
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=s)
    assert chosen.success and chosen.clearance >= 0.05
    sim = simulate_cycles(paper_arm, chosen.loop, settings=SimulationSettings(cycles=5, samples_per_cycle=40))
    np.testing.assert_allclose(sim.theta0_change_per_cycle, target, rtol=0, atol=1e-10)


def test_traced_loops_that_leave_the_joint_limits_are_no_candidates(tmp_path):
    path = write_urdf(PAPER, tmp_path / "limited.urdf")
    path.write_text(path.read_text().replace('lower="-10" upper="10"', 'lower="-0.5" upper="0.3"'))  # both joints
    text = path.read_text()
    first_joint_end = text.index("</joint>")
    path.write_text(
        text[:first_joint_end].replace('lower="-0.5" upper="0.3"', 'lower="-10" upper="10"') + text[first_joint_end:]
    )  # joint 1 free, joint 2 in [−0.5, 0.3]
    arm = PlanarArm(path)
    assert arm.joint_limits.tolist() == [[-10.0, 10.0], [-0.5, 0.3]]
    first = search_loop(arm, ELLIPSE_I)
    curve = trace_zeta_curve(arm, ELLIPSE_I, SearchSettings(), [first.loop])
    outside = [p for p in curve.points if not p.within_limits]
    assert outside  # the set holds loops that leave [−0.5, 0.3] in θ2 ...
    for p in outside[:5]:
        theta2 = EllipseLoop((1.75, -0.15), (0, 1), p.a, p.b, p.phi).points(np.linspace(0, 1, 256))[:, 1]
        assert theta2.min() < -0.5 or theta2.max() > 0.3
    # where a branch passes out of the limits, the last loop inside them is traced: it touches the limit
    gaps = []
    for p in curve.points:
        if p.within_limits:
            theta2 = EllipseLoop((1.75, -0.15), (0, 1), p.a, p.b, p.phi).points(np.linspace(0, 1, 4096))[:, 1]
            gaps.append(min(theta2.min() + 0.5, 0.3 - theta2.max()))
    assert -1e-5 <= min(gaps) < 1e-3  # (to the resolution of the limit test's 1024 samples)
    chosen = select_loop(arm, ELLIPSE_I, first, curve, settings=SearchSettings(select="safest"))
    theta2 = chosen.loop.points(np.linspace(0, 1, 1000))[:, 1]
    assert chosen.success and theta2.min() >= -0.5 and theta2.max() <= 0.3  # ... and the selection avoids them


@pytest.mark.parametrize(
    "limit, message", [('lower="0.5" upper="-0.5"', "must be below upper"), ("", "a revolute joint needs <limit")]
)
def test_bad_joint_limits_are_urdf_errors(tmp_path, limit, message):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    text = path.read_text().replace(
        '<limit lower="-10" upper="10" effort="1" velocity="1"/>',
        f"<limit {limit} effort='1' velocity='1'/>" if limit else "",
        1,
    )
    path.write_text(text)
    with pytest.raises(UrdfError, match=message):
        PlanarArm(path)


def _closed_form_zeta(params: ArmParameters, loop: EllipseLoop, nodes: int = 48) -> float:
    t = np.arange(nodes) / nodes
    theta, tangent = loop.points(t), loop.plane_tangent(t)
    return float(np.mean([closed_form(params, th)[0] @ tan for th, tan in zip(theta, tangent)]))


def _closed_form_safe(params: ArmParameters, loop: EllipseLoop, samples: int = 128) -> bool:
    det = [np.linalg.det(closed_form(params, th)[1]) for th in loop.points(np.arange(samples) / samples)]
    return bool(min(np.abs(det)) > 1e-4 and (max(det) < 0 or min(det) > 0))


@pytest.mark.slow
@settings(max_examples=8, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    params=planar_arms(max_links=2),
    start=st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    a=st.floats(0.2, 0.45),
    b=st.floats(0.1, 0.3),
    phi=st.floats(-3, 3),
)
def test_random_arms_get_a_safe_loop_whenever_the_closed_form_finds_one(tmp_path, params, start, a, b, phi):
    """An independent scan with the closed-form model: rows of ln a, roots of ζ in φ, det J_G along each."""
    initial = EllipseLoop(start, (0, 1), a, b, phi)
    product = a * b
    safe_exists = False
    for u in np.linspace(0.5 * math.log(product / 10), 0.5 * math.log(product / 0.1), 6):
        grid = np.linspace(-math.pi, math.pi, 25)
        loops = [EllipseLoop(start, (0, 1), math.exp(u), product / math.exp(u), p) for p in grid]
        z = [_closed_form_zeta(params, loop, 24) for loop in loops]
        for j in range(len(grid) - 1):
            if z[j] * z[j + 1] < 0:
                lo, hi = grid[j], grid[j + 1]
                for _ in range(30):  # bisection on the closed-form ζ
                    mid = 0.5 * (lo + hi)
                    zm = _closed_form_zeta(params, EllipseLoop(start, (0, 1), math.exp(u), product / math.exp(u), mid))
                    zl = _closed_form_zeta(params, EllipseLoop(start, (0, 1), math.exp(u), product / math.exp(u), lo))
                    lo, hi = (mid, hi) if zl * zm > 0 else (lo, mid)
                root = EllipseLoop(start, (0, 1), math.exp(u), product / math.exp(u), 0.5 * (lo + hi))
                safe_exists = safe_exists or _closed_form_safe(params, root)
        if safe_exists:
            break
    if not safe_exists:
        return
    arm = PlanarArm(write_urdf(params, tmp_path / "random.urdf"))
    first = search_loop(arm, initial)
    curve = trace_zeta_curve(arm, initial, SearchSettings(), [first.loop] if first.success else [])
    chosen = select_loop(arm, initial, first, curve, settings=SearchSettings())
    assert chosen.runnable, chosen.message  # a loop clear of det J_G = 0: safe, or the clearest below the margin
    assert chosen.outcome == ("safe" if chosen.clearance >= 0.05 else "below_margin")
    assert isinstance(chosen.loop, EllipseLoop)
    assert abs(_closed_form_zeta(params, chosen.loop, 96)) <= 1e-9  # the closed form confirms: holonomic ...
    assert _closed_form_safe(params, chosen.loop, 256)  # ... and clear of det J_G = 0


def test_optimal_fourier_loops_are_clearer_than_any_ellipse(paper_arm):
    """Where no ellipse of Eq. (8) keeps 0.05 rad, the clearest two-harmonic Fourier loop does."""
    from pipeline.loops import FourierFamily

    r = math.sqrt(0.17)
    circle = EllipseLoop((1.75, -0.15), (0, 1), r, r, 0.0)
    curve = trace_zeta_curve(paper_arm, circle, SearchSettings())
    best_ellipse = max(p.clearance for p in curve.points)
    assert 0 < best_ellipse < 0.03  # every holonomic ellipse of this area comes close to det J_G = 0
    family, p = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (r, r, 0.0), 2)
    first = search_loop(paper_arm, family.loop(p))
    chosen = select_loop(paper_arm, family.loop(p), first, curve, settings=SearchSettings(select="optimal"))
    assert chosen.success and chosen.clearance > 0.07 and chosen.best_ellipse_clearance == best_ellipse
    assert abs(zeta_line(paper_arm, chosen.loop, 512)) <= 1e-12 and chosen.loop.area == pytest.approx(0.17 * math.pi)
    assert not chosen.check.crosses_singularity
    # a simple loop: every point of the plane is wound around 0 or 1 times (counted here by angle sums),
    # and the region wound once has the loop's signed area
    ring = chosen.loop.plane_points(np.arange(2048) / 2048)
    lo, hi = ring.min(axis=0) - 0.05, ring.max(axis=0) + 0.05
    x, y = np.meshgrid(np.linspace(lo[0], hi[0], 160), np.linspace(lo[1], hi[1], 160))
    d = ring[None, :, :] - np.stack([x.ravel(), y.ravel()], -1)[:, None, :]
    turn = np.angle(np.roll(d[..., 0] + 1j * d[..., 1], -1, axis=1) / (d[..., 0] + 1j * d[..., 1]))
    winding = np.rint(turn.sum(axis=1) / (2 * math.pi)).astype(int)
    assert set(winding.tolist()) == {0, 1}
    cell = (x[0, 1] - x[0, 0]) * (y[1, 0] - y[0, 0])
    assert winding.sum() * cell == pytest.approx(0.17 * math.pi, rel=0.03)


def test_an_unreachable_target_says_which_zeta_the_family_can_give(paper_arm):
    s = SearchSettings(target_zeta=0.5)
    first = search_loop(paper_arm, ELLIPSE_I, s)
    curve = trace_zeta_curve(paper_arm, ELLIPSE_I, s, [])
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=s)
    assert not first.success and not chosen.success and not curve.points
    lo, hi = curve.scan_zeta.min(), curve.scan_zeta.max()
    assert -0.05 < lo < 0 < hi < 0.05  # ellipse I's area gives |ζ| of a few 1e-2 rad at most
    assert "no loop of the ellipse family reaches ζ = 0.5 rad" in chosen.message and f"{hi:.3g}" in chosen.message


def test_the_scan_trace_samples_the_same_set(paper_arm, traced):
    """trace = "scan": every crossing is a holonomic loop of the family (ζ by the independent line
    integral of the loop object), on one of the branches the continuation follows, with the
    clearance the continuation gives there; the main branch of loop-curve.md among them."""
    from pipeline.loops.ellipse_set import ZetaSet

    _, curve = traced
    scan = trace_zeta_curve(paper_arm, ELLIPSE_I, SearchSettings(trace="scan"), [])
    points = scan.points
    assert len(points) >= 20 and len(scan.branches) == len(points)
    followed = np.array([[math.log(p.a), p.phi] for p in curve.points])
    for p in points:
        loop = EllipseLoop(ELLIPSE_I.start, ELLIPSE_I.plane, p.a, p.b, p.phi)
        assert abs(zeta_line(paper_arm, loop)) <= 1e-10
        assert p.a * p.b == pytest.approx(0.1, rel=1e-12)
        gap = np.hypot(followed[:, 0] - math.log(p.a), np.angle(np.exp(1j * (followed[:, 1] - p.phi))))
        assert gap.min() < 0.1  # the continuation steps by at most 0.08; the branches lie ~3 rad apart
    on_main = [p for p in points if abs(p.phi + 0.045) < 0.02 and 0.42 <= p.a <= 0.78]
    assert on_main
    for p in on_main:
        near = min(MAIN_BRANCH, key=lambda a: abs(a - p.a))
        if abs(near - p.a) < 0.01:
            assert p.phi == pytest.approx(MAIN_BRANCH[near][0], abs=2e-3)
    zset = ZetaSet(paper_arm, ELLIPSE_I, SearchSettings())
    xs = np.array([[math.log(p.a), p.phi] for p in points[:5]] + [[-0.7, 0.3], [-1.2, 2.0]])
    direct = [zeta_line(paper_arm, zset.loop(x)) for x in xs]
    np.testing.assert_allclose(zset.residuals(xs), direct, rtol=0, atol=1e-16)


def _contour_distance(params: ArmParameters, rings: list[np.ndarray], step: float = 0.004) -> list[float]:
    """The distance [rad] from each ring (S, 2) to det J_G = 0 of the closed-form model, traced by contourpy
    on one grid around all the rings."""
    import contourpy

    every = np.vstack(rings)
    lo, hi = every.min(axis=0) - 0.15, every.max(axis=0) + 0.15
    x, y = np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step)
    det = np.array([[np.linalg.det(closed_form(params, (xi, yj))[1]) for xi in x] for yj in y])
    lines = contourpy.contour_generator(x, y, det, line_type=contourpy.LineType.Separate).lines(0.0)
    contour = np.vstack(lines)
    return [float(np.min(np.linalg.norm(r[:, None, :] - contour[None, :, :], axis=-1))) for r in rings]


@pytest.mark.slow
def test_safest_reaches_the_edge_of_the_aspect_box(paper_arm):
    """With b/a ≥ 0.5 the main branch's clearance still grows at the bound (it peaks near a = 0.65,
    loop-curve.md): the safest loop is the one *on* the bound, as a dense scan of the closed form says."""
    from scipy.optimize import brentq

    s = SearchSettings(select="safest", aspect=(0.5, 10.0))
    first = search_loop(paper_arm, ELLIPSE_I, s)
    curve = trace_zeta_curve(paper_arm, ELLIPSE_I, s, [first.loop])
    chosen = select_loop(paper_arm, ELLIPSE_I, first, curve, settings=s)
    a_edge = math.sqrt(0.1 / 0.5)
    assert chosen.loop.a == pytest.approx(a_edge, rel=1e-9) and chosen.loop.b / chosen.loop.a == pytest.approx(0.5)
    assert abs(_closed_form_zeta(PAPER, chosen.loop, 96)) <= 1e-9
    # the dense scan: the main branch's roots of the closed-form ζ for a up to the bound, and their distance
    # from the closed-form det J_G = 0
    scan = []
    for a in np.linspace(0.40, a_edge, 8):
        phi = brentq(
            lambda f, a=a: _closed_form_zeta(PAPER, EllipseLoop(ELLIPSE_I.start, (0, 1), a, 0.1 / a, f)), -0.1, 0
        )
        scan.append(EllipseLoop(ELLIPSE_I.start, (0, 1), a, 0.1 / a, phi))
    rings = [loop.plane_points(np.arange(512) / 512) for loop in [*scan, chosen.loop]]
    *distances, chosen_distance = _contour_distance(PAPER, rings)
    assert int(np.argmax(distances)) == len(scan) - 1  # the clearest loop of the scan is the one on the bound
    assert chosen.loop.phi == pytest.approx(scan[-1].phi, abs=1e-6)
    assert chosen.clearance == pytest.approx(chosen_distance, abs=0.003)
    assert chosen.clearance >= max(distances) - 0.003


def test_the_batched_refinement_finds_each_edges_root():
    """refine_crossings on f(x) = x₀² + x₁ − c (its zero set the parabola x₁ = c − x₀²): edges through
    chosen points of it end there to within the tolerance of f, an edge with no sign change is NaN,
    shared ends are evaluated once, and the Anderson–Björck steps take fewer evaluations than
    Illinois's on the same edges (the Illinois iteration written out here)."""
    from pipeline.loops.ellipse_set import refine_crossings

    rng = np.random.default_rng(11)
    count, tol, c = 300, 1e-10, 0.7
    root = np.column_stack([rng.uniform(-1, 1, count), np.zeros(count)])
    root[:, 1] = c - root[:, 0] ** 2
    turn = rng.uniform(-0.3, 0.3, count)  # within 0.3 rad of ∂/∂x₁: f is monotone along the edge
    step = rng.uniform(0.02, 0.1, count)[:, None] * np.column_stack([np.sin(turn), np.cos(turn)])
    at = rng.uniform(0.1, 0.9, count)
    x0, x1 = root - at[:, None] * step, root + (1 - at[:, None]) * step
    x0[-20:, 1] += 5.0  # no sign change: f > 0 at both ends
    x1[-20:, 1] += 5.0
    x0[1], x0[2] = x0[0], x0[0]  # an end shared by neighbouring edges (no longer through their roots)

    def f(xs):
        return xs[:, 0] ** 2 + xs[:, 1] - c

    calls = []

    def residuals(rows, xs):
        calls.append(len(rows))
        return f(xs)

    x, r = refine_crossings(residuals, x0, x1, tol)
    lo, hi = f(x0), f(x1)
    bracket = lo * hi < 0
    assert calls[0] == 2 * count - 2  # the shared ends once each
    assert np.all(np.isnan(x[~bracket])) and not bracket[-20:].any() and bracket[3:-20].all()
    assert np.all(np.abs(r[bracket]) <= tol)
    k = np.arange(3, count - 20)  # through a chosen root: the point is that root, to tol / |∂f/∂s|
    slope = np.abs(np.sum(np.column_stack([2 * root[k, 0], np.ones(len(k))]) * step[k], axis=1))
    assert np.all(np.hypot(*(x[k] - root[k]).T) / np.hypot(*step[k].T) <= 2 * tol / slope)

    def illinois():  # the same bracketing, l's value halved where the side of h is kept
        a, b, fa, fb = np.zeros(count), np.ones(count), lo.copy(), hi.copy()
        live, evaluations, dx = bracket.copy(), 0, x1 - x0
        for _ in range(40):
            i = np.flatnonzero(live)
            if not i.size:
                return evaluations
            new = b[i] - fb[i] * (b[i] - a[i]) / (fb[i] - fa[i])
            fn = f(x0[i] + new[:, None] * dx[i])
            evaluations += i.size
            crossed = fn * fb[i] < 0
            a[i], fa[i] = np.where(crossed, b[i], a[i]), np.where(crossed, fb[i], 0.5 * fa[i])
            b[i], fb[i] = new, fn
            live[i] = np.abs(fn) > tol
        return evaluations

    assert sum(calls[1:]) < illinois()


def test_a_wide_aspect_box_whose_scan_misjudges_a_sign_is_traced_without_a_false_crossing(paper_arm):
    """b/a in [500, 1000]: the scan's coarse quadrature sees sign changes that the full one does not; the
    trace skips them (no Brent bracket is forced) and every loop it keeps is holonomic by the closed form."""
    s = SearchSettings(trace="follow", aspect=(500.0, 1000.0))
    curve = trace_zeta_curve(paper_arm, ELLIPSE_I, s)
    points = [p for branch in curve.branches for p in branch]
    assert points
    for p in points[:: max(1, len(points) // 12)]:
        loop = EllipseLoop(ELLIPSE_I.start, (0, 1), p.a, p.b, p.phi)
        assert 500 * (1 - 1e-9) <= p.b / p.a <= 1000 * (1 + 1e-9)
        assert abs(_closed_form_zeta(PAPER, loop, 4096)) <= 1e-7


def _winds_once(loop, grid: int = 160) -> bool:
    """Whether every point of the plane is wound around 0 or 1 times by ``loop`` (angle sums on a grid): simple."""
    ring = loop.plane_points(np.arange(2048) / 2048)
    lo, hi = ring.min(axis=0) - 0.05, ring.max(axis=0) + 0.05
    x, y = np.meshgrid(np.linspace(lo[0], hi[0], grid), np.linspace(lo[1], hi[1], grid))
    d = ring[None, :, :] - np.stack([x.ravel(), y.ravel()], -1)[:, None, :]
    turn = np.angle(np.roll(d[..., 0] + 1j * d[..., 1], -1, axis=1) / (d[..., 0] + 1j * d[..., 1]))
    winding = np.rint(turn.sum(axis=1) / (2 * math.pi)).astype(int)
    return set(winding.tolist()) <= {0, 1} or set(winding.tolist()) <= {0, -1}


@pytest.mark.slow
def test_no_other_optimizer_finds_a_simple_loop_clearer_than_the_optimal_selection(paper_arm):
    """paper_fourier.toml's family and area (two harmonics, ellipse I's area): a derivative-free optimizer
    (COBYLA, not the selection's SLSQP), from starts of its own (traced ellipses the selection does not start
    from, and random points about its optimum), finds no simple loop at ζ = 0 within the limits that keeps more
    than 1e-3 rad more than the selection's. Simple is judged here by winding numbers."""
    from scipy.optimize import minimize

    from pipeline.loops import FourierFamily
    from pipeline.loops.zeta import zeta_line
    from pipeline.stages.search import check_loop

    family, p = FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2), 2)
    start = family.loop(p)
    first = search_loop(paper_arm, start)
    curve = trace_zeta_curve(paper_arm, ELLIPSE_I, SearchSettings())
    chosen = select_loop(paper_arm, start, first, curve, settings=SearchSettings(select="optimal"))
    assert chosen.success and _winds_once(chosen.loop)

    rng = np.random.default_rng(5)
    around = family.chart(np.array(chosen.loop.params), "log")
    starts = [(around, around.x0 + rng.normal(0, 0.15, around.x0.size)) for _ in range(3)]
    for q in [q for q in curve.points if q.clearance > 0][1::3]:  # not the selection's seven
        chart = family.chart(np.array(family.holds(curve.loop_of(q))), "log")
        starts.append((chart, chart.x0))
    found = []
    for chart, x0 in starts:

        def at(x, chart=chart):
            return family.loop(chart.params(x)) if chart.valid(x) else None

        def clearance(x):
            loop = at(x)
            return check_loop(paper_arm, loop).clearance if loop is not None else -1.0

        def zeta(x):
            loop = at(x)
            return zeta_line(paper_arm, loop, 256) if loop is not None else 1.0

        result = minimize(
            lambda x: -clearance(x),
            x0,
            method="COBYLA",
            constraints=[{"type": "ineq", "fun": lambda x: 1e-7 - abs(zeta(x))}],
            options={"maxiter": 400, "rhobeg": 0.05},
        )
        loop = at(result.x)
        if loop is not None and abs(zeta(result.x)) <= 1e-6 and _winds_once(loop):
            check = check_loop(paper_arm, loop)
            if check.within_limits and not check.crosses_singularity:
                found.append(check.clearance)
    assert len(found) >= 3  # simple holonomic loops to compare with
    assert max(found) <= chosen.clearance + 1e-3, (found, chosen.clearance)
