r"""Cycle simulation (Sec. V): drive the joints around a loop and integrate the base.

The joints follow the loop with the timing law of :func:`pipeline.loops.timing.timing_law`,
one cycle per ``period`` seconds: :math:`\theta(t) = \theta_{loop}(s(t/T))`. The base obeys
conservation of linear and angular momentum (zero initially),

.. math:: (\dot x_0, \dot y_0, \dot\theta_0) = G(\theta_0, \theta)\,\dot\theta,

integrated with scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-12). Per cycle the result gives
the change of θ0 (ζ of the loop; zero for a holonomic loop) and the end-effector closure error
‖x_E(kT) − x_E((k−1)T)‖. The momentum of every sample is recomputed from the integrated motion
(see :mod:`pipeline.motion.trajectory`), an independent check of the integration.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import StageError
from ..loops.family import PlaneLoop
from ..loops.timing import timing_law
from ..model.planar import PlanarArm
from ..motion.drive import ATOL, RTOL, BaseQuadrature, LoopDrive, SpinQuadrature, base_rhs
from ..motion.trajectory import DIFFERENTIATION_STEP, Trajectory, differentiate, sample_trajectory
from ..results.simulation import CycleSimulationResult
from ..settings import Conditions, SimulationSettings


def simulate_cycles(
    arm: PlanarArm,
    loop: PlaneLoop,
    settings: SimulationSettings = SimulationSettings(),
    *,
    conditions: Conditions = Conditions(),
    name: str = "loop",
    rtol: float = RTOL,
    atol: float = ATOL,
) -> CycleSimulationResult:
    """Drive the joints around ``loop`` for ``settings.cycles`` cycles of ``settings.period`` from the base pose
    of ``conditions``.

    ``settings.integrator``: ``"quadrature"`` (default) integrates θ0 by :class:`BaseQuadrature` and
    puts the base where the system CoM stays put (zero linear momentum); ``"ode"`` integrates the
    momentum equations with ``solve_ivp`` (DOP853, ``rtol``, ``atol``). Either way the base rates
    of the momentum check are derivatives of the computed motion, not G θ̇. With the angular momentum
    L0 of ``conditions`` [kg·m²/s] about the CoM (:class:`SpinQuadrature`, :func:`base_rhs`) each cycle's
    turn is ζ (geometric) plus L0 ∫ dt/I (dynamic), and the momentum check checks L = L0.
    """
    period, cycles, per = settings.period, settings.cycles, settings.samples_per_cycle
    drive = LoopDrive(loop, period)
    t_end = cycles * period
    t = np.linspace(0.0, t_end, cycles * per + 1)
    theta, rate = drive(t)
    base0, momentum = np.asarray(conditions.base, float), conditions.momentum
    com = arm.kinematics(loop.start, base0).center_of_mass
    spin = SpinQuadrature(arm, loop) if momentum else None
    quadrature = BaseQuadrature(arm, loop) if settings.integrator == "quadrature" or spin is not None else None
    if settings.integrator == "quadrature":
        assert quadrature is not None
        pose = _quadrature_pose(
            arm, loop, quadrature, spin=spin, period=period, base0=base0, momentum=momentum, com=com
        )
        evaluations, integrator = quadrature.nodes, f"Fourier quadrature of g·θ′, {quadrature.nodes} nodes per cycle"
    else:
        pose, evaluations = _ode_pose(base_rhs(arm, drive, momentum, com), t_end, base0, rtol, atol=atol)
        integrator = f"scipy solve_ivp DOP853, rtol={rtol:g}, atol={atol:g}"
    base = pose(t).T
    base_rate = differentiate(pose, t, DIFFERENTIATION_STEP * period, (0.0, t_end))
    traj = sample_trajectory(arm, t, theta, rate, base=base, base_rate=base_rate, angular_momentum=momentum)
    parts = {}
    if spin is not None and quadrature is not None:
        parts = {"geometric_per_cycle": quadrature.zeta, "dynamic_per_cycle": momentum * period * spin.mean}
    return cycles_of(
        name,
        loop,
        traj,
        cycles=cycles,
        period=period,
        samples_per_cycle=per,
        evaluations=evaluations,
        integrator=integrator,
        **parts,
    )


def _ode_pose(
    rhs: Callable[[float, np.ndarray], np.ndarray], t_end: float, base0: np.ndarray, rtol: float, *, atol: float
) -> tuple[Callable[[np.ndarray], np.ndarray], int]:
    """The base pose (3, T) at times (T,) [s] from ``solve_ivp`` (DOP853, its dense output) on the momentum
    equations ``rhs``, and its right-hand side evaluations."""
    sol = solve_ivp(rhs, (0.0, t_end), base0, method="DOP853", dense_output=True, rtol=rtol, atol=atol)
    if not sol.success:
        raise StageError(f"cycle simulation: the integrator failed ({sol.message})")
    return sol.sol, int(sol.nfev)


def _quadrature_pose(
    arm: PlanarArm,
    loop: PlaneLoop,
    quadrature: BaseQuadrature,
    *,
    spin: SpinQuadrature | None,
    period: float,
    base0: np.ndarray,
    momentum: float,
    com: np.ndarray,
) -> Callable[[np.ndarray], np.ndarray]:
    """The base pose (3, T) at times (T,) [s] from the quadratures: θ0 = θ0(0) + Φ(s) (+ L0 T Ψ(τ)), and the
    base where the system CoM ``com`` stays."""

    def pose(times: np.ndarray) -> np.ndarray:
        s, _ = timing_law(times / period)
        angles = base0[2] + quadrature(s)
        if spin is not None:
            angles = angles + momentum * period * spin(times / period)
        return arm.base_for_center_of_mass(loop.points(s), angles, com).T

    return pose


def cycles_of(
    name: str,
    loop: PlaneLoop,
    trajectory: Trajectory,
    *,
    cycles: int,
    period: float,
    samples_per_cycle: int,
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
        nfev=evaluations,
        integrator=integrator,
        **parts,
    )
