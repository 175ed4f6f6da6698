r"""Cycle simulation (Sec. V): drive the joints around a loop and integrate the base.

The joints follow the loop with the timing law of :func:`pipeline.trajectory.timing_law`,
one cycle per ``period`` seconds: :math:`\theta(t) = \theta_{loop}(s(t/T))`. The base obeys
conservation of linear and angular momentum (zero initially),

.. math:: (\dot x_0, \dot y_0, \dot\theta_0) = G(\theta_0, \theta)\,\dot\theta,

integrated with scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-12 by default). Per cycle the
result gives the change of θ0 (ζ for a holonomic loop: zero) and the end-effector closure
error ‖x_E(kT) − x_E((k−1)T)‖.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .arm import FreeFloatingArm
from .errors import StageError
from .loop import EllipticalLoop
from .trajectory import Trajectory, sample_trajectory, timing_law

RTOL = 1e-12
ATOL = 1e-12


@dataclass
class CycleSimulationResult:
    cycles: int
    period: float  #: s per cycle
    trajectory: Trajectory
    theta0_change_per_cycle: np.ndarray  #: (cycles,) rad
    ee_closure_per_cycle: np.ndarray  #: (cycles,) m
    theta0_drift_per_cycle: float  #: mean θ0 change per cycle, rad
    ee_drift_per_cycle: float  #: mean end-effector closure error per cycle, m
    max_momentum: float  #: largest |px|, |py|, |Lz| along the motion
    max_com_drift: float  #: largest distance of the system CoM from where it started, m
    rhs_evaluations: int
    integrator: str


def loop_motion(loop: EllipticalLoop, t, period: float):
    """Joint angles and rates (..., n) of the loop driven by the timing law at times t [s]."""
    s, ds = timing_law(np.asarray(t, float) / period)
    return loop.points(s), loop.tangent(s) * (ds / period)[..., None]


def base_rhs(arm: FreeFloatingArm, loop: EllipticalLoop, period: float):
    """Right-hand side f(t, y) of the base equations, y = (x0, y0, θ0), with the joints on the loop."""
    plane = list(loop.plane)

    def rhs(t, y):
        theta, rate = loop_motion(loop, t, period)
        g, _ = arm.momentum_map_at(theta, y[2])
        return g[:, plane] @ rate[plane]

    return rhs


def simulate_cycles(
    arm: FreeFloatingArm,
    loop: EllipticalLoop,
    base0=(0.0, 0.0, 0.0),
    cycles: int = 20,
    period: float = 1.0,
    samples_per_cycle: int = 100,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> CycleSimulationResult:
    """Drive the joints around ``loop`` for ``cycles`` cycles from base pose ``base0``."""
    rhs = base_rhs(arm, loop, period)
    t_end = cycles * period
    t_eval = np.linspace(0.0, t_end, cycles * samples_per_cycle + 1)
    sol = solve_ivp(rhs, (0.0, t_end), np.asarray(base0, float), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise StageError(f"cycle simulation: the integrator failed ({sol.message})")
    theta, rate = loop_motion(loop, sol.t, period)
    traj = sample_trajectory(arm, sol.t, theta, rate, sol.y.T)
    ends = np.arange(cycles + 1) * samples_per_cycle
    d_theta0 = np.diff(traj.base[ends, 2])
    closure = np.linalg.norm(np.diff(traj.end_effector[ends], axis=0), axis=1)
    com_drift = np.linalg.norm(traj.center_of_mass - traj.center_of_mass[0], axis=1)
    return CycleSimulationResult(
        cycles=cycles,
        period=period,
        trajectory=traj,
        theta0_change_per_cycle=d_theta0,
        ee_closure_per_cycle=closure,
        theta0_drift_per_cycle=float(np.mean(d_theta0)),
        ee_drift_per_cycle=float(np.mean(closure)),
        max_momentum=traj.max_momentum,
        max_com_drift=float(np.max(com_drift)),
        rhs_evaluations=int(sol.nfev),
        integrator=f"scipy solve_ivp DOP853, rtol={rtol:g}, atol={atol:g}",
    )
