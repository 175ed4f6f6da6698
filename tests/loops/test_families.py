"""Loop families against closed forms written here: Eq. (8), areas, moments, derivatives, charts."""

import numpy as np
import pytest
from matplotlib.path import Path as PolygonPath

from pipeline.loops import FAMILIES, EllipseFamily, EllipseLoop, FourierFamily

from shapes import START, kidney

T = np.linspace(0.0, 1.0, 37)


def eq8(t, a, b, phi, start=START):
    """Eq. (8) as printed in the note."""
    t1 = start[0] + a * np.cos(phi) * (np.cos(2 * np.pi * t) - 1) - b * np.sin(phi) * np.sin(2 * np.pi * t)
    t2 = start[1] + a * np.sin(phi) * (np.cos(2 * np.pi * t) - 1) + b * np.cos(phi) * np.sin(2 * np.pi * t)
    return np.stack([t1, t2], -1)


def shoelace(points):
    x, y = points[:, 0], points[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def loops():
    ellipse = EllipseLoop(START, (0, 1), 0.4, 0.25, 0.2)
    fam, p = kidney()
    return [ellipse, fam.loop(p)]


def test_the_ellipse_is_eq_8():
    loop = EllipseLoop(START, (0, 1), 0.4, 0.25, 0.2)
    np.testing.assert_allclose(loop.plane_points(T), eq8(T, 0.4, 0.25, 0.2), atol=1e-15)
    h = 1e-6
    np.testing.assert_allclose(
        loop.plane_tangent(T), (eq8(T + h, 0.4, 0.25, 0.2) - eq8(T - h, 0.4, 0.25, 0.2)) / (2 * h), atol=1e-8
    )


def test_fourier_at_one_harmonic_holds_the_ellipse():
    fam, p = FourierFamily.from_ellipse(START, (0, 1), (0.4, 0.25, 0.2), 2)
    loop = fam.loop(p)
    np.testing.assert_allclose(loop.plane_points(T), eq8(T, 0.4, 0.25, 0.2), atol=1e-15)
    assert loop.area == pytest.approx(np.pi * 0.4 * 0.25, rel=1e-14)


@pytest.mark.parametrize("loop", loops(), ids=["ellipse", "kidney"])
def test_loops_pass_the_start_and_their_area_is_the_shoelace(loop):
    np.testing.assert_allclose(loop.plane_points(np.array([0.0, 1.0])), [START, START], atol=1e-15)
    dense = loop.plane_points(np.arange(20000) / 20000)
    assert loop.area == pytest.approx(shoelace(dense), rel=1e-7)


@pytest.mark.parametrize("loop", loops(), ids=["ellipse", "kidney"])
def test_single_sample_path_is_the_batched_path(loop):
    for t in (0.0, 0.13, 0.5, 0.77, 1.31):
        theta, tangent = loop.at(t)
        np.testing.assert_allclose(theta, loop.points(t), atol=1e-15)
        np.testing.assert_allclose(tangent, loop.tangent(t), atol=1e-14)


def test_surface_rule_integrates_moments_of_an_ellipse_exactly():
    a, b, phi = 0.4, 0.25, 0.2
    loop = EllipseLoop(START, (0, 1), a, b, phi)
    points, weights = loop.surface_quadrature()
    x = points[..., 0]
    c = loop.center[0]
    # ∫ x² dA over an ellipse of centre c: πab (c² + (a² cos²φ + b² sin²φ) / 4)
    exact = np.pi * a * b * (c**2 + (a**2 * np.cos(phi) ** 2 + b**2 * np.sin(phi) ** 2) / 4)
    assert np.sum(weights) == pytest.approx(np.pi * a * b, rel=1e-14)
    assert np.sum(weights * x**2) == pytest.approx(exact, rel=1e-13)


def test_surface_rule_holds_for_a_loop_that_is_not_star_shaped():
    fam, p = kidney()
    loop = fam.loop(p)
    points, weights = loop.surface_quadrature((24, 256))
    # ∫ sin(x) y dA by Green's theorem, ∮ −cos(x) y dy, on a dense boundary: an independent route
    t = np.arange(40000) / 40000
    xy, tan = loop.plane_points(t), loop.plane_tangent(t)
    green = np.mean(-np.cos(xy[:, 0]) * xy[:, 1] * tan[:, 1])
    assert np.sum(weights * np.sin(points[..., 0]) * points[..., 1]) == pytest.approx(green, rel=1e-10)


def test_interior_points_lie_inside_a_non_convex_loop():
    fam, p = kidney()
    loop = fam.loop(p)
    boundary = loop.plane_points(np.arange(2000) / 2000)
    inside = loop.interior_points()[:-64]  # the lattice part (the last 64 are boundary samples)
    assert len(inside) > 20
    assert PolygonPath(boundary).contains_points(inside).all()


def _strictly_inside(polygon, points):
    """Points strictly inside a convex polygon, by the side of every edge (written here)."""
    edge = np.roll(polygon, -1, axis=0) - polygon
    side = np.array([[e[0] * (p[1] - v[1]) - e[1] * (p[0] - v[0]) for e, v in zip(edge, polygon)] for p in points])
    return np.all(side > 0, axis=1) | np.all(side < 0, axis=1)


@pytest.mark.parametrize("orientation", [1, -1], ids=["left", "right"])
def test_convex_inside_is_the_side_of_every_edge_on_edges_and_vertices(orientation):
    """The row intervals decide most points; points on an edge, at a vertex or a rounding away from
    an edge must come out as the side test of every edge says (strictly inside only)."""
    from pipeline.loops.family import _convex_inside

    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])[::orientation]
    rows = np.array([0.0, 0.25, 0.5, 1.0, 1.0 + 1e-15, 0.5 - 1e-16, -1e-16])
    xs = np.array([-1e-15, 0.0, 1e-15, 0.3, 1.0 - 1e-16, 1.0, 1.0 + 1e-15])
    lattice = np.stack(np.broadcast_arrays(xs[None, :], rows[:, None]), -1).reshape(-1, 2)
    edge = np.roll(square, -1, axis=0) - square
    got = _convex_inside(square[None], edge[None], lattice[None], rows=rows[None], left=np.array([orientation == 1]))[0]
    np.testing.assert_array_equal(got, _strictly_inside(square, lattice))
    assert got.sum() == 3 * 3  # rows 0.25, 0.5, 0.5 − 1e-16; x = 1e-15, 0.3, 1 − 1e-16


def test_interior_lattice_of_ellipses_is_the_polygon_test():
    """The lattice of thin, fat, tiny and large ellipses: inside as matplotlib's polygon test says
    away from the edges, and as the side test of every edge everywhere."""
    rng = np.random.default_rng(4)
    for _ in range(40):
        a, b = np.exp(rng.uniform(-6, 1, 2))
        loop = EllipseLoop(tuple(rng.uniform(-3, 3, 2)), (0, 1), a, b, rng.uniform(-3, 3))
        boundary = loop.plane_points(np.arange(64) / 64)
        lattice = loop.interior_points()[:-64]
        lo, hi = boundary.min(axis=0), boundary.max(axis=0)
        grid = np.arange(14) + 0.5
        x, y = lo[0] + (hi - lo)[0] * grid / 14, lo[1] + (hi - lo)[1] * grid / 14
        every = np.stack(np.broadcast_arrays(x[None], y[:, None]), -1)
        every = every.reshape(-1, 2)
        expected = every[_strictly_inside(boundary, every)]
        np.testing.assert_array_equal(lattice, expected)
        assert PolygonPath(boundary).contains_points(lattice).all()


def test_many_ellipses_at_once_are_each_ellipse_alone():
    """The batched forms (points, tangents and parameter derivatives of R ellipses; the scan's nodes
    through R starts) give each ellipse's own numbers bit for bit, and Eq. (8) to rounding."""
    from pipeline.loops.ellipse import ellipse_derivatives
    from pipeline.loops.ellipse_set import ellipse_nodes

    rng = np.random.default_rng(5)
    starts = rng.uniform(-3, 3, (33, 3))
    a, b, phi = rng.uniform(0.05, 1.0, 33), rng.uniform(0.05, 1.0, 33), rng.uniform(-3, 3, 33)
    loops = [EllipseLoop(tuple(s), (2, 0), *p) for s, p in zip(starts, zip(a, b, phi))]
    points, tangents = EllipseLoop.plane_points_many(loops, T), EllipseLoop.plane_tangent_many(loops, T)
    derivatives = ellipse_derivatives(a, b, phi, T)
    for k, loop in enumerate(loops):
        assert np.array_equal(points[k], loop.plane_points(T)) and np.array_equal(tangents[k], loop.plane_tangent(T))
        assert np.array_equal(derivatives[k], loop.make_family().parameter_derivatives(loop.params, T))
        np.testing.assert_allclose(points[k], eq8(T, a[k], b[k], phi[k], starts[k, [2, 0]]), rtol=0, atol=1e-14)
    w = 2 * np.pi * T
    theta, tangent = ellipse_nodes(starts, (2, 0), a * b, np.column_stack([np.log(a), phi]), w=w)
    for k in range(len(loops)):
        alone, along = ellipse_nodes(starts[k], (2, 0), a[k] * b[k], np.array([[np.log(a[k]), phi[k]]]), w=w)
        assert np.array_equal(theta[k], alone[0]) and np.array_equal(tangent[k], along[0])
        np.testing.assert_allclose(theta[k][:, [2, 0]], eq8(T, a[k], b[k], phi[k], starts[k, [2, 0]]), atol=1e-14)
        np.testing.assert_allclose(theta[k][:, 1], starts[k, 1], rtol=0, atol=0)
        np.testing.assert_allclose(tangent[k], tangents[k], rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    "make", [lambda: (EllipseFamily(START, (0, 1)), np.array([0.4, 0.25, 0.2])), kidney], ids=["ellipse", "fourier"]
)
def test_parameter_derivatives_are_finite_differences(make):
    fam, p = make()
    d = fam.parameter_derivatives(p, T)
    h = 1e-6
    for i in range(len(p)):
        step = np.zeros(len(p))
        step[i] = h
        fd = (fam.loop(p + step).plane_points(T) - fam.loop(p - step).plane_points(T)) / (2 * h)
        np.testing.assert_allclose(d[i], fd, atol=1e-8)
    assert len(fam.loop(p).parameter_names) == len(p)


@pytest.mark.parametrize(
    "make, metric",
    [
        (lambda: (EllipseFamily(START, (0, 1)), np.array([0.4, 0.25, 0.2])), "log"),
        (lambda: (EllipseFamily(START, (0, 1)), np.array([0.4, 0.25, 0.2])), "radians"),
        (kidney, "log"),
    ],
    ids=["ellipse-log", "ellipse-radians", "fourier"],
)
def test_charts_keep_the_area_and_their_jacobian_is_right(make, metric):
    fam, p = make()
    chart = fam.chart(p, metric)
    area = fam.loop(p).area
    np.testing.assert_allclose(chart.params(chart.x0), p, rtol=1e-14, atol=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = chart.x0 + 0.05 * rng.normal(size=len(chart.x0))
        assert chart.valid(x)
        assert fam.loop(chart.params(x)).area == pytest.approx(area, rel=1e-13)
        h = 1e-6
        fd = np.stack([(chart.params(x + h * e) - chart.params(x - h * e)) / (2 * h) for e in np.eye(len(x))], 1)
        np.testing.assert_allclose(chart.jacobian(x), fd, atol=1e-8)


def test_every_family_is_registered_by_its_name():
    assert set(FAMILIES) == {"ellipse", "fourier"}
    assert all(cls.name == name for name, cls in FAMILIES.items())
