r"""Closed tool paths in space for tracking a spatial arm: the 3-D image of a joint loop, and a circle in any
plane.

A path has a ``period`` [s], ``position(t)`` (batched, (..., 3) m) and ``velocity(t)`` at one time ((3,) m/s),
in the inertial frame, as :class:`~pipeline.motion.workspace_paths.WorkspacePath` in the plane. Both follow
the timing law :math:`s(t/T)` of the loops (zero rate where one cycle meets the next).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from ..loops.rotation import ROTATION_NODES
from ..loops.timing import timing_law, timing_law_at
from ..model.spatial import SpatialArm
from .attitude import AttitudeDrive
from .drive import LoopDrive, converged_spectrum

TWO_PI = 2.0 * math.pi


class _Geometric:
    """A loop driven at σ = t itself (no timing law): its attitude along σ ∈ [0, 1] is the loop's, geometric."""

    def __init__(self, loop: Any):
        self.loop = loop

    def __call__(self, sigma: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(sigma, float)
        return self.loop.points(s), self.loop.tangent(s)


class PeriodicSeries:
    r"""A 1-periodic vector function x(σ) (d,) kept as its Fourier series: :math:`x = \bar x + \sum_k a_k
    \cos 2\pi k\sigma + b_k \sin 2\pi k\sigma`, from the ``rfft`` coefficients (K + 1, d) / N."""

    def __init__(self, coefficients: np.ndarray):
        self._mean = coefficients[0].real
        self._w = TWO_PI * np.arange(1, len(coefficients))
        self._cos, self._sin = 2 * coefficients[1:].real, -2 * coefficients[1:].imag  # (K, d)

    def value(self, sigma: ArrayLike) -> np.ndarray:
        w = self._w * np.asarray(sigma, float)[..., None]
        return self._mean + np.cos(w) @ self._cos + np.sin(w) @ self._sin

    def derivative(self, sigma: ArrayLike) -> np.ndarray:
        """dx/dσ (..., d)."""
        w = self._w * np.asarray(sigma, float)[..., None]
        return (np.cos(w) * self._w) @ self._sin - (np.sin(w) * self._w) @ self._cos


class SpatialLoopImage:
    r"""The tool's 3-D closed curve over one cycle of a loop that brings the base back.

    Along the loop (parameter σ ∈ [0, 1)) the base's attitude R(σ) is carried by the fourth-order Magnus
    method of :class:`~pipeline.motion.attitude.AttitudeDrive` (geometric: it depends on σ, not on the
    timing), its origin by the fixed CoM, :math:`p_0 = c^* - R\,c(\theta)`; the tool's position x_E(σ) is kept
    as its Fourier series (:class:`PeriodicSeries`, nodes doubled until the harmonics from N/4 up are below
    1e-15 of the largest). :math:`x_d(t) = x_E(s(t/T))` and :math:`\dot x_d = x_E'(s)\,\dot s/T`: no model call
    at tracking time. ``end_effector``: the index of the end effector whose image this is.
    """

    def __init__(self, arm: SpatialArm, loop: Any, period: float, *, base0: ArrayLike, end_effector: int = 0):
        self.period, self.loop, self._drive = float(period), loop, LoopDrive(loop, period)
        base0 = np.asarray(base0, float)
        start = Rotation.from_quat(base0[3:]).as_matrix()
        com = base0[:3] + start @ arm.center_of_mass(np.asarray(loop.start, float))
        attitude = AttitudeDrive(arm, _Geometric(loop), start=start, t_end=1.0, steps=4 * ROTATION_NODES)

        def image(sigma: np.ndarray) -> np.ndarray:
            theta = loop.points(sigma)
            quat = Rotation.from_matrix(attitude(sigma)).as_quat()
            base = arm.base_for_center_of_mass(theta, quat, com)
            return arm.poses(theta, base).end_effectors[:, end_effector]

        keep, _ = converged_spectrum(image, 64, 4096, lambda _, c: max(1.0, float(np.max(np.abs(c)))))
        self._series = PeriodicSeries(keep)

    def joints(self, t: float) -> tuple[np.ndarray, np.ndarray, None]:
        """The loop itself at one time: θ*(t), θ̇*(t) (n,) [rad, rad/s] (and no planar base angle)."""
        theta, rate = self._drive.at(float(t))
        return theta, rate, None

    def position(self, t: ArrayLike) -> np.ndarray:
        return self._series.value(timing_law(np.asarray(t, float) / self.period)[0])

    def velocity(self, t: float) -> np.ndarray:
        s, ds = timing_law_at(float(t) / self.period)
        return self._series.derivative(s) * (ds / self.period)


class SpatialCircle:
    r"""The circle through ``start`` [m] about ``center`` [m] in the plane of unit normal ``normal``,
    counter-clockwise about it, timing law as loops: :math:`x_d = c + r(\cos\phi\,e_1 + \sin\phi\,e_2)`,
    :math:`e_1 = (x_0 - c)/r`, :math:`e_2 = \hat n \times e_1`, :math:`\phi = 2\pi s(t/T)`. The offset
    ``start − center`` must lie in the plane (``ValueError`` otherwise)."""

    def __init__(self, start: ArrayLike, center: ArrayLike, normal: ArrayLike, period: float = 1.0):
        self.start, self.center, self.period = np.asarray(start, float), np.asarray(center, float), float(period)
        offset, normal = self.start - self.center, np.asarray(normal, float)
        self.radius = float(np.linalg.norm(offset))
        self.normal = normal / np.linalg.norm(normal)
        if not abs(float(offset @ self.normal)) <= 1e-9 * max(self.radius, 1.0):
            raise ValueError(
                f"tracking.circle_center {np.round(-offset, 6).tolist()} m does not lie in the plane of "
                f"tracking.circle_normal {np.round(self.normal, 6).tolist()}: give an offset at right angles to it"
            )
        self._e1 = offset / self.radius
        self._e2 = np.cross(self.normal, self._e1)

    def position(self, t: ArrayLike) -> np.ndarray:
        s, _ = timing_law(np.asarray(t, float) / self.period)
        angle = (TWO_PI * s)[..., None]
        return self.center + self.radius * (np.cos(angle) * self._e1 + np.sin(angle) * self._e2)

    def velocity(self, t: float) -> np.ndarray:
        s, ds = timing_law_at(float(t) / self.period)
        angle, speed = TWO_PI * s, self.radius * TWO_PI * ds / self.period
        return speed * (math.cos(angle) * self._e2 - math.sin(angle) * self._e1)


__all__ = ["PeriodicSeries", "SpatialCircle", "SpatialLoopImage"]
