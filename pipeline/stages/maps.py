"""Maps of Fig. 2: the curvature F and the dynamic singularities over the joint torus.

F(θ_p, θ_q) and the singularity margin (det J_G; σ_min for n > 2) on a regular grid of [−π, π)² in the plane of the
loop's two joints (the other joints at their start values), with the zero set F = 0 and the
singular set det J_G = 0 as contour polylines (contourpy, the contour engine of matplotlib).
"""

from __future__ import annotations

from collections.abc import Sequence

import contourpy
import numpy as np

from ..model.planar import PlanarArm
from ..model.singularity import singularity_margin
from ..results.maps import CurvatureMap
from ..settings import MapSettings


def _contours(axis: np.ndarray, values: np.ndarray, level: float) -> list[np.ndarray]:
    gen = contourpy.contour_generator(axis, axis, values, line_type=contourpy.LineType.Separate)
    return [np.asarray(line) for line in gen.lines(level) if len(line) > 1]


def periodic_derivative(values: np.ndarray, axis: int) -> np.ndarray:
    r"""∂/∂θ of samples of a 2π-periodic function on a uniform grid along ``axis`` (spectral:
    :math:`\mathcal F^{-1}[i k\,\mathcal F f]`, the Nyquist mode of an even grid dropped)."""
    count = values.shape[axis]
    k = np.fft.fftfreq(count, d=1.0 / count)
    if count % 2 == 0:
        k[count // 2] = 0.0
    shape = [1] * values.ndim
    shape[axis] = count
    return np.real(np.fft.ifft(1j * k.reshape(shape) * np.fft.fft(values, axis=axis), axis=axis))


def curvature_map(
    arm: PlanarArm, start: Sequence[float], plane: tuple[int, int] = (0, 1), settings: MapSettings = MapSettings()
) -> CurvatureMap:
    r"""F and the singularity margin on a grid × grid sampling of [−π, π)² (batched).

    g and J_G come from one pass over the grid; g is 2π-periodic in every joint, so
    :math:`F_{pq} = \partial g_q/\partial\theta_p - \partial g_p/\partial\theta_q` follows by spectral
    differentiation on the grid (:func:`periodic_derivative`), which agrees with the analytic F of
    :meth:`~pipeline.model.planar.PlanarArm.curvature_matrix` to rounding at the default grid (tested).
    Only the plane's F_pq is formed, for any n.
    """
    grid = settings.grid
    axis = -np.pi + 2 * np.pi * np.arange(grid) / grid
    p, q = plane
    theta = np.broadcast_to(np.asarray(start, float), (grid, grid, arm.n)).copy()
    tp, tq = np.meshgrid(axis, axis)  # rows: θ_q, columns: θ_p
    theta[..., p], theta[..., q] = tp, tq
    g, j_g = arm.connection_and_jacobian(theta)
    f = periodic_derivative(g[..., q], axis=1) - periodic_derivative(g[..., p], axis=0)
    margin = singularity_margin(j_g)
    singular = _contours(axis, margin, 0.0) if arm.jacobian_rows == arm.n else []
    return CurvatureMap(
        (int(p), int(q)),
        axis,
        f,
        margin,
        _contours(axis, f, 0.0),
        singular,
        tuple(float(x) for x in start),
        tuple(arm.joint_names),
    )
