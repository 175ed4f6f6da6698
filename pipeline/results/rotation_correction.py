r"""The cycle-to-cycle correction on SO(3): secant (Broyden) steps on the measured rotation per cycle.

A spatial arm's base attitude is measured once per cycle (a star tracker): the cycle's rotation vector
:math:`r_k = \log(R_k^T R_{k+1})` [rad] in base coordinates at the cycle's start, three numbers that do not
commute from one cycle to the next. The next cycle's loop is the model's loop moved by y (e parameters, one
per equation of the net rotation, :mod:`pipeline.stages.spatial_robustness`), and r(y) is a smooth function
of y on the plant. In the equations' basis (ρ = Bᵀr) the plant's rotation is the model's and a mismatch,
:math:`\rho_{plant}(y) = \rho_{model}(y) + c(y)`, and c changes slowly with y (it is what the parameter
errors add). Each cycle measures :math:`c_k = \rho_k - \rho_{model}(y_k)`; the next y solves, by damped
Newton (Levenberg–Marquardt) steps on the model (its exact net rotation and Jacobian),

.. math:: \rho_{model}(y) + c_k + C_k\,(y - y_k) = \rho^*_{k+1},

and the mismatch's Jacobian C is Broyden's secant estimate from the measured cycles,
:math:`C_{k+1} = C_k + (\Delta c - C_k\Delta y)\,\Delta y^T / \Delta y^T\Delta y`, started from zero: the
first step is the model's exact Jacobian's. So the Jacobian of the residuals, ∂ρ_model/∂y + C, is a secant
(Broyden) Jacobian started from the model's exact one, with the model's curvature kept exact.

Two phases, as the planar correction's (:class:`~pipeline.results.correction.SecantCorrection`): ``holonomic``
aims at ρ* = 0 until ‖r‖ ≤ ``tolerance``; ``reorient`` then aims at the rotation that undoes the attitude
error so far, :math:`e = \log(R_0^T R)`, :math:`\rho^* = -B^Te` clamped to ‖ρ*‖ ≤ ``max_turn``, until
‖e‖ ≤ tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..serialize import Entry

MIN_STEP = 1e-9  #: ‖Δy‖ below this gives no secant update: its Δc would be the plant's rounding, not its slope
SOLVE_EVALUATIONS = 8  #: the most evaluations of the model per parameter in a cycle's solve
SOLVE_TOLERANCE = 1e-15  #: rad: ‖residual‖ below which a cycle's solve has nothing to do

#: y (e,) ↦ the model's ρ(y) (e,) [rad] and its exact Jacobian ∂ρ/∂y (e, e)
Model = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class MeasuredRotation:
    """One corrected cycle, as measured."""

    index: int  #: 1-based
    phase: str  #: "holonomic", "reorient" or "hold"
    parameter: np.ndarray  #: (e,) y the cycle ran at
    target: np.ndarray  #: (3,) the rotation vector it aimed at [rad]
    rotation: np.ndarray  #: (3,) its measured rotation vector [rad]
    attitude_error: np.ndarray  #: (3,) log(R0ᵀR) after it [rad]
    mismatch: np.ndarray  #: (e,) c = ρ − ρ_model(y) [rad]


@dataclass
class BroydenCorrection:
    """The Broyden controller of the module doc on the ``model``: one :meth:`update` per measured cycle, which
    returns the next cycle's parameters."""

    tolerance: float  #: ‖r‖ per cycle, and ‖e‖, to reach [rad]
    max_turn: float  #: the largest rotation a reorienting cycle aims at [rad]
    basis: np.ndarray  #: (3, e) the equations' axes
    model: Model  #: the model's ρ(y) and ∂ρ/∂y
    model_jacobian: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  #: (e, e) ∂ρ/∂y at y = 0
    mismatch_jacobian: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  #: (e, e) C, Broyden's
    phase: str = "holonomic"
    repeat_cycle: int | None = None  #: cycles after which ‖r‖ ≤ tolerance first
    reoriented_cycle: int | None = None  #: cycles after which ‖e‖ ≤ tolerance too
    cycles: list[MeasuredRotation] = field(default_factory=list)
    prior: MeasuredRotation | None = None  #: a cycle measured before the correction (:meth:`prime`), index 0
    _target: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        e = self.basis.shape[1]
        self.model_jacobian = np.asarray(self.model(np.zeros(e))[1], float)
        self.mismatch_jacobian = np.zeros((e, e))

    @property
    def jacobian(self) -> np.ndarray:
        """(e, e) the Jacobian of the residuals at y = 0 in use: the model's and Broyden's mismatch."""
        return self.model_jacobian + self.mismatch_jacobian

    @property
    def done(self) -> bool:
        """Whether the motion repeats and the attitude is back."""
        return self.reoriented_cycle is not None

    def aim(self, error: np.ndarray) -> np.ndarray:
        """The rotation vector the next cycle should give [rad]: none while the motion is made to repeat and once
        the attitude is back (the loop that holds it), −e clipped to ``max_turn`` between."""
        if self.phase == "holonomic" or self.done:
            return np.zeros(3)
        size = float(np.linalg.norm(error))
        return -error * (min(1.0, self.max_turn / size) if size else 0.0)

    def record(self, parameter: np.ndarray, rotation: np.ndarray, error: np.ndarray, phase: str) -> np.ndarray:
        """Keep a cycle as measured (a hold's cycle, which corrects nothing, too); returns its mismatch c."""
        y, rotation = np.array(parameter, float), np.asarray(rotation, float)
        mismatch = self._mismatch(y, rotation)
        self.cycles.append(
            MeasuredRotation(len(self.cycles) + 1, phase, y, self._target.copy(), rotation, error, mismatch)
        )
        return mismatch

    def prime(self, parameter: np.ndarray, rotation: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Start from a cycle measured before the correction (the open loop's last, at y = ``parameter``, its
        rotation vector and the attitude error after it [rad]): its mismatch c replaces the first corrected
        cycle's guess of zero, and it is the first secant's far end. Returns the first corrected cycle's y."""
        y, rotation = np.array(parameter, float), np.asarray(rotation, float)
        mismatch = self._mismatch(y, rotation)
        self.prior = MeasuredRotation(0, "open loop", y, np.zeros(3), rotation, np.asarray(error, float), mismatch)
        self._target = self.aim(np.asarray(error, float))
        return self._solve(y, mismatch, self.basis.T @ self._target)

    def holding(self) -> np.ndarray:
        """The parameters of the loop to hold once :attr:`done`: those of the measured cycle of the smallest ‖r‖,
        solved for ρ* = 0 from its mismatch (a step from the last reorienting cycle would carry the mismatch
        Jacobian's error over that cycle's whole rotation)."""
        best = min(self.cycles, key=lambda c: float(np.linalg.norm(c.rotation)))
        self._target = np.zeros(3)
        return self._solve(best.parameter, best.mismatch, np.zeros(self.basis.shape[1]))

    def update(self, parameter: np.ndarray, rotation: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Record a measured cycle (its parameters y, rotation vector r and attitude error e [rad]) and return the
        next cycle's y (module doc)."""
        k, y = len(self.cycles), np.asarray(parameter, float)
        error = np.asarray(error, float)
        mismatch = self.record(y, rotation, error, self.phase)
        if self.phase == "holonomic" and np.linalg.norm(rotation) <= self.tolerance:
            self.phase, self.repeat_cycle = "reorient", k + 1
        if self.phase == "reorient" and self.reoriented_cycle is None and np.linalg.norm(error) <= self.tolerance:
            self.reoriented_cycle = k + 1
        self.mismatch_jacobian = self._secant()
        self._target = self.aim(error)
        return self._solve(y, mismatch, self.basis.T @ self._target)

    def _mismatch(self, y: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """c = ρ − ρ_model(y) (e,) [rad] of a cycle measured at y with the rotation vector ``rotation``."""
        return self.basis.T @ rotation - self.model(y)[0]

    def _secant(self) -> np.ndarray:
        """C (e, e): the least-norm matrix through the last e secants, C Δy_i = Δc_i with Δ from each of the last e
        cycles before the newest to the newest (Broyden's update from zero where fewer are known)."""
        known = ([self.prior] if self.prior is not None else []) + self.cycles
        last, e = known[-1], self.basis.shape[1]
        earlier = [c for c in known[-1 - e : -1] if np.linalg.norm(last.parameter - c.parameter) > MIN_STEP]
        if not earlier:
            return self.mismatch_jacobian
        steps = np.array([last.parameter - c.parameter for c in earlier]).T  # (e, j)
        changes = np.array([last.mismatch - c.mismatch for c in earlier]).T
        return changes @ np.linalg.pinv(steps, rcond=1e-12)

    def _solve(self, y: np.ndarray, mismatch: np.ndarray, target: np.ndarray) -> np.ndarray:
        """x with ρ_model(x) + c + C(x − y) = ρ*, or the x nearest to it in the least-squares sense where the
        loops of the chart cannot give ρ* (a reorientation aimed along an axis the family turns the base about
        only weakly): Levenberg–Marquardt on the model from y (``scipy.optimize.least_squares``, at most
        :data:`SOLVE_EVALUATIONS` evaluations of the model's net rotation per parameter), whose damped steps stay
        where the linearization holds."""
        from scipy.optimize import least_squares  # here: the results' modules load without scipy (record workers)

        c = self.mismatch_jacobian
        evaluated: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

        def miss_at(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            key = np.asarray(x, float).tobytes()
            if key not in evaluated:
                rho, jacobian = self.model(x)
                evaluated[key] = (rho + mismatch + c @ (x - y) - target, jacobian + c)
            return evaluated[key]

        if np.linalg.norm(miss_at(y)[0]) <= SOLVE_TOLERANCE:
            return y.copy()
        fit = least_squares(
            lambda x: miss_at(x)[0],
            y,
            jac=lambda x: miss_at(x)[1],
            method="lm",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=SOLVE_EVALUATIONS * (len(y) + 1),
        )
        return np.asarray(fit.x, float)

    @property
    def rotation_per_cycle(self) -> list[list[float]]:
        """Every cycle's measured rotation vector, in order [rad]."""
        return [c.rotation.tolist() for c in self.cycles]

    @property
    def summary(self) -> str:
        """When the motion repeated and when the attitude came back, in words."""
        if not self.cycles:
            return "no cycle measured"
        last = self.cycles[-1]
        text = (
            f"repeats (‖r‖ ≤ {self.tolerance:g} rad) after {self.repeat_cycle} cycles"
            if self.repeat_cycle
            else f"not yet repeating after {len(self.cycles)} cycles (‖r‖ {np.linalg.norm(last.rotation):.1e} rad)"
        )
        text += (
            f", attitude back after {self.reoriented_cycle}"
            if self.reoriented_cycle
            else f", attitude error {np.linalg.norm(last.attitude_error):.1e} rad left"
        )
        return f"{text}; last cycle's rotation {np.linalg.norm(last.rotation):.1e} rad"

    JSON: ClassVar[tuple[Entry, ...]] = (
        "tolerance",
        "max_turn",
        "repeat_cycle",
        "reoriented_cycle",
        "model_jacobian",
        "mismatch_jacobian",
        ("rotation_per_cycle", lambda c: c.rotation_per_cycle),
        ("phase", lambda c: [k.phase for k in c.cycles]),
        ("parameters", lambda c: [k.parameter.tolist() for k in c.cycles]),
        ("target", lambda c: [k.target.tolist() for k in c.cycles]),
        ("attitude_error", lambda c: [k.attitude_error.tolist() for k in c.cycles]),
    )


__all__ = ["BroydenCorrection", "MeasuredRotation"]
