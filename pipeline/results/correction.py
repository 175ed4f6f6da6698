r"""The cycle-to-cycle correction from a measured base attitude: one secant controller.

Only the base attitude is measured, once per cycle (a star tracker), so the one thing known about a
cycle is its turn Δθ0 [rad]. A scalar parameter x of the next cycle (a step along a line of the
loop family's chart on the plant, :mod:`pipeline.stages.robustness`; the null-space amplitude of
the repetitive law, :mod:`pipeline.motion.laws`) moves Δθ0 smoothly, and secant steps

.. math:: x_{k+1} = x_k + \frac{\zeta^*_{k+1} - \Delta\theta_{0,k}}{\sigma_k}, \qquad
          \sigma_k = \frac{\Delta\theta_{0,k} - \Delta\theta_{0,k-1}}{x_k - x_{k-1}}

drive it to the target ζ*, the slope σ started from the model's. Two phases: ``holonomic`` aims at
ζ* = 0 until |Δθ0| ≤ ``tolerance`` (the motion repeats); ``reorient`` then aims at
ζ* = −e, the attitude error so far clamped to ±``max_turn``, until |e| ≤ ``tolerance``.

Where a measured cycle carries a transient (the first tracked cycle starts off the periodic motion),
``first_secant`` leaves it out of the secants and ``predicted`` (the model's turn from the cycle's
end) replaces it in the first step; ``trust`` keeps a secant only within that factor of the
model's slope (a secant through noise is not a slope).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ..serialize import Entry


@dataclass(frozen=True)
class MeasuredCycle:
    """One corrected cycle, as measured."""

    index: int  #: 1-based
    phase: str  #: "holonomic" (aiming at Δθ0 = 0), "reorient" (aiming at −e) or "hold" (the final loop, run on)
    parameter: float  #: x the cycle ran at (rad of amplitude, or the chart step)
    target: float  #: ζ* the cycle aimed at, rad
    theta0_change: float  #: the measured Δθ0 of the cycle, rad
    attitude_error: float  #: θ0 − θ0(0) after the cycle, rad


@dataclass
class SecantCorrection:
    """The secant controller of the module doc: :meth:`start` with the model's slope, then one
    :meth:`update` per measured cycle, which returns the next cycle's parameter."""

    tolerance: float  #: |Δθ0| per cycle, and |e|, to reach, rad
    max_turn: float  #: the largest turn a reorienting cycle aims at, rad
    first_secant: int = 1  #: measured cycles left out before the first secant (a transient's)
    trust: float | None = None  #: a secant is kept within this factor of the model's slope (None: any)
    min_step: float = 1e-15  #: |x_k − x_{k−1}| below this (relative to max(1, |x|)) gives no secant
    model_slope: float = 0.0  #: ∂Δθ0/∂x on the model, rad per unit of x
    slope: float = 0.0  #: the slope in use (the model's, then measured secants)
    phase: str = "holonomic"
    repeat_cycle: int | None = None  #: cycles after which |Δθ0| ≤ tolerance first
    reoriented_cycle: int | None = None  #: cycles after which |e| ≤ tolerance too
    cycles: list[MeasuredCycle] = field(default_factory=list)
    prior: MeasuredCycle | None = None  #: a cycle measured before the correction (:meth:`prime`), index 0
    _target: float = 0.0  #: what the next cycle aims at

    def start(self, model_slope: float) -> None:
        self.model_slope = self.slope = float(model_slope)

    @property
    def done(self) -> bool:
        """Whether the motion repeats and the attitude is back."""
        return self.reoriented_cycle is not None

    def aim(self, attitude_error: float) -> float:
        """The turn the next cycle should give, rad."""
        if self.phase == "holonomic":
            return 0.0
        return -max(-self.max_turn, min(self.max_turn, attitude_error))

    def prime(self, parameter: float, change: float, attitude_error: float) -> float:
        """Start from a cycle measured before the correction (the open loop's last, at ``parameter``): the first
        corrected cycle then runs where that measurement says, not where the model does, and the first secant
        is through it. Returns the first corrected cycle's parameter."""
        self.prior = MeasuredCycle(0, "open loop", float(parameter), 0.0, float(change), float(attitude_error))
        self._target = self.aim(attitude_error)
        return self._step(parameter, change)

    def holding(self) -> float:
        """The parameter of the loop to hold once :attr:`done`: the measured cycle of the smallest |Δθ0| stepped to
        Δθ0 = 0 by the slope in use. (The last update aimed at −e, which held would turn the base by −e every
        cycle; a step back from the last reorienting cycle would carry the slope's error over that cycle's whole
        turn.)"""
        best = min(self.cycles, key=lambda c: abs(c.theta0_change))
        self._target = 0.0
        return self._step(best.parameter, best.theta0_change)

    def record(self, parameter: float, change: float, attitude_error: float, phase: str = "hold") -> None:
        """Keep a cycle as measured that corrects nothing (a hold's: the final loop run on unchanged)."""
        index = len(self.cycles) + 1
        self.cycles.append(MeasuredCycle(index, phase, float(parameter), 0.0, float(change), float(attitude_error)))

    def update(self, parameter: float, change: float, attitude_error: float, predicted: float | None = None) -> float:
        """Record a measured cycle (its parameter, Δθ0 and e [rad]) and return the next cycle's parameter.

        The next cycle's Δθ0 at this parameter is taken to be this cycle's, or ``predicted``.
        """
        k = len(self.cycles)
        self.cycles.append(
            MeasuredCycle(k + 1, self.phase, float(parameter), self._target, float(change), float(attitude_error))
        )
        if self.phase == "holonomic" and abs(change) <= self.tolerance:
            self.phase, self.repeat_cycle = "reorient", k + 1
        if self.phase == "reorient" and self.reoriented_cycle is None and abs(attitude_error) <= self.tolerance:
            self.reoriented_cycle = k + 1
        known = ([self.prior] if self.prior is not None else []) + self.cycles
        if len(known) - 1 >= self.first_secant:
            prev = known[-2]
            step = parameter - prev.parameter
            if abs(step) > self.min_step * max(1.0, abs(parameter)):
                secant = (change - prev.theta0_change) / step
                if self._trusted(secant):
                    self.slope = secant
        self._target = self.aim(attitude_error)
        return self._step(parameter, predicted if predicted is not None else change)

    def _step(self, parameter: float, expected: float) -> float:
        """The parameter whose cycle gives the target, by the slope in use from a cycle expected to give
        ``expected`` at ``parameter``."""
        if not self.slope:  # no slope yet: nothing to correct with
            return parameter
        return parameter + (self._target - expected) / self.slope

    def _trusted(self, secant: float) -> bool:
        if self.trust is None:
            return secant == secant and abs(secant) not in (0.0, float("inf"))
        ratio = secant / self.model_slope
        return 1.0 / self.trust <= ratio <= self.trust

    @property
    def summary(self) -> str:
        """When the motion repeated and when the attitude came back, in words."""
        if not self.cycles:
            return "no cycle measured"
        last = self.cycles[-1]
        text = (
            f"repeats (|Δθ0| ≤ {self.tolerance:g} rad) after {_cycles(self.repeat_cycle)}"
            if self.repeat_cycle
            else f"not yet repeating after {_cycles(len(self.cycles))} (|Δθ0| {abs(last.theta0_change):.1e} rad)"
        )
        text += (
            f", attitude back after {self.reoriented_cycle}"
            if self.reoriented_cycle
            else f", attitude error {last.attitude_error:.1e} rad left"
        )
        return f"{text}; last cycle's Δθ0 {last.theta0_change:.1e} rad"

    JSON: ClassVar[tuple[Entry, ...]] = (
        "tolerance",
        "max_turn",
        "repeat_cycle",
        "reoriented_cycle",
        "model_slope",
        ("theta0_drift_per_cycle", lambda c: c.cycles[-1].theta0_change if c.cycles else None),
        ("final_attitude_error", lambda c: c.cycles[-1].attitude_error if c.cycles else None),
        ("amplitude", lambda c: [k.parameter for k in c.cycles]),
        ("theta0_change", lambda c: [k.theta0_change for k in c.cycles]),
        ("attitude_error", lambda c: [k.attitude_error for k in c.cycles]),
    )


def _cycles(count: int) -> str:
    return f"{count} cycle{'' if count == 1 else 's'}"


__all__ = ["MeasuredCycle", "SecantCorrection"]
