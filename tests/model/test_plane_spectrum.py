"""The connection of a joint plane as a trigonometric polynomial (pipeline.plane_tables.spectrum):
within its stated bound of the model, the bound the size of the error, and ζ of scan loops through
any start within theirs, against the trapezoid rule on the model's g."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.model.planar import PlanarArm
from pipeline.plane_tables.spectrum import MODES, TAIL, PlaneSpectrum

ROOT = Path(__file__).resolve().parents[2]
ARMS = [
    ("paper_2link.urdf", None, (0, 1), (0.0, 0.0)),
    ("three_link.urdf", None, (1, 2), (0.4, 0.0, 0.0)),
    ("dual_arm.urdf", ("right_tool", "left_tool"), (0, 2), (0.0, 0.3, 0.0, -0.5)),
    ("offset_2link.urdf", None, (0, 1), (0.0, 0.0)),
]


def _arm(urdf, tools):
    return PlanarArm(ROOT / "robots" / urdf) if tools is None else PlanarArm(ROOT / "robots" / urdf, tools)


def _in_plane(start, plane, points):
    theta = np.broadcast_to(np.asarray(start, float), points.shape[:-1] + (len(start),)).copy()
    theta[..., plane[0]], theta[..., plane[1]] = points[..., 0], points[..., 1]
    return theta


@pytest.mark.parametrize("urdf, tools, plane, start", ARMS)
def test_the_polynomial_keeps_within_its_bound(urdf, tools, plane, start):
    """At 20,000 points it was not checked at (far outside one period too), g^K is within the bound of
    the model's g, and the bound is the size of the error met, not a blanket."""
    arm = _arm(urdf, tools)
    spectrum = PlaneSpectrum(arm, start, plane)
    points = np.random.default_rng(42).uniform(-20, 20, (20000, 2))
    error = np.abs(spectrum(points) - arm.connection(_in_plane(start, plane, points))[:, list(plane)]).max(axis=0)
    assert np.all(error <= spectrum.bound) and np.all(spectrum.bound < 20 * error)
    assert spectrum.bound.max() < 1e-6  # far inside the scan's margins: the model decides few signs


def test_the_modes_are_the_fewest_that_leave_a_small_tail(paper_arm):
    """K is the least of MODES whose coefficients left out sum to at most TAIL · max|g| per component:
    the tail computed here from a finer grid of the model's g (256², modes to ±127)."""
    spectrum = PlaneSpectrum(paper_arm, (0.0, 0.0), (0, 1))
    n = 256
    axis = 2 * np.pi * np.arange(n) / n
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1)
    g = paper_arm.connection(_in_plane((0.0, 0.0), (0, 1), grid))[..., [0, 1]]
    size = np.abs(np.fft.fft2(g, axes=(0, 1))) / n**2
    m = np.abs(np.rint(np.fft.fftfreq(n, 1 / n)))
    order = np.maximum.outer(m, m)

    def meets(k):
        return all(size[..., c][order > k].sum() <= TAIL * np.abs(g[..., c]).max() for c in (0, 1))

    k = spectrum.modes
    assert meets(k) and not meets(MODES[MODES.index(k) - 1])
    assert spectrum.coefficients.shape == (2, 2 * k + 1, 2 * k + 1)


@pytest.mark.parametrize("urdf, tools, plane, start", ARMS[:3])
def test_zeta_of_a_scan_through_any_start_is_within_its_bound(urdf, tools, plane, start):
    """ζ^K of the scan's loops (one family's 768 ellipses, 16 nodes) through 40 random starts against
    the trapezoid rule on the model's g at the same nodes."""
    from pipeline.loops.ellipse import EllipseLoop
    from pipeline.loops.ellipse_set import SCAN_NODES, TWO_PI, ZetaSet, ellipse_nodes, ellipse_zeta
    from pipeline.settings import SearchSettings

    arm = _arm(urdf, tools)
    spectrum = PlaneSpectrum(arm, start, plane)
    zset = ZetaSet(arm, EllipseLoop(start, plane, 0.4, 0.25, 0.2), SearchSettings())
    _, _, chart = zset.scan_grid()
    w = TWO_PI * np.arange(SCAN_NODES) / SCAN_NODES
    theta, tangent = ellipse_nodes(np.zeros(arm.n), plane, zset.product, chart, w=w)
    loops = spectrum.loops(theta[..., list(plane)], tangent)
    assert spectrum.loops(theta[..., list(plane)], tangent) is loops  # kept for the next block
    rng = np.random.default_rng(3)
    starts = rng.uniform(-np.pi, np.pi, (40, 2))
    approximate = loops(starts)
    worst = 0.0
    for k, s in enumerate(starts):
        full = np.asarray(start, float).copy()
        full[plane[0]], full[plane[1]] = s
        exact = ellipse_zeta(arm, full, plane, zset.product, xs=chart, nodes=SCAN_NODES)
        error = np.abs(approximate[k] - exact)
        assert np.all(error <= loops.bound)
        worst = max(worst, float((error / loops.bound).max()))
    assert worst > 1e-3  # not a blanket: the nodes' errors cancel in part, yet reach a share of the bound


def test_a_light_base_needs_more_modes_and_keeps_its_bound(tmp_path, paper_arm):
    """A base lighter than its links (0.5 kg under 6 and 4 kg): g's coefficients fall more slowly, so K
    grows (to 16, from the note's arm's 10), and g^K is still within its bound of the model."""
    from arms import ArmParameters, write_urdf

    light = ArmParameters(
        masses=[0.5, 6.0, 4.0],
        izz=[0.05, 0.5, 0.3],
        coms=[(0.0, 0.0), (0.5, 0.0), (0.4, 0.0)],
        joints=[(0.3, 0.0), (1.0, 0.0)],
        tip=(0.8, 0.0),
    )
    write_urdf(light, tmp_path / "light.urdf")
    arm = PlanarArm(tmp_path / "light.urdf")
    spectrum = PlaneSpectrum(arm, (0.0, 0.0), (0, 1))
    assert spectrum.modes > PlaneSpectrum(paper_arm, (0.0, 0.0), (0, 1)).modes
    points = np.random.default_rng(9).uniform(-20, 20, (20000, 2))
    error = np.abs(spectrum(points) - arm.connection(points)).max(axis=0)
    assert np.all(error <= spectrum.bound) and spectrum.bound.max() < 1e-6
