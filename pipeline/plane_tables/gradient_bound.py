r"""Upper bounds on the singularity margin's plane gradient, cell by cell over a joint plane.

With the other joints held, the margin m(θ_p, θ_q) (:mod:`pipeline.model.singularity`) is
2π-periodic in both angles. A clearance :math:`\min_k |m_k| / |\nabla m_k|`
(:mod:`pipeline.model.clearance`) needs ∇m only at the samples with :math:`|m_k| / G_k` no larger
than a clearance already found, where G_k ≥ |∇m| near sample k: every other sample is farther than
that whatever its gradient. Knowing G saves the gradient's four shifted Jacobian evaluations at
most samples; the clearance is the same number.

The bounds are read off a grid of spacing h = 2π/``size``: |∇m| by central differences at the grid
points [m²/rad³ for det J_G]; a cell's bound is the largest |∇m| over the 4 × 4 points around it
plus twice the largest change of |∇m| between neighbours there (between grid points |∇m| can
exceed its values at them by at most the change over half a diagonal, ≈ 0.7 of a neighbour's),
times :data:`SAFETY`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.clearance import margin_and_gradient
from ..model.planar import PlanarArm

BOUND_GRID = 256  #: grid points per angle
SAFETY = 1.25  #: factor on the grid's bound (the closest ratio met at 400,000 random points is 1.002 without it)


class MarginGradientBound:
    """G(θ_p, θ_q) ≥ |∇_pq m| on the plane ``plane`` through ``start`` (its other joints)."""

    def __init__(self, arm: PlanarArm, start: Sequence[float], plane: tuple[int, int], size: int = BOUND_GRID):
        self.plane, self.size, self.h = plane, size, 2 * math.pi / size
        axis = np.arange(size) * self.h
        theta = np.broadcast_to(np.asarray(start, float), (size, size, arm.n)).copy()
        p, q = plane
        theta[..., p], theta[..., q] = axis[:, None], axis[None, :]
        _, grad = margin_and_gradient(arm, theta.reshape(-1, arm.n), plane)
        norm = np.linalg.norm(grad, axis=-1).reshape(size, size)
        change = np.maximum(np.abs(np.roll(norm, -1, 0) - norm), np.abs(np.roll(norm, -1, 1) - norm))
        # cell (i, j) spans grid points i..i+1, j..j+1: take points i−1..i+2, j−1..j+2
        top, steep = norm, change
        for axis_k in (0, 1):
            top = np.max([np.roll(top, s, axis_k) for s in (1, 0, -1, -2)], axis=0)
            steep = np.max([np.roll(steep, s, axis_k) for s in (1, 0, -1, -2)], axis=0)
        self.cells = (SAFETY * (top + 2 * steep)).ravel()  #: per cell, row-major (i along θ_p)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """G at plane points (..., 2) [rad]: the bound of the cell each lies in."""
        i = np.floor(points[..., 0] / self.h).astype(np.int64) % self.size
        j = np.floor(points[..., 1] / self.h).astype(np.int64) % self.size
        return self.cells[i * self.size + j]
