"""Maps of Fig. 2: the curvature F and the dynamic singularities over the joint torus.

F(θ_p, θ_q) and det J_G (σ_min for n > 2) on a regular grid of [−π, π)² in the plane of the
loop's two joints (the other joints at their start values), with the zero set F = 0 and the
singular set det J_G = 0 as contour polylines (contourpy, the contour engine of matplotlib).
"""

from __future__ import annotations

from dataclasses import dataclass

import contourpy
import numpy as np

from .arm import FreeFloatingArm
from .singularity import jacobian_measure

GRID = 121  #: samples per axis (3° spacing)


@dataclass
class CurvatureMap:
    plane: tuple[int, int]
    axis: np.ndarray  #: (N,) grid values of θ_p and θ_q, rad
    curvature: np.ndarray  #: (N, N) F[i_q, i_p], rad⁻¹
    singularity: np.ndarray  #: (N, N) det J_G [m²] (σ_min [m] for n > 2)
    curvature_zero: list[np.ndarray]  #: polylines (k, 2) of F = 0 in (θ_p, θ_q)
    singular_set: list[np.ndarray]  #: polylines of det J_G = 0 (n = 2 only; σ_min never crosses 0)


def _contours(axis: np.ndarray, values: np.ndarray, level: float) -> list[np.ndarray]:
    gen = contourpy.contour_generator(axis, axis, values, line_type=contourpy.LineType.Separate)
    return [np.asarray(line) for line in gen.lines(level) if len(line) > 1]


def curvature_map(arm: FreeFloatingArm, start, plane=(0, 1), grid: int = GRID) -> CurvatureMap:
    """F and the singularity measure on a grid × grid sampling of [−π, π)² (batched)."""
    axis = -np.pi + 2 * np.pi * np.arange(grid) / grid
    p, q = plane
    theta = np.broadcast_to(np.asarray(start, float), (grid, grid, arm.n)).copy()
    tp, tq = np.meshgrid(axis, axis)  # rows: θ_q, columns: θ_p
    theta[..., p], theta[..., q] = tp, tq
    f = arm.curvature_matrix(theta)[..., p, q]
    measure = jacobian_measure(arm, arm.generalized_jacobian(theta))
    singular = _contours(axis, measure, 0.0) if arm.n == 2 else []
    return CurvatureMap(tuple(plane), axis, f, measure, _contours(axis, f, 0.0), singular)
