r"""The cycle-to-cycle correction on SO(3): secant (Broyden) steps on the measured rotation per cycle.

A spatial arm's base attitude is measured once per cycle (a star tracker): the cycle's rotation vector
:math:`r_k = \log(R_k^T R_{k+1})` [rad] in base coordinates at the cycle's start, three numbers that do not
commute from one cycle to the next. The next cycle's loop is the model's loop moved by y (e parameters, one
per equation of the net rotation, :mod:`pipeline.stages.spatial_robustness`), and r(y) is a smooth function
of y on the plant. In the equations' basis (ρ = Bᵀr) the plant's rotation is the model's and a mismatch,
:math:`\rho_{plant}(y) = \rho_{model}(y) + c(y)`, and c changes slowly with y (it is what the parameter
errors add). Each cycle measures :math:`c_k = \rho_k - \rho_{model}(y_k)`; the next y solves, by Newton's
method on the model (its exact net rotation and Jacobian),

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
NEWTON_STEPS = 8  #: the most Newton steps on the model per cycle
NEWTON_TOLERANCE = 1e-15  #: rad: ‖residual‖ at which Newton on the model stops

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
        mismatch = self.basis.T @ rotation - self.model(y)[0]
        self.cycles.append(
            MeasuredRotation(len(self.cycles) + 1, phase, y, self._target.copy(), rotation, error, mismatch)
        )
        return mismatch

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

    def _secant(self) -> np.ndarray:
        """C (e, e): the least-norm matrix through the last e secants, C Δy_i = Δc_i with Δ from each of the last e
        cycles before the newest to the newest (Broyden's update from zero where fewer are known)."""
        last, e = self.cycles[-1], self.basis.shape[1]
        earlier = [c for c in self.cycles[-1 - e : -1] if np.linalg.norm(last.parameter - c.parameter) > MIN_STEP]
        if not earlier:
            return self.mismatch_jacobian
        steps = np.array([last.parameter - c.parameter for c in earlier]).T  # (e, j)
        changes = np.array([last.mismatch - c.mismatch for c in earlier]).T
        return changes @ np.linalg.pinv(steps, rcond=1e-12)

    def _solve(self, y: np.ndarray, mismatch: np.ndarray, target: np.ndarray) -> np.ndarray:
        """x with ρ_model(x) + c + C(x − y) = ρ*, by Newton's method on the model from y, each step halved until
        the miss falls (at most :data:`NEWTON_STEPS` evaluations of the model's net rotation a halving); the best
        x found where none does."""
        c = self.mismatch_jacobian

        def miss_at(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            rho, jacobian = self.model(x)
            return rho + mismatch + c @ (x - y) - target, jacobian + c

        x = y.copy()
        miss, jacobian = miss_at(x)
        for _ in range(NEWTON_STEPS):
            if np.linalg.norm(miss) <= NEWTON_TOLERANCE:
                break
            step = np.linalg.lstsq(jacobian, miss, rcond=None)[0]
            for _ in range(NEWTON_STEPS):
                trial_miss, trial_jacobian = miss_at(x - step)
                if np.linalg.norm(trial_miss) < np.linalg.norm(miss):
                    x, miss, jacobian = x - step, trial_miss, trial_jacobian
                    break
                step = 0.5 * step
            else:
                break
        return x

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
