r"""The connection on one joint plane, tabulated once: g_p, g_q over the torus of (θ_p, θ_q).

With the other joints held (an atlas's starts share them), the plane's connection
(g_p, g_q)(θ_p, θ_q) is a smooth function on the torus: every joint is revolute, so g is
2π-periodic in each angle. The table holds it on a grid of spacing h = 2π/``size`` and
interpolates bilinearly. On a cell the error of the tensor-product rule is at most

.. math:: |g - \tilde g| \le \frac{h^2}{8}\,\big(\max|\partial_p^2 g| + \max|\partial_q^2 g|\big)

per component; the second derivatives are taken from the table's own second differences, and the
bound kept (:attr:`PlaneConnectionTable.bound`) is the larger of twice that and ten times the
largest error met at :data:`CHECK_POINTS` points checked against the model.

A sign is all a scan needs, and a value is trusted only outside the band the bound allows
(:func:`pipeline.stages.ellipse_set.trace_scan_block` evaluates the model inside it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .arm import FreeFloatingArm

TABLE_SIZE = 512  #: grid points per angle (16 MB of corners)
CHECK_POINTS = 4096  #: random points where the table is checked against the model


class PlaneConnectionTable:
    """(g_p, g_q) [rad/rad] of ``arm`` on the plane ``plane`` through ``start`` (its other joints)."""

    def __init__(self, arm: FreeFloatingArm, start: Sequence[float], plane: tuple[int, int], size: int = TABLE_SIZE):
        self.plane, self.size, self.h = plane, size, 2 * math.pi / size
        self.start = np.asarray(start, float)
        axis = np.arange(size) * self.h
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1)  # (size, size, 2)
        g = self._exact(arm, grid.reshape(-1, 2)).reshape(size, size, 2)
        right, up = np.roll(g, -1, 0), np.roll(g, -1, 1)
        # per component, the values at a cell's four corners as flat arrays: (i, j), (i+1, j), (i, j+1), (i+1, j+1)
        self._corners = [
            [np.ascontiguousarray(c[..., k]).ravel() for c in (g, right, up, np.roll(right, -1, 1))] for k in (0, 1)
        ]
        second = [np.abs(np.roll(g, -1, k) - 2 * g + np.roll(g, 1, k)).max() / self.h**2 for k in (0, 1)]
        rule = self.h**2 / 8 * (second[0] + second[1])
        points = np.random.default_rng(0).uniform(-math.pi, math.pi, (CHECK_POINTS, 2))
        met = float(np.abs(self(points) - self._exact(arm, points)).max())
        self.bound = max(2 * rule, 10 * met)  #: rad/rad, per component

    def _exact(self, arm: FreeFloatingArm, points: np.ndarray) -> np.ndarray:
        theta = np.broadcast_to(self.start, points.shape[:-1] + self.start.shape).copy()
        p, q = self.plane
        theta[..., p], theta[..., q] = points[..., 0], points[..., 1]
        return arm.connection(theta)[..., [p, q]]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(g_p, g_q) (..., 2) at plane points (..., 2) [rad], bilinear on the periodic grid."""
        fp, fq = points[..., 0] * (1.0 / self.h), points[..., 1] * (1.0 / self.h)
        ip, iq = np.floor(fp), np.floor(fq)
        rp, rq = fp - ip, fq - iq
        cell = (ip.astype(np.int64) % self.size) * self.size + iq.astype(np.int64) % self.size
        out = []
        for g00, g10, g01, g11 in self._corners:
            low, high = g00[cell], g01[cell]
            low += rp * (g10[cell] - low)
            high += rp * (g11[cell] - high)
            out.append(low + rq * (high - low))
        return np.stack(out, -1)
