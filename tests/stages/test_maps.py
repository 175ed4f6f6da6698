"""The Fig. 2 maps: spectral F against the analytic F, and the zero sets."""

import numpy as np
import pytest

from pipeline.model.planar import PlanarArm
from pipeline.settings import MapSettings
from pipeline.stages.maps import curvature_map, periodic_derivative

from arms import OFFSET, PAPER, THREE, write_urdf


@pytest.mark.parametrize(
    "params, start",
    [(PAPER, (1.75, -0.15)), (OFFSET, (0.5, 0.5)), (THREE, (2.0, -0.5, 0.6))],
    ids=lambda x: getattr(x, "name", ""),
)
@pytest.mark.parametrize("grid", [60, 121])
def test_spectral_curvature_is_the_analytic_curvature(tmp_path, params, start, grid):
    arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf"))
    m = curvature_map(arm, start, (0, 1), MapSettings(grid=grid))
    theta = np.broadcast_to(np.asarray(start, float), (grid, grid, arm.n)).copy()
    theta[..., 0], theta[..., 1] = np.meshgrid(m.axis, m.axis)
    analytic = arm.curvature_matrix(theta)[..., 0, 1]
    assert np.max(np.abs(m.curvature - analytic)) <= 1e-12 * np.max(np.abs(analytic))


def test_periodic_derivative_of_known_functions():
    for count in (31, 32):
        x = -np.pi + 2 * np.pi * np.arange(count) / count
        f = np.sin(3 * x)[None, :] * np.cos(2 * x)[:, None]
        np.testing.assert_allclose(
            periodic_derivative(f, 1), 3 * np.cos(3 * x)[None, :] * np.cos(2 * x)[:, None], atol=1e-12
        )
        np.testing.assert_allclose(
            periodic_derivative(f, 0), -2 * np.sin(3 * x)[None, :] * np.sin(2 * x)[:, None], atol=1e-12
        )
