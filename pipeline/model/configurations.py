"""Configurations of a joint plane: a start with the two joints of a loop's plane at given points."""

from __future__ import annotations

import numpy as np


def plane_configurations(start: np.ndarray, plane: tuple[int, int], points: np.ndarray) -> np.ndarray:
    """Joint angles (..., n) [rad]: ``start`` (n,), or starts broadcasting against the points, with its
    joints ``plane`` at plane points (..., 2)."""
    theta = np.broadcast_to(start, points.shape[:-1] + start.shape[-1:]).copy()
    theta[..., plane[0]], theta[..., plane[1]] = points[..., 0], points[..., 1]
    return theta
