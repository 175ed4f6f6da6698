r"""Workspace tracking of a spatial arm: follow a closed tool path in space with J_G⁺ on the task's rows.

Resolved-motion-rate control as in the plane (:mod:`pipeline.stages.tracking`, Eq. 12), on the task rows of
the generalized Jacobian (``robot.task``: the tool's three velocity rows, or all six with its angular velocity
held at zero), in the inertial frame:

.. math:: \dot\theta = \text{law}(t, \theta, J_G^{task}(\theta, R_0), \dot x^{task}_d),\qquad
          \dot x^{task}_d = (\dot x_d + K(x_d - x_E),\; 0_{\text{orientation}},\; 0_{\text{held}}),

and the base's attitude by the connection, :math:`\dot R_0 = R_0[\mathcal A(\theta)\dot\theta]_\times`,
integrated as the unit quaternion q (x, y, z, w), :math:`\dot q = \tfrac12\,q\otimes(\omega, 0)`, together
with θ by ``solve_ivp`` (DOP853, rtol = atol = 1e-12), one solve per cycle. Zero momentum keeps the system's
CoM where it started: the base's origin is :math:`c^* - R_0 c(\theta)`. For the pseudoinverse law
(:class:`~pipeline.motion.laws.Pseudoinverse`) the null space of the task rows is not used; the repetitive law
(:class:`~pipeline.motion.repetitive.Repetitive`) adds there the loop's own rate and feedback toward it, so that
tracking the image of a loop retraces the loop (its cycle-to-cycle correction is the planar arm's). Any law of
:data:`pipeline.registry.LAWS` tracks: its ``rates`` are asked with the inertial J_G rows and task velocity.

Per cycle the result gives the joints at each cycle's start (their drift), the base's rotation vector
:math:`\log(R_k^T R_{k+1})` and the tracking error ‖x_E − x_d‖. A dynamic singularity on the way (σ_min of the
task rows [m/rad] below the threshold) stops the integration; the result's ``stop`` says where (time, θ, σ_min).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from ..model.spatial import SpatialArm
from ..motion.attitude import angular_velocity
from ..motion.drive import ATOL, RTOL
from ..motion.laws import TrackingLaw
from ..motion.trajectory import DIFFERENTIATION_STEP, converged_rates, sample_trajectory
from ..registry import LAWS
from ..results.spatial_tracking import SpatialSingularityStop, SpatialTrackingResult
from ..settings import TrackingSettings
from .tracking import TRACKING_SINGULAR_THRESHOLD, within_budget

#: the rows of one end effector's six in J_G that each task watches
TASK_ROWS = {"position": (0, 1, 2), "pose": (0, 1, 2, 3, 4, 5)}


@dataclass(frozen=True)
class SpatialTask:
    """Which end effectors a 3-D tracking task moves (indices into the arm's): ``tracked`` follows x_d (and
    holds its orientation under ``task = "pose"``); the ``held`` ones keep zero velocity; ``per``: the rows of
    each one's six in J_G."""

    tracked: int
    held: tuple[int, ...]
    per: tuple[int, ...]

    @classmethod
    def of(cls, arm: SpatialArm, settings: TrackingSettings) -> SpatialTask:
        names = arm.end_effectors
        tracked = names.index(settings.end_effector or names[0])
        return cls(tracked, tuple(names.index(h) for h in settings.hold or ()), TASK_ROWS[arm.task])

    @property
    def rows(self) -> list[int]:
        """The task's rows of the stacked J_G (six per end effector)."""
        return [6 * e + r for e in (self.tracked, *self.held) for r in self.per]

    def velocity(self, xdot: np.ndarray) -> np.ndarray:
        """The task velocity: ẋ_d [m/s] (and zero angular velocity) for the tracked end effector, zero for the
        held ones."""
        return np.concatenate([xdot, np.zeros(len(self.rows) - 3)])


def _rotated(jacobian: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """J_G (6k, n) in base coordinates turned into the inertial frame by the base's attitude R (3, 3)."""
    blocks = jacobian.reshape(-1, 3, jacobian.shape[-1])
    return np.einsum("ij,bjn->bin", rotation, blocks).reshape(jacobian.shape)


def _quaternion_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """q̇ = ½ q ⊗ (ω, 0) (4,) of the unit quaternion q (x, y, z, w) and the angular velocity ω [rad/s] in the
    frame q carries (the base's)."""
    v, w = q[:3], q[3]
    return 0.5 * np.concatenate([w * omega + np.cross(v, omega), [-(v @ omega)]])


class SpatialTracking:
    """One tracking of a 3-D path: its right-hand side, its singularity event, its cycles and its result."""

    def __init__(
        self,
        arm: SpatialArm,
        path: Any,
        theta_start: ArrayLike,
        settings: TrackingSettings,
        *,
        base0: ArrayLike,
        name: str = "C_W",
    ):
        self.arm, self.path, self.settings, self.name = arm, path, settings, name
        self.theta_start, self.base0 = np.asarray(theta_start, float), np.asarray(base0, float)
        self.task = SpatialTask.of(arm, settings)
        self.rows = self.task.rows
        self.com = arm.poses(self.theta_start, self.base0).center_of_mass
        self.threshold = TRACKING_SINGULAR_THRESHOLD
        self.period = path.period

    def rhs(self, law: TrackingLaw) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q, θ) under ``law`` (module doc)."""
        arm, path, task, rows, gain, com = self.arm, self.path, self.task, self.rows, self.settings.gain, self.com

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            q, theta = y[:4] / np.linalg.norm(y[:4]), y[4:]
            batch = arm.evaluate(theta, jacobian=True)
            assert batch.jacobian is not None
            rotation = Rotation.from_quat(q).as_matrix()
            xdot = path.velocity(t)
            if gain:
                base = np.concatenate([com - rotation @ batch.center_of_mass[0], q])
                xdot = xdot + gain * (path.position(t) - arm.poses(theta, base).end_effectors[task.tracked])
            rate = law.rates(t, theta, _rotated(batch.jacobian[0], rotation)[rows], task.velocity(xdot))
            return np.concatenate([_quaternion_rate(q, batch.connection[0] @ rate), rate])

        return rhs

    def singular(self) -> Callable[[float, np.ndarray], float]:
        """The event where σ_min of the task's rows falls to the threshold (terminal)."""
        arm, rows, threshold = self.arm, self.rows, self.threshold

        def event(t: float, y: np.ndarray) -> float:
            return float(np.linalg.svd(arm.generalized_jacobian(y[4:])[rows], compute_uv=False)[-1]) - threshold

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = -1  # type: ignore[attr-defined]
        return event

    def cycle(self, law: TrackingLaw, y: np.ndarray, k: int) -> Any:
        """Cycle k of ``law`` from state y by ``solve_ivp`` (DOP853), within :data:`RHS_BUDGET` right-hand sides."""
        budgeted = within_budget(self.rhs(law), self.name, k)

        span = (k * self.period, (k + 1) * self.period)
        return solve_ivp(
            budgeted, span, y, method="DOP853", events=self.singular(), dense_output=True, rtol=RTOL, atol=ATOL
        )

    def cycles(self, law: TrackingLaw) -> list[Any]:
        """Every cycle's solution, until one stops at a singularity or the integrator fails."""
        segments: list[Any] = []
        y = np.concatenate([self.base0[3:], self.theta_start])
        for k in range(self.settings.cycles):
            sol = self.cycle(law, y, k)
            segments.append(sol)
            if sol.status != 0:
                break
            y = sol.y[:, -1].copy()
            y[:4] /= np.linalg.norm(y[:4])
        return segments

    def motion(self, segments: list[Any], t: np.ndarray) -> np.ndarray:
        """(12 + n, T) at times t: the base's origin, its attitude's matrix entries, and θ."""
        k = np.clip((t // self.period).astype(int), 0, len(segments) - 1)
        y = np.empty((4 + self.arm.n, len(t)))
        for j in np.unique(k):
            y[:, k == j] = segments[j].sol(t[k == j])
        rot = Rotation.from_quat(y[:4].T).as_matrix()
        origin = self.com - np.einsum("tij,tj->ti", rot, self.arm.center_of_mass(y[4:].T))
        return np.concatenate([origin, rot.reshape(-1, 9), y[4:].T], 1).T

    def stop(self, last: Any) -> tuple[SpatialSingularityStop | None, str | None]:
        """Where the last cycle stopped at a singularity, or why its integrator failed (None, None: neither)."""
        if last.status == 1:
            t_hit, y_hit = float(last.t_events[0][0]), last.y_events[0][0]
            margin = np.linalg.svd(self.arm.generalized_jacobian(y_hit[4:])[self.rows], compute_uv=False)[-1]
            q = y_hit[:4] / np.linalg.norm(y_hit[:4])
            stop = SpatialSingularityStop(t_hit, tuple(map(float, y_hit[4:])), tuple(map(float, q)), float(margin))
            return stop, stop.message
        if last.status != 0:
            return None, f"tracking: the integrator failed ({last.message})"
        return None, None

    def result(self, law: TrackingLaw, segments: list[Any]) -> SpatialTrackingResult:
        """The samples of the cycles run, and what they say."""
        arm, settings, per, period = self.arm, self.settings, self.settings.samples_per_cycle, self.period
        times = np.linspace(0.0, settings.cycles * period, settings.cycles * per + 1)
        stop, failure = self.stop(segments[-1])
        if stop is not None:
            times = np.append(times[times < stop.t], stop.t)
        elif failure is not None:
            times = times[times <= float(segments[-1].t[-1])]
        states = self.motion(segments, times).T
        rates = converged_rates(
            lambda t: self.motion(segments, t), times, DIFFERENTIATION_STEP * period, (0.0, float(times[-1]))
        )
        rot = states[:, 3:12].reshape(-1, 3, 3)
        base = np.concatenate([states[:, :3], Rotation.from_matrix(rot).as_quat()], 1)
        omega = angular_velocity(rot, rates[:, 3:12].reshape(-1, 3, 3))
        base_rate = np.concatenate([rates[:, :3], omega], 1)
        traj = sample_trajectory(arm, times, states[:, 12:], rates[:, 12:], base=base, base_rate=base_rate)
        done = (len(times) - 1 - (stop is not None)) // per  # whole cycles among the regular samples
        ends = Rotation.from_quat(base[np.arange(done + 1) * per, 3:])
        reference = self.path.position(times)
        margins = np.linalg.svd(arm.generalized_jacobian(traj.theta)[:, self.rows], compute_uv=False)[:, -1]
        task, names = self.task, arm.end_effectors
        return SpatialTrackingResult(
            name=self.name,
            law=law.name,
            success=failure is None,
            message=failure or f"tracked {settings.cycles} cycles",
            cycles=int(done),
            period=period,
            gain=settings.gain,
            task=arm.task,
            trajectory=traj,
            reference=reference,
            tracking_error=np.linalg.norm(traj.end_effector_path(task.tracked) - reference, axis=1),
            theta_per_cycle=traj.theta[np.arange(done + 1) * per],
            rotation_per_cycle=(ends[:-1].inv() * ends[1:]).as_rotvec().reshape(-1, 3),
            min_singularity_margin=float(np.min(margins)),
            stop=stop,
            nfev=int(sum(s.nfev for s in segments)),
            end_effector=names[task.tracked] if len(names) > 1 else None,
            end_effector_index=task.tracked,
            held=tuple(names[h] for h in task.held),
        )


def track_spatial(
    arm: SpatialArm,
    path: Any,
    theta_start: ArrayLike,
    settings: TrackingSettings = TrackingSettings(),
    *,
    base0: ArrayLike,
    name: str = "C_W",
    law: TrackingLaw | None = None,
    law_table: Any = None,
) -> SpatialTrackingResult:
    """Track the closed 3-D ``path`` (:mod:`pipeline.motion.spatial_paths`) for ``settings.cycles`` cycles of
    ``path.period`` from joints θ [rad] and the base pose ``base0`` (7,) (module doc). ``law``: by default the
    one ``settings.law`` names, with its keys ``law_table``."""
    run = SpatialTracking(arm, path, theta_start, settings, base0=base0, name=name)
    if law is None:
        law = LAWS[settings.law].build(arm, path, run.theta_start, law_table)
    return run.result(law, run.cycles(law))


__all__ = ["TASK_ROWS", "SpatialTask", "SpatialTracking", "track_spatial"]
