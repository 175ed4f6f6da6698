r"""Closed workspace paths x_d(t) for tracking: the image C_W of a joint loop, and a circle.

A path has a ``period`` [s], ``position(t)`` (batched, m) and ``velocity(t)`` on Python floats (m/s,
for ODE right-hand sides); :class:`WorkspacePath` is that protocol, which a new path implements.
"""

from __future__ import annotations

import cmath
import math
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import TWO_PI, PlaneLoop
from ..loops.timing import timing_law, timing_law_at
from ..model.planar import PlanarArm
from ..settings import Conditions
from .drive import BaseQuadrature, SpinQuadrature, converged_spectrum


class WorkspacePath(Protocol):
    """A closed end-effector path x_d(t) of period ``period`` [s]."""

    period: float

    def position(self, t: ArrayLike) -> np.ndarray:
        """x_d(t), shape (..., 2), m."""
        ...

    def velocity(self, t: float) -> tuple[float, float]:
        """ẋ_d(t) [m/s] at one time, as Python floats (for ODE right-hand sides)."""
        ...


class LoopImage:
    r"""C_W: the closed end-effector path traced by one cycle of a holonomic joint loop C_J.

    Along the loop (parameter σ ∈ [0, 1)) the base follows from the quadrature of
    :class:`~pipeline.motion.drive.BaseQuadrature` and the fixed CoM, so x_E(σ) is a
    1-periodic function, known at N nodes and kept as its Fourier series (N doubled until the
    harmonics from N/4 up are below 1e-15 of the largest; those are dropped). With the timing
    law, :math:`x_d(t) = x_E(s(t/T))` and
    :math:`\dot x_d = x_E'(s)\,\dot s / T`: no model call at tracking time; the base starts at the pose
    of ``conditions``. With angular momentum L0 (``conditions.momentum``, kg·m²/s) the base's turn also
    holds L0 ∫ dt/I, which depends on the time: the series is then of x_E(t/T) in the time itself, and
    closes only where the loop's net turn is zero.
    ``end_effector`` is the index of the end effector whose image this is (of the arm's several).
    """

    def __init__(
        self,
        arm: PlanarArm,
        loop: PlaneLoop,
        period: float = 1.0,
        *,
        conditions: Conditions = Conditions(),
        nodes: int = 64,
        end_effector: int = 0,
    ):
        self.period = float(period)
        base0, momentum = np.asarray(conditions.base, float), conditions.momentum
        quadrature = BaseQuadrature(arm, loop)
        self.loop, self._quadrature, self._theta0 = loop, quadrature, float(base0[2])
        self.momentum = float(momentum)
        self._spin = SpinQuadrature(arm, loop) if momentum else None
        com = arm.kinematics(loop.start, base0).center_of_mass

        def image(x: np.ndarray) -> np.ndarray:
            """x_E (N, 2) of end effector ``end_effector`` at loop parameters x, or at times τ = x with
            angular momentum."""
            sigma = timing_law(x)[0] if self._in_time else x
            theta = loop.points(sigma)
            turn = self._turn(sigma, x) if self._in_time else quadrature(sigma)
            base = arm.base_for_center_of_mass(theta, base0[2] + turn, com)
            return arm.kinematics(theta, base).end_effectors[:, end_effector]

        keep, _ = converged_spectrum(image, nodes, 4096, lambda _, c: max(1.0, float(np.max(np.abs(c)))))
        self._mean = keep[0].real
        self._k = np.arange(1, len(keep))
        self._cos, self._sin = 2 * keep[1:].real, -2 * keep[1:].imag  # (K, 2)
        self._w = 2 * np.pi * self._k
        # x'(s) = Re Σ_k D_k z^k with z = e^{2πis}, D_k = w_k (b_k + i a_k) per coordinate: Horner's rule
        derivative = self._w[:, None] * (self._sin + 1j * self._cos)  # (K, 2)
        self._horner = derivative[::-1, 0].tolist(), derivative[::-1, 1].tolist()

    @property
    def _in_time(self) -> bool:
        """With angular momentum the base's turn depends on the time, not only on σ: the series is in τ = t/T."""
        return self._spin is not None

    def _turn(self, sigma: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """θ0 − θ0(0) [rad] at loop parameter σ reached at time τ = t/T: the geometric part Φ(σ), and
        with angular momentum the dynamic part L0 T Ψ(τ) (:class:`~pipeline.motion.drive.SpinQuadrature`)."""
        turn = self._quadrature(sigma)
        if self._spin is not None:
            turn = turn + self.momentum * self.period * self._spin(tau)
        return turn

    def joints(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """The loop itself at one time: θ*(t) (n,), θ̇*(t) (n,) and the base angle θ0*(t) [rad, rad/s, rad]."""
        s, ds = timing_law_at(float(t) / self.period)
        theta, tangent = self.loop.at(s)
        return theta, tangent * (ds / self.period), self._theta0 + float(self._turn(s, float(t) / self.period))

    def _series(self, sigma: np.ndarray, derivative: bool) -> np.ndarray:
        w = self._w * sigma[..., None]
        if derivative:
            return (-np.sin(w) * self._w) @ self._cos + (np.cos(w) * self._w) @ self._sin
        return self._mean + np.cos(w) @ self._cos + np.sin(w) @ self._sin

    def position(self, t: ArrayLike) -> np.ndarray:
        tau = np.asarray(t, float) / self.period
        s = tau if self._in_time else timing_law(tau)[0]
        return self._series(np.asarray(s), False)

    def velocity(self, t: float) -> tuple[float, float]:
        """ẋ_d(t) [m/s] on Python floats: each coordinate's series in z = e^{2πis} by Horner's rule
        (K ≲ 100 harmonics, rounding ~K·1e-16); in z = e^{2πiτ} with angular momentum."""
        tau = float(t) / self.period
        s, ds = (tau, 1.0) if self._in_time else timing_law_at(tau)
        z = cmath.exp(2j * math.pi * s)
        hx, hy = self._horner
        vx = vy = 0j
        for dx, dy in zip(hx, hy):
            vx = vx * z + dx
            vy = vy * z + dy
        f = ds / self.period
        return (vx * z).real * f, (vy * z).real * f


class Circle:
    """The circle: counter-clockwise about ``center`` [m] through ``start`` [m], timing law as loops.

    Closed in the workspace but, in general, not the image of a holonomic loop: Sec. IV's
    other case, whose joints need not come back.
    """

    def __init__(self, start: ArrayLike, center: ArrayLike, period: float = 1.0):
        self.start, self.center, self.period = np.asarray(start, float), np.asarray(center, float), float(period)
        offset = self.start - self.center
        self.radius = float(np.hypot(*offset))
        self._phase = float(np.arctan2(offset[1], offset[0]))

    def position(self, t: ArrayLike) -> np.ndarray:
        s, _ = timing_law(np.asarray(t, float) / self.period)
        angle = self._phase + TWO_PI * s
        return self.center + self.radius * np.stack([np.cos(angle), np.sin(angle)], -1)

    def velocity(self, t: float) -> tuple[float, float]:
        s, ds = timing_law_at(float(t) / self.period)
        angle = self._phase + TWO_PI * s
        speed = self.radius * TWO_PI * ds / self.period
        return -speed * math.sin(angle), speed * math.cos(angle)
