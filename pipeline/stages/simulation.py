r"""Cycle simulation (Sec. V): drive the joints around a loop and integrate the base.

The joints follow the loop with the timing law of :func:`pipeline.stages.trajectory.timing_law`,
one cycle per ``period`` seconds: :math:`\theta(t) = \theta_{loop}(s(t/T))`. The base obeys
conservation of linear and angular momentum (zero initially),

.. math:: (\dot x_0, \dot y_0, \dot\theta_0) = G(\theta_0, \theta)\,\dot\theta,

integrated with scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-12). Per cycle the result gives
the change of θ0 (ζ of the loop; zero for a holonomic loop) and the end-effector closure error
‖x_E(kT) − x_E((k−1)T)‖. The momentum of every sample is recomputed from the integrated motion
(see :mod:`pipeline.stages.trajectory`), an independent check of the integration.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ..errors import StageError
from ..loops.family import PlaneLoop
from ..model.arm import FreeFloatingArm
from ..results.simulation import CycleSimulationResult
from ..settings import SimulationSettings
from .trajectory import DIFFERENTIATION_STEP, Trajectory, differentiate, sample_trajectory, timing_law, timing_law_at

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
    arm: FreeFloatingArm, drive: LoopDrive, momentum: float = 0.0, com: ArrayLike = (0.0, 0.0)
) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side f(t, y) of the base equations, y = (x0, y0, θ0), with the joints on the loop.

    With angular momentum L0 = ``momentum`` [kg·m²/s] about the system CoM ``com`` [m] (fixed: the
    linear momentum is zero) the whole system also turns about the CoM at L0/I(θ): the base by
    θ̇0 = g·θ̇ + L0/I and its origin p0 by (L0/I) ẑ × (p0 − c)."""

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        theta, rate = drive.at(t)
        v = arm.base_velocity_map_and_jacobian_at(theta, y[2])[0] @ rate
        return v + spin_twist(arm, theta, y, com, momentum) if momentum else v

    return rhs


def spin_twist(arm: FreeFloatingArm, theta: ArrayLike, base: ArrayLike, com: ArrayLike, momentum: float) -> np.ndarray:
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

    def __init__(self, arm: FreeFloatingArm, loop: PlaneLoop, nodes: int = QUADRATURE_NODES):
        super().__init__(lambda sigma: np.sum(arm.connection(loop.points(sigma)) * loop.tangent(sigma), axis=-1), nodes)
        self.zeta = self.mean  #: ζ of the loop, rad


class SpinQuadrature(PeriodicIntegral):
    r"""The dynamic part of θ0 with angular momentum L0 [kg·m²/s] about the CoM:
    :math:`L_0 \int_0^t dt'/I(\theta(t')) = L_0 T\,\Psi(\tau)`, τ = t/T, with Ψ the
    :class:`PeriodicIntegral` of 1/I(θ_loop(s(τ))) [1/(kg·m²)] (periodic in τ: the timing law s
    advances by one cycle per cycle); per cycle it turns the base by L0·T·mean."""

    def __init__(self, arm: FreeFloatingArm, loop: PlaneLoop, nodes: int = QUADRATURE_NODES):
        super().__init__(lambda tau: 1.0 / arm.locked_inertia(loop.points(timing_law(tau)[0])), nodes)


def simulate_cycles(
    arm: FreeFloatingArm,
    loop: PlaneLoop,
    base0: ArrayLike = (0.0, 0.0, 0.0),
    settings: SimulationSettings = SimulationSettings(),
    name: str = "loop",
    rtol: float = RTOL,
    atol: float = ATOL,
    momentum: float = 0.0,
) -> CycleSimulationResult:
    """Drive the joints around ``loop`` for ``settings.cycles`` cycles from base pose ``base0``.

    ``settings.integrator``: ``"quadrature"`` (default) integrates θ0 by :class:`BaseQuadrature` and
    puts the base where the system CoM stays put (zero linear momentum); ``"ode"`` integrates the
    momentum equations with ``solve_ivp`` (DOP853, ``rtol``, ``atol``). Either way the base rates
    of the momentum check are derivatives of the computed motion, not G θ̇. ``momentum``: the angular
    momentum L0 [kg·m²/s] about the CoM (:class:`SpinQuadrature`, :func:`base_rhs`); each cycle's turn
    is then ζ (geometric) plus L0 ∫ dt/I (dynamic), and the momentum check checks L = L0.
    """
    period, cycles, per = settings.period, settings.cycles, settings.samples_per_cycle
    drive = LoopDrive(loop, period)
    t_end = cycles * period
    t = np.linspace(0.0, t_end, cycles * per + 1)
    theta, rate = drive(t)
    base0 = np.asarray(base0, float)
    com = arm.kinematics(loop.start, base0).center_of_mass
    spin = SpinQuadrature(arm, loop) if momentum else None
    quadrature = BaseQuadrature(arm, loop) if settings.integrator == "quadrature" or spin is not None else None
    if settings.integrator == "quadrature":
        assert quadrature is not None

        def pose(times: np.ndarray) -> np.ndarray:
            s, _ = timing_law(times / period)
            angles = base0[2] + quadrature(s)
            if spin is not None:
                angles = angles + momentum * period * spin(times / period)
            return arm.base_for_center_of_mass(loop.points(s), angles, com).T

        base = pose(t).T
        evaluations, integrator = quadrature.nodes, f"Fourier quadrature of g·θ′, {quadrature.nodes} nodes per cycle"
    else:
        sol = solve_ivp(
            base_rhs(arm, drive, momentum, com),
            (0.0, t_end),
            base0,
            method="DOP853",
            dense_output=True,
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise StageError(f"cycle simulation: the integrator failed ({sol.message})")
        pose = sol.sol
        base = sol.sol(t).T
        evaluations, integrator = int(sol.nfev), f"scipy solve_ivp DOP853, rtol={rtol:g}, atol={atol:g}"
    base_rate = differentiate(pose, t, DIFFERENTIATION_STEP * period, (0.0, t_end))
    traj = sample_trajectory(arm, t, theta, rate, base, base_rate, momentum)
    parts = {}
    if spin is not None and quadrature is not None:
        parts = {"geometric_per_cycle": quadrature.zeta, "dynamic_per_cycle": momentum * period * spin.mean}
    return cycles_of(name, loop, cycles, period, per, traj, evaluations, integrator, **parts)


def cycles_of(
    name: str,
    loop: PlaneLoop,
    cycles: int,
    period: float,
    samples_per_cycle: int,
    trajectory: Trajectory,
    evaluations: int,
    integrator: str,
    **parts: Any,
) -> CycleSimulationResult:
    """The result of ``cycles`` cycles sampled ``samples_per_cycle`` times each: Δθ0 and the end
    effector's closure from the samples at the cycles' ends; ``parts``: the optional fields (the turn's
    geometric and dynamic parts with angular momentum, and those of a plant driven by torques)."""
    ends = np.arange(cycles + 1) * samples_per_cycle
    return CycleSimulationResult(
        name=name,
        loop=loop,
        cycles=cycles,
        period=period,
        trajectory=trajectory,
        theta0_change_per_cycle=np.diff(trajectory.base[ends, 2]),
        ee_closure_per_cycle=np.linalg.norm(np.diff(trajectory.end_effector[ends], axis=0), axis=1),
        rhs_evaluations=evaluations,
        integrator=integrator,
        **parts,
    )
