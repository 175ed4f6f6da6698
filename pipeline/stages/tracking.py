r"""Workspace tracking (Sec. IV): follow a closed end-effector path with J_G⁺.

Resolved-motion-rate control, Eq. (12), with an optional proportional gain K [1/s] on the
end-effector error (K = 0 by default, as in the note):

.. math:: \dot\theta = J_G^{+}(\theta_0, \theta)\,\big(\dot x_d(t) + K\,(x_d(t) - x_E)\big),
          \qquad J_G^{+} = J_G^T (J_G J_G^T)^{-1},

integrated together with the base equations :math:`(\dot x_0, \dot y_0, \dot\theta_0) =
G\,\dot\theta` by ``solve_ivp`` (DOP853, rtol = atol = 1e-12). For n = 2 J_G⁺ = J_G⁻¹ and the
motion is fixed by Eq. (11) alone: tracking the image C_W of a holonomic loop C_J retraces C_J.
For n > 2 the pseudoinverse adds n − 2 velocity constraints (no motion in the null space of
J_G), and the joints need not come back; ``tracking.law = "repetitive"``
(:mod:`pipeline.motion.repetitive`) chooses the null-space motion so that they do, with a
cycle-to-cycle correction from the measured base attitude. Any law of
:data:`pipeline.registry.LAWS` tracks (:mod:`pipeline.motion.laws`).

A dynamic singularity on the way (|det J_G| [m²/rad²], or σ_min [m/rad] for n > 2, below
``singular_threshold``) stops the integration; the result's ``stop`` says where.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from ..errors import StageError
from ..model.planar import PlanarArm, in_space
from ..model.singularity import margin_label, margin_unit, singularity_margin
from ..motion.drive import ATOL, RTOL
from ..motion.laws import CycleEnd, TrackingLaw
from ..motion.trajectory import DIFFERENTIATION_STEP, converged_rates, sample_trajectory
from ..motion.workspace_paths import WorkspacePath
from ..registry import LAWS
from ..results.tracking import SingularityStop, TrackingResult
from ..settings import Conditions, TrackingSettings

RHS_BUDGET = 200_000  #: right-hand sides one cycle may take before the stage gives up
TRACKING_SINGULAR_THRESHOLD = 1e-3  #: m²/rad² (n = 2) or m/rad (n > 2)


@dataclass(frozen=True)
class TrackedEndEffectors:
    """Which end effectors a tracking task moves: ``tracked`` follows x_d; the ``held`` ones keep zero
    velocity (their J_G rows join the task with ẋ = 0); every other one is free (moved only through the
    pseudoinverse's null space). Indices into the arm's end effectors."""

    tracked: int = 0
    held: tuple[int, ...] = ()

    @classmethod
    def of(cls, arm: PlanarArm, settings: TrackingSettings) -> TrackedEndEffectors:
        names = arm.end_effectors
        return cls(names.index(settings.end_effector or names[0]), tuple(names.index(h) for h in settings.hold or ()))

    @property
    def rows(self) -> list[int]:
        """The task's rows of the stacked J_G (two per end effector)."""
        return [r for e in (self.tracked, *self.held) for r in (2 * e, 2 * e + 1)]

    def velocity(self, xdot: np.ndarray) -> np.ndarray:
        """The task velocity: ẋ_d for the tracked end effector, zero for the held ones [m/s]."""
        return np.concatenate([xdot, np.zeros(2 * len(self.held))]) if self.held else xdot


def within_budget(
    fun: Callable[[float, np.ndarray], np.ndarray], name: str, k: int
) -> Callable[[float, np.ndarray], np.ndarray]:
    """The right-hand side ``fun`` of tracking ``name``'s cycle k (0-based), refusing to go past
    :data:`RHS_BUDGET` calls with a message that says why a path may ask for that many."""
    calls = [0]

    def budgeted(t: float, y: np.ndarray) -> np.ndarray:
        calls[0] += 1
        if calls[0] > RHS_BUDGET:
            raise StageError(
                f"tracking {name}: cycle {k + 1} needed more than {RHS_BUDGET} right-hand sides (about "
                f"2,000 is usual) at t = {t:.6g} s: the path asks for rates the arm cannot follow "
                "(out of reach, or too fast for tracking.period)"
            )
        return fun(t, y)

    return budgeted


def start_on_path(
    arm: PlanarArm,
    path: WorkspacePath,
    theta: ArrayLike,
    base0: ArrayLike,
    *,
    held: ArrayLike = (),
    end_effector: int = 0,
) -> np.ndarray:
    """Joints near ``theta`` [rad] that put end effector ``end_effector`` (an index) on x_d(0), the base at
    ``base0``.

    The joints in ``held`` keep their angles when at least two others remain; the others are solved
    for by ``scipy.optimize.least_squares`` from ``theta``, to 1e-12 m.
    """
    theta, base0 = np.array(theta, float), np.asarray(base0, float)
    free = [k for k in range(arm.n) if k not in set(np.asarray(held, int).tolist())]
    free = free if len(free) >= 2 else list(range(arm.n))
    target = path.position(np.zeros(1))[0]

    def miss(q: np.ndarray) -> np.ndarray:
        trial = theta.copy()
        trial[free] = q
        return arm.kinematics(trial, base0).end_effectors[end_effector] - target

    fit = least_squares(miss, theta[free], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if not np.linalg.norm(fit.fun) <= 1e-12:
        raise ValueError(
            f"tracking: no configuration near θ = {np.round(theta, 4).tolist()} rad puts the end effector on the "
            f"path's first point (closest {np.linalg.norm(fit.fun):.2e} m away); use a smaller tracking.start_offset"
        )
    theta[free] = fit.x
    return theta


def tracking_law(
    arm: PlanarArm, path: WorkspacePath, theta_start: ArrayLike, settings: TrackingSettings, *, table: Any = None
) -> TrackingLaw:
    """The law ``settings.law`` names (:data:`~pipeline.registry.LAWS`), built for ``path`` from
    ``theta_start`` with its own keys ``table`` (None: their defaults)."""
    return LAWS[settings.law].build(arm, path, np.asarray(theta_start, float), table)


def track(
    arm: PlanarArm,
    path: WorkspacePath,
    theta_start: ArrayLike,
    settings: TrackingSettings = TrackingSettings(),
    *,
    conditions: Conditions = Conditions(),
    name: str = "C_W",
    law: TrackingLaw | None = None,
    law_table: Any = None,
    plant: PlanarArm | None = None,
    singular_threshold: float = TRACKING_SINGULAR_THRESHOLD,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> TrackingResult:
    r"""Track the closed ``path`` for ``settings.cycles`` cycles of ``path.period`` from joints θ [rad] and
    the base pose of ``conditions``.

    ``law``: the tracking law (:mod:`pipeline.motion.laws`); by default the one ``settings.law`` names,
    with its keys ``law_table``. A law corrected cycle to cycle (the repetitive law on a redundant arm)
    is asked after every cycle for the next cycle's law (``next_cycle``).

    The integrated state is (θ0, θ), one ``solve_ivp`` per cycle: zero linear momentum keeps the system
    CoM where it started, which fixes the base position
    (:meth:`~pipeline.model.planar.PlanarArm.base_for_center_of_mass`).

    With a ``plant`` (the arm as it really is), the controller still uses the model ``arm``'s J_G
    at the measured (θ0, θ), but the base turns by the plant's connection, θ̇0 = g_plant(θ)·θ̇, and
    positions and momentum are the plant's.

    With angular momentum L0 (``conditions.momentum``) [kg·m²/s] about the CoM c the base also turns at
    L0/I(θ), which moves the end effector by (L0/I) ẑ × (x_E − c) whatever the joints do: the law is given
    ẋ_d less that drift, θ̇0 = g·θ̇ + L0/I, and the momentum check checks L = L0.
    """
    run = _Tracking(
        arm,
        path,
        np.asarray(theta_start, float),
        settings,
        conditions=conditions,
        plant=plant,
        threshold=singular_threshold,
    )
    run.name, run.rtol, run.atol = name, rtol, atol
    law = law if law is not None else tracking_law(arm, path, theta_start, settings, table=law_table)
    segments, law = run.cycles(law)
    return run.result(law, segments)


class _Tracking:
    """One tracking of a path: its right-hand sides, its singularity event, its cycles and its result."""

    def __init__(
        self,
        arm: PlanarArm,
        path: WorkspacePath,
        theta_start: np.ndarray,
        settings: TrackingSettings,
        *,
        conditions: Conditions,
        plant: PlanarArm | None,
        threshold: float,
    ):
        self.arm, self.path, self.settings, self.plant, self.threshold = arm, path, settings, plant, threshold
        self.real = plant if plant is not None else arm
        self.base0 = np.asarray(conditions.base, float)
        self.momentum = conditions.momentum
        self.com = self.real.kinematics(theta_start, self.base0).center_of_mass
        self.task = TrackedEndEffectors.of(arm, settings)
        self.rows = self.task.rows
        self.period = path.period
        self.y0 = np.concatenate([[self.base0[2]], theta_start])
        self.name, self.rtol, self.atol = "C_W", RTOL, ATOL

    def rhs(self, law: TrackingLaw, system: PlanarArm | None) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (θ0, θ) under ``law``, the base turned by ``system``'s connection (None: the model's)."""
        arm, path, task, gain, momentum = self.arm, self.path, self.task, self.settings.gain, self.momentum
        fast = getattr(law, "fast_rhs", None)
        if fast is not None and not gain and system is None and not momentum and not task.held:
            return fast(arm, path, task.tracked)
        real, com, rows = self.real, self.com, self.rows

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            theta0, theta = y[0], y[1:]
            g, j_all = arm.base_velocity_map_and_jacobian_at(theta, theta0)
            xdot = np.array(path.velocity(t))
            spin = 0.0
            if gain or momentum:
                base = real.base_for_center_of_mass(theta, theta0, com)
                x_e = real.kinematics(theta, base).end_effectors[task.tracked]
                if gain:
                    xdot = xdot + gain * (path.position(t) - x_e)
                if momentum:  # the drift the spin gives the end effector, taken out of what the joints must do
                    spin = momentum / float(real.locked_inertia(theta))
                    xdot = xdot - spin * np.array([-(x_e[1] - com[1]), x_e[0] - com[0]])
            rate = law.rates(t, theta, j_all[rows], task.velocity(xdot))
            g0 = g[2] if system is None else system.base_velocity_map_and_jacobian_at(theta, theta0)[0][2]
            return np.concatenate([[g0 @ rate + spin], rate])

        return rhs

    def singular(self) -> Callable[[float, np.ndarray], float]:
        """The event where |margin| of the task's rows falls to the threshold (terminal)."""
        arm, rows, threshold = self.arm, self.rows, self.threshold

        def event(t: float, y: np.ndarray) -> float:
            _, j_g = arm.base_velocity_map_and_jacobian_at(y[1:], y[0])
            return abs(float(singularity_margin(j_g[rows]))) - threshold

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = -1  # type: ignore[attr-defined]
        return event

    def cycle(self, law: TrackingLaw, y: np.ndarray, k: int, system: PlanarArm | None) -> Any:
        """Cycle k of ``law`` from state y, by ``solve_ivp`` (DOP853), within :data:`RHS_BUDGET` right-hand sides."""
        period = self.period
        budgeted = within_budget(self.rhs(law, system), self.name, k)

        return solve_ivp(
            budgeted,
            (k * period, (k + 1) * period),
            y,
            method="DOP853",
            events=self.singular(),
            dense_output=True,
            rtol=self.rtol,
            atol=self.atol,
        )

    def cycles(self, law: TrackingLaw) -> tuple[list[Any], TrackingLaw]:
        """Every cycle of ``law`` (each one's law asked of the last, where it corrects itself), until one
        stops at a singularity or the integrator fails; the cycles' solutions and the last law."""
        segments: list[Any] = []
        y = self.y0
        for k in range(self.settings.cycles):
            sol = self.cycle(law, y, k, self.plant)
            segments.append(sol)
            if sol.status != 0:
                break
            y_next = sol.y[:, -1]
            next_cycle = getattr(law, "next_cycle", None)
            if next_cycle is not None:
                law = next_cycle(self.cycle_end(law, sol, k, start=y, end=y_next))
            y = y_next
        return segments, law

    def cycle_end(self, law: TrackingLaw, sol: Any, k: int, start: np.ndarray, *, end: np.ndarray) -> CycleEnd:
        """What a self-correcting law learns of cycle k: its states, its motion (the loop's own where the
        path is a loop's image) and the model's turn over one cycle of a law from a state."""
        period, joints = self.period, getattr(self.path, "joints", None)

        def motion(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            if joints is not None:
                samples = [joints(t)[:2] for t in tau * period]
                theta, rate = (np.array(x) for x in zip(*samples))
                return theta, rate
            ys = sol.sol(tau * period)
            model = self.rhs(law, None)
            return ys[1:].T, np.array([model(t, yk)[1:] for t, yk in zip(tau * period, ys.T)])

        def model_turn(shaped: TrackingLaw, state: np.ndarray) -> float:
            return float(self.cycle(shaped, state, 1, None).y[0, -1] - state[0])

        return CycleEnd(k, self.settings.cycles, self.y0, start, end, self.rows, motion, model_turn)

    def motion(self, segments: list[Any], t: np.ndarray) -> np.ndarray:
        """(x0, y0, θ0, θ) at times t, (3 + n, T): the integrated (θ0, θ) and the base from the CoM."""
        k = np.clip((t // self.period).astype(int), 0, len(segments) - 1)
        y = np.empty((self.arm.n + 1, len(t)))
        for j in np.unique(k):
            y[:, k == j] = segments[j].sol(t[k == j])
        base = self.real.base_for_center_of_mass(y[1:].T, y[0], self.com)
        return np.vstack([base.T[:2], y])

    def stop(self, last: Any) -> tuple[SingularityStop | None, str | None]:
        """Where the last cycle stopped at a singularity, or why its integrator failed (None, None: neither)."""
        if last.status == 1:  # the singularity event: the motion ends there, and so do the samples
            t_hit, y_hit = float(last.t_events[0][0]), last.y_events[0][0]
            _, j_hit = self.arm.base_velocity_map_and_jacobian_at(y_hit[1:], y_hit[0])
            stop = SingularityStop(
                t_hit,
                float(y_hit[0]),
                tuple(float(x) for x in y_hit[1:]),
                float(singularity_margin(j_hit[self.rows])),
                margin_label(self.arm.n, len(self.rows)),
            )
            return stop, stop.message
        if last.status != 0:
            return None, f"tracking: the integrator failed ({last.message})"
        return None, None

    def result(self, law: TrackingLaw, segments: list[Any]) -> TrackingResult:
        """The samples of the cycles run, and what they say."""
        arm, settings, per, period = self.arm, self.settings, self.settings.samples_per_cycle, self.period
        last = segments[-1]
        times = np.linspace(0.0, settings.cycles * period, settings.cycles * per + 1)
        stop, failure = self.stop(last)
        if stop is not None:
            times = np.append(times[times < stop.t], stop.t)
        elif failure is not None:
            times = times[times <= float(last.t[-1])]
        states = self.motion(segments, times).T
        if stop is not None:
            y_hit = last.y_events[0][0]
            states[-1] = np.concatenate([self.real.base_for_center_of_mass(y_hit[1:], y_hit[0], self.com)[:2], y_hit])
        rates = converged_rates(
            lambda t: self.motion(segments, t), times, DIFFERENTIATION_STEP * period, (0.0, float(times[-1]))
        )
        traj = sample_trajectory(
            self.real,
            times,
            states[:, 3:],
            rates[:, 3:],
            base=states[:, :3],
            base_rate=rates[:, :3],
            angular_momentum=self.momentum,
        )
        reference = in_space(self.path.position(times))  # the plane's points in space, z = 0
        done = (len(times) - 1 - (stop is not None)) // per  # whole cycles among the regular samples
        margins = singularity_margin(arm.generalized_jacobian(traj.theta)[:, self.rows])
        task = self.task
        return TrackingResult(
            name=self.name,
            law=law.name,
            success=failure is None,
            message=failure or f"tracked {settings.cycles} cycles",
            cycles=int(done),
            period=period,
            gain=settings.gain,
            trajectory=traj,
            reference=reference,
            tracking_error=np.linalg.norm(traj.end_effector_path(task.tracked) - reference, axis=1),
            state_per_cycle=states[np.arange(done + 1) * per][:, 2:],
            min_singularity_margin=float(np.min(np.abs(margins))),
            stop=stop,
            nfev=int(sum(s.nfev for s in segments)),
            correction=getattr(law, "correction", None),
            end_effector=arm.end_effectors[task.tracked] if len(arm.end_effectors) > 1 else None,
            end_effector_index=task.tracked,
            held=tuple(arm.end_effectors[h] for h in task.held),
            margin_quantity=margin_label(arm.n, len(self.rows)),
            margin_unit=margin_unit(arm.n, len(self.rows)),
        )


__all__ = [
    "TrackedEndEffectors",
    "start_on_path",
    "track",
    "tracking_law",
    "within_budget",
]
