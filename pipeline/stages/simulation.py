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
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from ..errors import StageError
from ..loops.family import PlaneLoop
from ..model.arm import FreeFloatingArm
from ..settings import SimulationSettings
from .trajectory import DIFFERENTIATION_STEP, Trajectory, differentiate, sample_trajectory, timing_law, timing_law_at

RTOL = 1e-12
ATOL = 1e-12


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


def base_rhs(arm: FreeFloatingArm, drive: LoopDrive) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side f(t, y) of the base equations, y = (x0, y0, θ0), with the joints on the loop."""

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        theta, rate = drive.at(t)
        return arm.base_velocity_map_at(theta, y[2]) @ rate

    return rhs


@dataclass
class CycleSimulationResult:
    """Cycles of one loop: the base's change per cycle, the end effector's closure, the checks."""

    name: str  #: which loop ("initial", "converged", ...)
    loop: PlaneLoop
    cycles: int
    period: float  #: s per cycle
    trajectory: Trajectory
    theta0_change_per_cycle: np.ndarray  #: (cycles,) rad
    ee_closure_per_cycle: np.ndarray  #: (cycles,) m
    rhs_evaluations: int
    integrator: str

    @property
    def theta0_drift_per_cycle(self) -> float:
        """Mean θ0 change per cycle, rad."""
        return float(np.mean(self.theta0_change_per_cycle))

    @property
    def ee_drift_per_cycle(self) -> float:
        """Mean end-effector closure error per cycle, m."""
        return float(np.mean(self.ee_closure_per_cycle))

    def to_json(self) -> dict[str, Any]:
        return {
            "theta0_drift_per_cycle": self.theta0_drift_per_cycle,
            "ee_drift_per_cycle": self.ee_drift_per_cycle,
            "max_momentum": self.trajectory.max_momentum,
            "max_com_drift": self.trajectory.max_com_drift,
            "theta0_change_per_cycle": self.theta0_change_per_cycle.tolist(),
            "ee_closure_per_cycle": self.ee_closure_per_cycle.tolist(),
            "integrator": self.integrator,
        }


def simulate_cycles(
    arm: FreeFloatingArm,
    loop: PlaneLoop,
    base0: ArrayLike = (0.0, 0.0, 0.0),
    settings: SimulationSettings = SimulationSettings(),
    name: str = "loop",
    rtol: float = RTOL,
    atol: float = ATOL,
) -> CycleSimulationResult:
    """Drive the joints around ``loop`` for ``settings.cycles`` cycles from base pose ``base0``."""
    period, cycles, per = settings.period, settings.cycles, settings.samples_per_cycle
    drive = LoopDrive(loop, period)
    t_end = cycles * period
    sol = solve_ivp(
        base_rhs(arm, drive),
        (0.0, t_end),
        np.asarray(base0, float),
        method="DOP853",
        dense_output=True,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise StageError(f"cycle simulation: the integrator failed ({sol.message})")
    t = np.linspace(0.0, t_end, cycles * per + 1)
    theta, rate = drive(t)
    base = sol.sol(t).T
    base_rate = differentiate(sol.sol, t, DIFFERENTIATION_STEP * period, (0.0, t_end))
    traj = sample_trajectory(arm, t, theta, rate, base, base_rate)
    ends = np.arange(cycles + 1) * per
    return CycleSimulationResult(
        name=name,
        loop=loop,
        cycles=cycles,
        period=period,
        trajectory=traj,
        theta0_change_per_cycle=np.diff(traj.base[ends, 2]),
        ee_closure_per_cycle=np.linalg.norm(np.diff(traj.end_effector[ends], axis=0), axis=1),
        rhs_evaluations=int(sol.nfev),
        integrator=f"scipy solve_ivp DOP853, rtol={rtol:g}, atol={atol:g}",
    )
