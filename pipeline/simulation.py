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

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .arm import FreeFloatingArm
from .errors import StageError
from .loop import TWO_PI, EllipticalLoop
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


class LoopDrive:
    r"""The joints driven around ``loop`` by the timing law, one cycle per ``period`` [s].

    :math:`\theta(t) = \theta_{loop}(s(t/T))` and :math:`\dot\theta(t) = \theta_{loop}'(s)\,\dot s/T`
    [rad, rad/s]. Calling it evaluates times of any shape (..., n); :meth:`at` evaluates one time
    on Python floats, for ODE right-hand sides (the same numbers, without numpy's per-call cost).
    """

    def __init__(self, loop: EllipticalLoop, period: float):
        self.loop, self.period = loop, float(period)
        (self._p, self._q), start = loop.plane, np.asarray(loop.start, float)
        u, v = loop.axes
        self._c = tuple(loop.center.tolist())
        self._au, self._bv = tuple((loop.a * u).tolist()), tuple((loop.b * v).tolist())
        self._theta, self._rate = start, np.zeros_like(start)

    def __call__(self, t):
        s, ds = timing_law(np.asarray(t, float) / self.period)
        return self.loop.points(s), self.loop.tangent(s) * (ds / self.period)[..., None]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """θ(t), θ̇(t), each (n,), at one time t [s]."""
        w = TWO_PI * t / self.period
        angle = w - math.sin(w)  # 2π s(τ)
        speed = TWO_PI * (1.0 - math.cos(w)) / self.period  # 2π ds/dt
        cs, sn = math.cos(angle), math.sin(angle)
        (cx, cy), (ux, uy), (vx, vy) = self._c, self._au, self._bv
        theta, rate = self._theta.copy(), self._rate.copy()
        theta[self._p], theta[self._q] = cx + cs * ux + sn * vx, cy + cs * uy + sn * vy
        rate[self._p], rate[self._q] = speed * (cs * vx - sn * ux), speed * (cs * vy - sn * uy)
        return theta, rate


def base_rhs(arm: FreeFloatingArm, drive: LoopDrive):
    """Right-hand side f(t, y) of the base equations, y = (x0, y0, θ0), with the joints on the loop."""

    def rhs(t, y):
        theta, rate = drive.at(t)
        g, _ = arm.momentum_map_at(theta, y[2])
        return g @ rate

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
    drive = LoopDrive(loop, period)
    t_end = cycles * period
    t_eval = np.linspace(0.0, t_end, cycles * samples_per_cycle + 1)
    sol = solve_ivp(base_rhs(arm, drive), (0.0, t_end), np.asarray(base0, float), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise StageError(f"cycle simulation: the integrator failed ({sol.message})")
    theta, rate = drive(sol.t)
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
