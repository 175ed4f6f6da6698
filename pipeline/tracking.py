r"""Workspace tracking (Sec. IV): follow a closed end-effector path with J_G⁺.

Resolved-motion-rate control, Eq. (12), with an optional proportional gain K [1/s] on the
end-effector error (K = 0 by default, as in the note):

.. math:: \dot\theta = J_G^{+}(\theta_0, \theta)\,\big(\dot x_d(t) + K\,(x_d(t) - x_E)\big),
          \qquad J_G^{+} = J_G^T (J_G J_G^T)^{-1},

integrated together with the base equations :math:`(\dot x_0, \dot y_0, \dot\theta_0) =
G\,\dot\theta` by ``solve_ivp`` (DOP853, rtol = atol = 1e-12). For n = 2 J_G⁺ = J_G⁻¹ and the
motion is fixed by Eq. (11) alone: tracking the image C_W of a holonomic loop C_J retraces C_J.
For n > 2 the pseudoinverse adds n − 2 velocity constraints (no motion in the null space of
J_G), and the joints need not come back.

A dynamic singularity on the way (|det J_G|, or σ_min for n > 2, below ``singular_threshold``)
stops the integration; the result says where (time and configuration) with success = False.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .arm import FreeFloatingArm
from .loop import TWO_PI, EllipticalLoop
from .simulation import ATOL, RTOL, LoopDrive, base_rhs
from .singularity import jacobian_measure
from .trajectory import Trajectory, sample_trajectory, timing_law

TRACKING_SINGULAR_THRESHOLD = 1e-3  #: m² (n = 2) or m (n > 2)


class LoopImage:
    """C_W: the closed end-effector path traced by one cycle of a joint loop C_J.

    The base motion of that cycle is integrated once (``solve_ivp`` with dense output);
    then x_d(t) = x_E(θ(t), base(t)) and ẋ_d(t) = J_G(θ0(t), θ(t)) θ̇(t), periodic in t.
    """

    def __init__(self, arm: FreeFloatingArm, loop: EllipticalLoop, base0, period: float = 1.0):
        self.arm, self.period = arm, period
        self.drive = LoopDrive(loop, period)
        self._base = solve_ivp(base_rhs(arm, self.drive), (0.0, period), np.asarray(base0, float), method="DOP853",
                               dense_output=True, rtol=RTOL, atol=ATOL).sol

    def position(self, t) -> np.ndarray:
        """x_d(t), shape (..., 2), m."""
        tau = np.mod(np.asarray(t, float), self.period)
        theta, _ = self.drive(tau)
        return self.arm.end_effector_position(theta, self._base(tau).T)

    def velocity(self, t: float) -> np.ndarray:
        """ẋ_d(t), shape (2,), m/s (one time: for the ODE right-hand side)."""
        tau = float(t) % self.period
        theta, rate = self.drive.at(tau)
        _, j_g = self.arm.momentum_map_at(theta, float(self._base(tau)[2]), jacobian=True)
        return j_g @ rate


class Circle:
    """A counter-clockwise circle about ``center`` [m] through ``start`` [m], timing law as loops.

    Closed in the workspace but, in general, not the image of a holonomic loop: the contrast
    of Sec. IV.
    """

    def __init__(self, start, center, period: float = 1.0):
        self.start, self.center, self.period = np.asarray(start, float), np.asarray(center, float), period
        offset = self.start - self.center
        self.radius = float(np.hypot(*offset))
        self._phase = float(np.arctan2(offset[1], offset[0]))

    def position(self, t) -> np.ndarray:
        s, _ = timing_law(np.asarray(t, float) / self.period)
        angle = self._phase + TWO_PI * s
        return self.center + self.radius * np.stack([np.cos(angle), np.sin(angle)], -1)

    def velocity(self, t: float) -> np.ndarray:
        s, ds = timing_law(t / self.period)
        angle = self._phase + TWO_PI * s
        return self.radius * TWO_PI * ds / self.period * np.array([-np.sin(angle), np.cos(angle)])


def resolved_rates(j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    r"""Joint rates :math:`J_G^{+}\dot x = J_G^T (J_G J_G^T)^{-1} \dot x` [rad/s] for one (2, n) J_G.

    :math:`J_G J_G^T` is 2×2 for every n and is inverted in closed form.
    """
    (p, r), (_, s) = (j_g @ j_g.T).tolist()
    x, y = xdot.tolist()
    det = p * s - r * r
    return j_g.T @ np.array([(s * x - r * y) / det, (p * y - r * x) / det])


@dataclass
class TrackingResult:
    success: bool
    message: str
    cycles: int
    period: float
    gain: float  #: feedback gain K, 1/s
    trajectory: Trajectory
    reference: np.ndarray  #: (T, 2) x_d at the samples, m
    tracking_error: np.ndarray  #: (T,) ‖x_E − x_d‖, m
    joint_drift: np.ndarray  #: (n + 1,) Δθ0, Δθ1, ..., Δθn after the last completed cycle, rad
    state_per_cycle: np.ndarray  #: (cycles + 1, n + 1) θ0, θ at the start of each cycle
    max_tracking_error: float
    min_abs_det_jacobian: float  #: smallest |det J_G| (σ_min for n > 2) at the samples (the last one: where it stopped)
    rhs_evaluations: int


def track(
    arm: FreeFloatingArm,
    path,
    theta_start,
    base0,
    cycles: int = 10,
    gain: float = 0.0,
    samples_per_cycle: int = 100,
    singular_threshold: float = TRACKING_SINGULAR_THRESHOLD,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> TrackingResult:
    """Track the closed path ``path`` (``position(t)``, ``velocity(t)``, ``period``) for ``cycles``."""
    n = arm.n
    period = path.period

    def joint_rates(t, y):
        base, theta = y[:3], y[3:]
        g, j_g = arm.momentum_map_at(theta, base[2], jacobian=True)
        xdot = path.velocity(t)
        if gain:
            x_e = arm.end_effector_position(theta, base)
            xdot = xdot + gain * (path.position(t) - x_e)
        return g, j_g, resolved_rates(j_g, xdot)

    def rhs(t, y):
        g, _, rate = joint_rates(t, y)
        return np.concatenate([g @ rate, rate])

    def singular(t, y):
        _, j_g = arm.momentum_map_at(y[3:], y[2], jacobian=True)
        return abs(float(jacobian_measure(arm, j_g))) - singular_threshold

    singular.terminal = True
    singular.direction = -1

    y0 = np.concatenate([np.asarray(base0, float), np.asarray(theta_start, float)])
    t_end = cycles * period
    t_eval = np.linspace(0.0, t_end, cycles * samples_per_cycle + 1)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", t_eval=t_eval, events=singular,
                    rtol=rtol, atol=atol)
    times, states = sol.t, sol.y.T
    done = (len(times) - 1) // samples_per_cycle  # whole cycles among the regular samples
    success, message = True, f"tracked {cycles} cycles"
    if sol.status == 1:  # the singularity event: the motion ends there, and so do the samples
        t_hit, y_hit = sol.t_events[0][0], sol.y_events[0][0]
        times, states = np.append(times, t_hit), np.vstack([states, y_hit])
        success = False
        message = (
            f"dynamic singularity reached at t = {t_hit:.4f} s, θ = "
            f"({', '.join(f'{x:.4f}' for x in y_hit[3:])}) rad, θ0 = {y_hit[2]:.4f} rad "
            f"(|det J_G| or σ_min fell to {singular_threshold:g})"
        )
    elif not sol.success:
        success, message = False, f"tracking: the integrator failed ({sol.message})"
    rates = np.array([joint_rates(t, y)[2] for t, y in zip(times, states)]).reshape(-1, n)
    traj = sample_trajectory(arm, times, states[:, 3:], rates, states[:, :3])
    reference = path.position(times)
    error = np.linalg.norm(traj.end_effector - reference, axis=1)
    measure = jacobian_measure(arm, arm.generalized_jacobian(traj.theta))
    ends = np.arange(done + 1) * samples_per_cycle
    per_cycle = states[ends][:, 2:]
    return TrackingResult(
        success=success,
        message=message,
        cycles=int(done),
        period=period,
        gain=gain,
        trajectory=traj,
        reference=reference,
        tracking_error=error,
        joint_drift=per_cycle[-1] - per_cycle[0],
        state_per_cycle=per_cycle,
        max_tracking_error=float(np.max(error)),
        min_abs_det_jacobian=float(np.min(np.abs(measure))),
        rhs_evaluations=int(sol.nfev),
    )
