"""ζ on the paper's arm: the note's value, Stokes for any family, the exact gradient."""

import numpy as np
import pytest

from pipeline.loops import EllipseFamily, EllipseLoop, FourierFamily
from pipeline.loops.zeta import zeta_gradient, zeta_line, zeta_surface

from shapes import kidney

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)
ELLIPSE_II = ELLIPSE_I.with_params(0.49696, 0.20122, -0.04531)


def test_zeta_of_ellipse_i_is_the_notes_value(paper_arm):
    assert f"{zeta_line(paper_arm, ELLIPSE_I):.3e}" == "1.621e-03"


def test_ellipse_ii_is_holonomic(paper_arm):
    assert abs(zeta_line(paper_arm, ELLIPSE_II)) < 1e-7


@pytest.mark.parametrize(
    "loop",
    [ELLIPSE_I, ELLIPSE_II, kidney()[0].loop(kidney()[1]), EllipseLoop((0.3, 0.9), (0, 1), 0.02, 0.01, 0.5)],
    ids=["I", "II", "kidney", "small"],
)
def test_line_and_surface_integrals_agree(paper_arm, loop):
    """Stokes: g on the boundary against F inside, two different quantities of the model."""
    line, surface = zeta_line(paper_arm, loop, 256), zeta_surface(paper_arm, loop, (24, 256))
    assert abs(line - surface) <= 1e-15 + 1e-10 * abs(line)


@pytest.mark.parametrize(
    "make",
    [
        lambda: (EllipseFamily((1.75, -0.15), (0, 1)), np.array([0.4, 0.25, 0.2])),
        lambda: FourierFamily.from_ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2), 2),
        kidney,
    ],
    ids=["ellipse", "fourier-from-I", "kidney"],
)
def test_exact_gradient_matches_finite_differences(paper_arm, make):
    fam, p = make()
    grad = zeta_gradient(paper_arm, fam, p)
    assert grad.zeta == pytest.approx(zeta_line(paper_arm, fam.loop(p)), abs=1e-16)
    h = 1e-6
    fd = []
    for e in np.eye(len(p)):
        fd.append((zeta_line(paper_arm, fam.loop(p + h * e)) - zeta_line(paper_arm, fam.loop(p - h * e))) / (2 * h))
    np.testing.assert_allclose(grad.gradient, fd, rtol=1e-6, atol=1e-11)
