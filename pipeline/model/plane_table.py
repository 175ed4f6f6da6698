r"""A quantity of one joint plane tabulated once over the torus of (θ_p, θ_q): the connection
(g_p, g_q) or the curvature F_pq.

With the other joints held (an atlas's starts share them), the plane's connection
(g_p, g_q)(θ_p, θ_q) and curvature F_pq(θ_p, θ_q) are smooth functions on the torus: every joint
is revolute, so they are 2π-periodic in each angle. The table holds one on a grid of spacing
h = 2π/``size`` and interpolates bilinearly. On a cell the error of the tensor-product rule is at most

.. math:: |g - \tilde g| \le \frac{h^2}{8}\,\big(\max|\partial_p^2 g| + \max|\partial_q^2 g|\big)

per component; the second derivatives are taken from the table's own second differences. The
table holds float32 values (a lookup reads half the memory), whose rounding and that of the
weights is at most 8 ε₃₂ max|g|. The bound kept (:attr:`PlaneTable.bound`) is the larger
of twice the rule's plus the rounding and ten times the largest error met at
:data:`CHECK_POINTS` points checked against the model.

A sign is all a scan (of ζ, from g) or an interior test (of F) needs, and a value is trusted only
outside the band the bound allows (:func:`pipeline.stages.ellipse_set.trace_scan_block` and
:func:`pipeline.stages.search.check_loops` evaluate the model inside it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .arm import FreeFloatingArm

TABLE_SIZE = 512  #: grid points per angle (8 MB of corners)
CHECK_POINTS = 4096  #: random points where the table is checked against the model


QUANTITIES = ("connection", "curvature")  #: (g_p, g_q) [rad/rad], or F_pq [1/rad] as one component


class PlaneTable:
    """``quantity`` (:data:`QUANTITIES`) of ``arm`` on the plane ``plane`` through ``start`` (its other
    joints), each component tabulated."""

    def __init__(
        self,
        arm: FreeFloatingArm,
        start: Sequence[float],
        plane: tuple[int, int],
        size: int = TABLE_SIZE,
        quantity: str = "connection",
    ):
        if quantity not in QUANTITIES:
            raise ValueError(f"a plane table holds one of {QUANTITIES}, not {quantity!r}")
        self.plane, self.size, self.h, self.quantity = plane, size, 2 * math.pi / size, quantity
        self.start = np.asarray(start, float)
        axis = np.arange(size) * self.h
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1)  # (size, size, 2)
        g = self._exact(arm, grid.reshape(-1, 2)).reshape(size, size, -1)
        right, up = np.roll(g, -1, 0), np.roll(g, -1, 1)
        # per component, the values at a cell's four corners as flat float32 arrays (half the memory
        # a lookup reads): (i, j), (i+1, j), (i, j+1), (i+1, j+1)
        self._corners = [
            [np.ascontiguousarray(c[..., k], dtype=np.float32).ravel() for c in (g, right, up, np.roll(right, -1, 1))]
            for k in range(g.shape[-1])
        ]
        second = [np.abs(np.roll(g, -1, k) - 2 * g + np.roll(g, 1, k)).max() / self.h**2 for k in (0, 1)]
        rule = self.h**2 / 8 * (second[0] + second[1])
        rounding = 8 * float(np.finfo(np.float32).eps) * float(np.abs(g).max())  # float32 values and weights
        points = np.random.default_rng(0).uniform(-math.pi, math.pi, (CHECK_POINTS, 2))
        met = float(np.abs(self(points) - self._exact(arm, points)).max())
        self.bound = max(2 * rule + rounding, 10 * met)  #: in the quantity's unit, per component

    def _exact(self, arm: FreeFloatingArm, points: np.ndarray) -> np.ndarray:
        theta = np.broadcast_to(self.start, points.shape[:-1] + self.start.shape).copy()
        p, q = self.plane
        theta[..., p], theta[..., q] = points[..., 0], points[..., 1]
        if self.quantity == "curvature":
            return arm.curvature_matrix(theta)[..., p, q, None]
        return arm.connection(theta)[..., [p, q]]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The quantity's components (..., k) at plane points (..., 2) [rad], bilinear on the periodic grid
        (float32)."""
        fp, fq = points[..., 0] * (1.0 / self.h), points[..., 1] * (1.0 / self.h)
        ip, iq = np.floor(fp), np.floor(fq)
        rp, rq = (fp - ip).astype(np.float32), (fq - iq).astype(np.float32)
        cell = (ip.astype(np.int64) % self.size) * self.size + iq.astype(np.int64) % self.size
        out = []
        for g00, g10, g01, g11 in self._corners:
            low, high = g00.take(cell), g01.take(cell)
            low += rp * (g10.take(cell) - low)
            high += rp * (g11.take(cell) - high)
            out.append(low + rq * (high - low))
        return np.stack(out, -1)
