r"""A scalar of one joint plane tabulated once over the torus of (θ_p, θ_q): the curvature F_pq or
the singularity margin m.

With the other joints held (an atlas's starts share them), the plane's curvature F_pq(θ_p, θ_q)
[1/rad] and margin m(θ_p, θ_q) (det J_G [m²/rad²] or σ_min(J_G) [m/rad],
:mod:`pipeline.model.singularity`) are 2π-periodic in each angle: every joint is revolute. The
table holds one on a grid of spacing h = 2π/``size`` and interpolates bilinearly. On a cell the
error of the tensor-product rule is at most

.. math:: |f - \tilde f| \le \frac{h^2}{8}\,\big(\max|\partial_p^2 f| + \max|\partial_q^2 f|\big)

the second derivatives taken from the table's own second differences. The table holds float32
values (a lookup reads half the memory), whose rounding and that of the weights is at most
8 ε₃₂ max|f|. The bound kept (:attr:`PlaneTable.bound`) is the larger of twice the rule's plus
the rounding and ten times the largest error met at :data:`CHECK_POINTS` points checked against
the model.

A sign or a lower bound is all the table is asked for, and a value is trusted only outside the
band the bound allows: whether a loop encloses F = 0
(:func:`pipeline.loops.zeta.encloses_curvature_zero`), whether a loop surely crosses the singular
set or surely keeps clear of it, and which of its samples can be nearest to it
(:func:`pipeline.model.clearance.path_margins`); the model decides inside the band. A loop's
interior and samples are many scattered points, four table values each, so a table serves here where
the connection's trigonometric polynomial (:mod:`pipeline.plane_tables.spectrum`) serves the scan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..model.configurations import plane_configurations
from ..model.singularity import singularity_margin

if TYPE_CHECKING:
    from ..model.planar import PlanarArm

TABLE_SIZE = 512  #: grid points per angle, a power of two (4 MB of corners)
CHECK_POINTS = 4096  #: random points where the table is checked against the model


QUANTITIES = ("curvature", "margin")  #: F_pq [1/rad], or the singularity margin m


class PlaneTable:
    """``quantity`` (:data:`QUANTITIES`) of ``arm`` on the plane ``plane`` through ``start`` (its other
    joints), tabulated."""

    def __init__(
        self,
        arm: PlanarArm,
        start: Sequence[float],
        plane: tuple[int, int],
        quantity: str = "curvature",
        *,
        size: int = TABLE_SIZE,
    ):
        if quantity not in QUANTITIES:
            raise ValueError(f"a plane table holds one of {QUANTITIES}, not {quantity!r}")
        if size < 2 or size & (size - 1):
            raise ValueError(f"a plane table's size is a power of two (got {size})")
        self.plane, self.size, self.h, self.quantity = plane, size, 2 * math.pi / size, quantity
        self.start = np.asarray(start, float)
        axis = np.arange(size) * self.h
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1)  # (size, size, 2)
        f = self._exact(arm, grid.reshape(-1, 2)).reshape(size, size)
        right, up = np.roll(f, -1, 0), np.roll(f, -1, 1)
        # a cell's four corners (i, j), (i+1, j), (i, j+1), (i+1, j+1) side by side, float32: a lookup
        # reads 16 contiguous bytes instead of four scattered values
        corners = np.stack([f, right, up, np.roll(right, -1, 1)], -1)  # (size, size, 4)
        self._cells = np.ascontiguousarray(corners.reshape(size * size, 4), dtype=np.float32)
        second = [np.abs(np.roll(f, -1, k) - 2 * f + np.roll(f, 1, k)).max() / self.h**2 for k in (0, 1)]
        rule = self.h**2 / 8 * (second[0] + second[1])
        rounding = 8 * float(np.finfo(np.float32).eps) * float(np.abs(f).max())  # float32 values and weights
        points = np.random.default_rng(0).uniform(-math.pi, math.pi, (CHECK_POINTS, 2))
        met = float(np.abs(self(points) - self._exact(arm, points)).max())
        self.bound = max(2 * rule + rounding, 10 * met)  #: in the quantity's unit

    def _exact(self, arm: PlanarArm, points: np.ndarray) -> np.ndarray:
        theta = plane_configurations(self.start, self.plane, points)
        if self.quantity == "margin":
            return singularity_margin(arm.generalized_jacobian(theta))
        return arm.curvature_matrix(theta)[..., self.plane[0], self.plane[1]]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The quantity (...) at plane points (..., 2) [rad], bilinear on the periodic grid (float32)."""
        f = points * (1.0 / self.h)
        i = np.floor(f)
        r = (f - i).astype(np.float32)
        index = i.astype(np.int64)
        index &= self.size - 1  # the grid index modulo size (a power of two)
        c = self._cells.take(index[..., 0] * self.size + index[..., 1], axis=0)  # (..., 4)
        low, high = c[..., 0], c[..., 2]
        low += r[..., 0] * (c[..., 1] - low)
        high += r[..., 0] * (c[..., 3] - high)
        return low + r[..., 1] * (high - low)
