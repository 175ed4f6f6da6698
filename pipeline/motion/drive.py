r"""The base's motion along a joint loop: the drive, its right-hand side, and periodic quadratures.

A :class:`LoopDrive` moves the joints around a loop with the timing law of
:func:`pipeline.loops.timing.timing_law`, one cycle per ``period`` seconds. The base obeys the
conservation of momentum, :math:`(\dot x_0, \dot y_0, \dot\theta_0) = G(\theta_0, \theta)\,\dot\theta`
(:func:`base_rhs`, for scipy's ``solve_ivp``), plus with angular momentum L0 the spin's twist
(:func:`spin_twist`). The turn of the base per cycle is a periodic integral over the loop
(:class:`BaseQuadrature`; the spin's part :class:`SpinQuadrature`), by the trapezoid rule with
nodes doubled until the integrand's spectrum has decayed (:func:`converged_spectrum`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..loops.timing import timing_law, timing_law_at
from ..model.planar import PlanarArm

RTOL = 1e-12
ATOL = 1e-12
QUADRATURE_NODES = 32  #: first node count of the base quadrature (doubled until its spectrum has decayed)
MAX_QUADRATURE_NODES = 4096


class LoopDrive:
    r"""The joints driven around ``loop`` by the timing law, one cycle per ``period`` [s].

    :math:`\theta(t) = \theta_{loop}(s(t/T))` and :math:`\dot\theta(t) = \theta_{loop}'(s)\,\dot s/T`
    [rad, rad/s]. Calling it evaluates times of any shape (..., n); :meth:`at` evaluates one time
    on Python floats, for ODE right-hand sides (the same numbers, without numpy's per-call cost).
    """

    def __init__(self, loop: PlaneLoop, period: float):
        self.loop, self.period = loop, float(period)

    def __call__(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        s, ds = timing_law(np.asarray(t, float) / self.period)
        return self.loop.points(s), self.loop.tangent(s) * (ds / self.period)[..., None]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """θ(t), θ̇(t), each (n,), at one time t [s]."""
        s, ds = timing_law_at(t / self.period)
        theta, tangent = self.loop.at(s)
        return theta, tangent * (ds / self.period)


def base_rhs(
    arm: PlanarArm, drive: LoopDrive, momentum: float = 0.0, com: ArrayLike = (0.0, 0.0)
) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side f(t, y) of the base equations, y = (x0, y0, θ0), with the joints on the loop.

    With angular momentum L0 = ``momentum`` [kg·m²/s] about the system CoM ``com`` [m] (fixed: the
    linear momentum is zero) the whole system also turns about the CoM at L0/I(θ): the base by
    θ̇0 = g·θ̇ + L0/I and its origin p0 by (L0/I) ẑ × (p0 − c)."""

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        theta, rate = drive.at(t)
        v = arm.base_velocity_map_and_jacobian_at(theta, y[2])[0] @ rate
        return v + spin_twist(arm, theta, y, com, momentum=momentum) if momentum else v

    return rhs


def spin_twist(arm: PlanarArm, theta: ArrayLike, base: ArrayLike, com: ArrayLike, *, momentum: float) -> np.ndarray:
    """(ẋ0, ẏ0, θ̇0) [m/s, m/s, rad/s] the angular momentum L0 = ``momentum`` [kg·m²/s] adds to the base:
    the whole system turning about its CoM ``com`` [m] at L0/I(θ), so the base origin p0 = ``base[:2]``
    moves by (L0/I) ẑ × (p0 − c)."""
    (x0, y0), (cx, cy) = np.asarray(base, float)[:2], np.asarray(com, float)
    spin = momentum / float(arm.locked_inertia(theta))
    return spin * np.array([-(y0 - cy), x0 - cx, 1.0])


def converged_spectrum(
    sample: Callable[[np.ndarray], np.ndarray],
    nodes: int,
    most: int,
    scale: Callable[[np.ndarray, np.ndarray], float],
) -> tuple[np.ndarray, int]:
    r"""The Fourier coefficients :math:`c_k` (``rfft`` / N, along the first axis) of a 1-periodic
    function from its values at N = ``nodes``, 2·``nodes``, ... equally spaced σ, N doubled until the
    harmonics from N/4 up are below 1e-15·``scale(values, c)`` or N reaches ``most``. Returns the
    harmonics below N/4 when that held (the others are rounding), else all below the Nyquist
    frequency; and N."""
    while True:
        values = sample(np.arange(nodes) / nodes)
        c = np.fft.rfft(values, axis=0) / nodes
        converged = np.max(np.abs(c[nodes // 4 :])) <= 1e-15 * scale(values, c)
        if converged or nodes >= most:
            return c[: nodes // 4 if converged else (nodes + 1) // 2], nodes
        nodes *= 2


class PeriodicIntegral:
    r"""The antiderivative of a 1-periodic h by spectral quadrature: :math:`\Phi(\sigma) = \int_0^\sigma h`.

    From h at N nodes (:func:`numpy.fft.rfft`), :math:`h = \bar h + \sum_k A_k\cos 2\pi k\sigma +
    B_k\sin 2\pi k\sigma` and :math:`\Phi(\sigma) = \bar h\sigma + \sum_k [A_k \sin 2\pi k\sigma +
    B_k (1 - \cos 2\pi k\sigma)] / 2\pi k`: exact to rounding once the spectrum of h has decayed,
    which N is doubled until it has (the top quarter of the coefficients below 1e-15 of |h|; the
    series keeps the harmonics below N/4).
    """

    def __init__(self, sample: Callable[[np.ndarray], np.ndarray], nodes: int = QUADRATURE_NODES):
        c, self.nodes = converged_spectrum(
            sample, nodes, MAX_QUADRATURE_NODES, lambda h, _: max(float(np.max(np.abs(h))), 1e-300)
        )
        self.mean = float(c[0].real)  #: the mean of h over a period: Φ(σ + 1) − Φ(σ)
        keep = c[1:]
        k = np.arange(1, len(keep) + 1)
        a, b = 2 * keep.real / (2 * np.pi * k), -2 * keep.imag / (2 * np.pi * k)
        self._k = k
        # Φ(σ) = h̄σ + Σ b_k/2πk + Re Σ_k (−b_k − i a_k)/2πk · e^{2πikσ}
        self._offset = float(np.sum(b))
        self._coefficients = -b - 1j * a

    def __call__(self, sigma: ArrayLike) -> np.ndarray:
        """Φ(σ) at σ (any shape; σ beyond 1 counts whole periods)."""
        sigma = np.asarray(sigma, float)
        waves = np.exp((2j * np.pi) * (sigma[..., None] * self._k))
        return self.mean * sigma + self._offset + (waves @ self._coefficients).real


class BaseQuadrature(PeriodicIntegral):
    """θ0 along a loop: :math:`\theta_0(\\sigma) = \theta_0(0) + \\Phi(\\sigma)`, the
    :class:`PeriodicIntegral` of the loop's integrand h(σ) = g(θ(σ))·θ′(σ); its mean is ζ."""

    def __init__(self, arm: PlanarArm, loop: PlaneLoop, nodes: int = QUADRATURE_NODES):
        super().__init__(lambda sigma: np.sum(arm.connection(loop.points(sigma)) * loop.tangent(sigma), axis=-1), nodes)
        self.zeta = self.mean  #: ζ of the loop, rad


class SpinQuadrature(PeriodicIntegral):
    r"""The dynamic part of θ0 with angular momentum L0 [kg·m²/s] about the CoM:
    :math:`L_0 \int_0^t dt'/I(\theta(t')) = L_0 T\,\Psi(\tau)`, τ = t/T, with Ψ the
    :class:`PeriodicIntegral` of 1/I(θ_loop(s(τ))) [1/(kg·m²)] (periodic in τ: the timing law s
    advances by one cycle per cycle); per cycle it turns the base by L0·T·mean."""

    def __init__(self, arm: PlanarArm, loop: PlaneLoop, nodes: int = QUADRATURE_NODES):
        super().__init__(lambda tau: 1.0 / arm.locked_inertia(loop.points(timing_law(tau)[0])), nodes)
