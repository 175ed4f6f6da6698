r"""The base's attitude along driven joints: :math:`\dot R = R\,[\mathcal A(\theta)\dot\theta]_\times`.

The fourth-order Magnus method of :mod:`pipeline.loops.rotation`, in time, on a grid of equal steps, with a
partial Magnus step from the grid to any time between (:class:`AttitudeDrive`); the angular velocity of
sampled attitudes from their derivative (:func:`angular_velocity`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from ..loops.rotation import GAUSS, magnus_exponents, prefix_products

Drive = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]  #: t (...) ↦ θ, θ̇ (..., n) [rad, rad/s]


class AttitudeDrive:
    """The base's attitude R(t) (in the inertial frame, from ``start`` (3, 3) at t = 0) with the joints of
    ``drive``: Magnus steps on a grid of ``steps`` equal intervals of [0, t_end] [s], and a partial step from
    the grid to any time between (module doc). ``arm``: any model with ``connection(theta)`` (..., 3, n)."""

    def __init__(self, arm: object, drive: Drive, *, start: np.ndarray, t_end: float, steps: int):
        self.arm, self.drive, self.dt, self.steps = arm, drive, t_end / steps, steps
        self.evaluations = 0
        omega = self._exponents(np.arange(steps) * self.dt, np.full(steps, self.dt))
        self.grid = np.asarray(start, float) @ prefix_products(Rotation.from_rotvec(omega))

    def _exponents(self, t0: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Ω (M, 3) of the Magnus steps [t0, t0 + h] (M,) [s]."""
        t = t0[:, None] + h[:, None] * GAUSS[None, :]
        theta, rate = self.drive(t)
        xi = np.einsum("...ij,...j->...i", self.arm.connection(theta), rate)  # type: ignore[attr-defined]
        self.evaluations += t.size
        return magnus_exponents(xi, h[:, None])

    def __call__(self, times: ArrayLike) -> np.ndarray:
        """R(t) (..., 3, 3) at times (...) [s] in [0, t_end]."""
        t = np.asarray(times, float)
        flat = t.reshape(-1)
        k = np.clip(np.floor(flat / self.dt).astype(int), 0, self.steps - 1)
        partial = Rotation.from_rotvec(self._exponents(k * self.dt, flat - k * self.dt)).as_matrix()
        return (self.grid[k] @ partial).reshape(t.shape + (3, 3))


def angular_velocity(rotation: np.ndarray, rotation_rate: np.ndarray) -> np.ndarray:
    r"""ω (T, 3) [rad/s] in the inertial frame of attitudes R (T, 3, 3) and their derivatives Ṙ:
    :math:`[\omega]_\times = \dot R R^T`, its skew part."""
    spin = rotation_rate @ np.swapaxes(rotation, -1, -2)
    return 0.5 * np.stack(
        [spin[:, 2, 1] - spin[:, 1, 2], spin[:, 0, 2] - spin[:, 2, 0], spin[:, 1, 0] - spin[:, 0, 1]], 1
    )


__all__ = ["AttitudeDrive", "Drive", "angular_velocity"]
