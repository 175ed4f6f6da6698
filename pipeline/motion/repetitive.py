r"""The repetitive tracking law: the null-space motion of a holonomic loop, corrected cycle to cycle.

- :class:`Repetitive`: :math:`\dot\theta = J_G^{+}\dot x_d + N\,u`,
  :math:`u = \dot\theta_r + K_\theta(\theta_r - \theta) + a\,(\dot w + K_\theta w)`, with the
  reference θ_r(t) (the holonomic loop θ*(t) whose image is tracked, or the start configuration
  held still for any other closed path), the gain K_θ [1/s] and a null-space shape w(τ) of
  amplitude a [rad]. On the holonomic loop, :math:`J_G^{+}\dot x_d + N\dot\theta^* = \dot\theta^*`, so
  a = 0 retraces the loop. The feedback sees only the null-space part of θ_r − θ, so it settles the
  redundant coordinate at the rate K_θ but cannot return the base angle: a start off the loop leaves a
  base offset Δ behind, and with it a drift of about cΔ per cycle (the three-link arm: c ≈ 0.03).

**Cycle-to-cycle correction** (:class:`~pipeline.results.correction.SecantCorrection`, with the amplitude
as its parameter). The base attitude is measured once per
cycle. An excursion δ(t) of the joints that vanishes at the cycle's ends turns the base, to first
order, by :math:`\int \delta^T F\,\dot\theta\,dt` (Stokes on the strip between the two paths). Of
the null-space excursions the one that turns it most per radian is
:math:`w \propto (1 - \cos 2\pi\tau)\,N F\dot\theta` (:func:`null_shape`, normalised to a peak of
1 rad); its window keeps the reference unchanged, with zero rate, where one cycle meets the next. (The
joints also move in the range of J_G⁺ to keep x_E on the path while the base turns, which changes
the slope by tens of percent, so the slope is measured, never predicted.)

After each cycle the amplitude a is set from the measured turn Δθ0(a) by a secant step, started
from the model's slope ∂Δθ0/∂a (central differences of one cycle on the model): first until the
motion repeats (|Δθ0| ≤ tolerance per cycle), then aiming at Δθ0 = −clip(e, ±max_turn) until the
accumulated attitude error e is removed too.

Gains, measured on the three-link arm from a start 0.05 rad off the loop in joint 3: K_θ = 1, 2, 5,
10, 20 /s repeat after 29, 17, 9, 7, 6 cycles; 20 /s (the default) is also what makes a circle, no
loop's image, repeat within 10 cycles (10 /s takes about 18). Larger starts repeat too (−0.3 rad in
7 cycles) but return the base only at ``max_turn`` per cycle: the 2.9e-2 rad that start leaves takes
more than 60 cycles. Larger turns per cycle need amplitudes of tenths of a radian, where Δθ0(a) is no
longer linear and the secant overshoots.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..results.correction import SecantCorrection
from ..schema import SMALLEST_TOLERANCE, key
from .laws import CycleEnd, Reference, resolved_rates

if TYPE_CHECKING:
    from ..model.planar import PlanarArm
    from .workspace_paths import WorkspacePath

TWO_PI = 2.0 * math.pi
SHAPE_NODES = 64  #: samples of a cycle for the null-space shape
SLOPE_STEP = 1e-2  #: rad of amplitude, the central difference of the model's slope
SECANT_TRUST = 5.0  #: a measured secant slope is used within this factor of the model's


@dataclass(frozen=True)
class RepetitiveTable:
    """``[tracking]`` keys of ``law = "repetitive"``."""

    joint_gain: float = key(20.0, ge=0, le=100.0, doc="repetitive law: feedback on θ* − θ in the null space [1/s]")
    correct: bool = key(
        True, doc="repetitive law: correct cycle to cycle from the measured base attitude (false: the feedback alone)"
    )
    correction_tolerance: float = key(
        1e-10,
        ge=SMALLEST_TOLERANCE,
        le=1e-3,
        doc="repetitive law: |Δθ0| per cycle, then the attitude error, to reach [rad]",
    )
    max_turn: float = key(
        5e-4, gt=0, le=0.05, doc="repetitive law: the largest base turn a correcting cycle aims at [rad]"
    )


class NullShape:
    r"""A null-space shape w(τ) (n,) [rad] over one cycle, τ = t/T ∈ [0, 1), as its Fourier series.

    Built from M samples at τ_i = i/M; :meth:`__call__` gives w(τ) and dw/dτ.
    """

    def __init__(self, samples: np.ndarray):
        m = len(samples)
        c = np.fft.rfft(samples, axis=0) / m
        keep = c[: (m + 1) // 2]
        self._mean = keep[0].real
        w = TWO_PI * np.arange(1, len(keep))
        self._w, self._cos, self._sin = w, 2 * keep[1:].real, -2 * keep[1:].imag  # (K,), (K, n), (K, n)

    def __call__(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        phase = self._w * tau
        cos, sin = np.cos(phase), np.sin(phase)
        value = self._mean + cos @ self._cos + sin @ self._sin
        return value, (self._w * cos) @ self._sin - (self._w * sin) @ self._cos


def null_shape(arm: PlanarArm, theta: np.ndarray, rate: np.ndarray, rows: list[int] | None = None) -> NullShape | None:
    r"""The shape :math:`w(\tau) \propto (1 - \cos 2\pi\tau)\,N F \dot\theta` along one cycle's motion.

    ``theta`` and ``rate`` (M, n) are θ and θ̇ at τ_i = i/M. Normalised to max ‖w‖ = 1 rad; None
    where it vanishes (n = 2, whose null space is empty, or a motion along which F turns nothing).
    ``rows``: the rows of J_G the task uses (default: all of them).
    """
    tau = np.arange(len(theta)) / len(theta)
    j_g = arm.generalized_jacobian(theta)
    j_g = j_g if rows is None else j_g[:, rows]
    f = arm.curvature_matrix(theta)
    pinv = np.linalg.pinv(j_g)  # (M, n, m)
    push = np.einsum("mij,mj->mi", f, rate)  # F θ̇, (M, n)
    null = push - np.einsum("mij,mj->mi", pinv, np.einsum("mij,mj->mi", j_g, push))
    w = (1.0 - np.cos(TWO_PI * tau))[:, None] * null
    peak = float(np.max(np.linalg.norm(w, axis=1)))
    if not peak > 1e-12:
        return None
    return NullShape(w / peak)


@dataclass(frozen=True)
class Repetitive:
    r"""The repetitive law of the module doc: J_G⁺ẋ_d plus, in the null space, the reference's rate,
    feedback K_θ [1/s] toward it, and ``amplitude`` [rad] of ``shape``; ``period`` [s] of a cycle.
    ``correction``: the cycle-to-cycle correction of the amplitude (None: the feedback alone)."""

    reference: Reference
    gain: float
    period: float
    shape: NullShape | None = None
    amplitude: float = 0.0
    correction: SecantCorrection | None = None
    arm: Any = field(default=None, repr=False)  #: the model, whose J_G and F give the null-space shape
    predicted: float | None = None  #: the model's turn at amplitude 0 for the cycle after the first
    name: str = "repetitive"
    Table: ClassVar[type] = RepetitiveTable

    @classmethod
    def build(cls, arm: PlanarArm, path: WorkspacePath, start: np.ndarray, table: RepetitiveTable | None) -> Repetitive:
        """The law for ``path``: its reference the loop whose image ``path`` is (a path with ``joints``, a
        :class:`~pipeline.motion.workspace_paths.LoopImage`), else ``start`` held still; corrected cycle to cycle
        on a redundant planar arm (``table.correct``; a spatial arm's base turns about three axes, which one
        amplitude does not correct)."""
        table = table if table is not None else RepetitiveTable()
        joints = getattr(path, "joints", None)
        if joints is not None:

            def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
                theta, rate, _ = joints(t)
                return theta, rate

        else:
            still = np.array(start, float), np.zeros(len(start))

            def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
                return still

        correction = amplitude_correction(table.correction_tolerance, table.max_turn)
        return cls(
            reference,
            table.joint_gain,
            path.period,
            correction=correction if table.correct and arm.n > 2 and arm.kind == "planar" else None,
            arm=arm,
        )

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        ref, ref_rate = self.reference(t)
        u = ref_rate + self.gain * (ref - theta)
        if self.shape is not None and self.amplitude:
            w, dw = self.shape((t / self.period) % 1.0)
            u = u + self.amplitude * (dw / self.period + self.gain * w)
        return resolved_rates(j_g, xdot) + u - resolved_rates(j_g, j_g @ u)

    def with_amplitude(self, amplitude: float) -> Repetitive:
        return replace(self, amplitude=float(amplitude))

    def next_cycle(self, cycle: CycleEnd) -> Repetitive:
        """The law for the cycle after ``cycle``: after the first, the shape and the model's slope
        (:func:`start_correction`; without them the feedback alone); after each, the amplitude from the
        measured turn by the secant step."""
        law = self
        if law.correction is None:
            return law
        if cycle.index == 0 and cycle.index + 1 < cycle.cycles:  # a next cycle to correct
            theta, rate = cycle.motion(np.arange(SHAPE_NODES) / SHAPE_NODES)
            started = start_correction(
                law.arm,
                law,
                theta,
                rate,
                rows=cycle.rows,
                model_turn=lambda shaped: cycle.model_turn(shaped, cycle.end),
            )
            if started is None:
                return replace(law, correction=None)
            law, slope, predicted = started
            law = replace(law, predicted=predicted)
            assert law.correction is not None
            law.correction.start(slope)
        assert law.correction is not None
        turn, error = cycle.end[0] - cycle.start[0], cycle.end[0] - cycle.first[0]
        expected = law.predicted if cycle.index == 0 else None
        return law.with_amplitude(law.correction.update(law.amplitude, turn, error, expected))


def amplitude_correction(tolerance: float, max_turn: float) -> SecantCorrection:
    """The secant correction of the null-space amplitude a [rad]: its first cycle (which starts off the
    periodic motion) left out of the secants, secants trusted within :data:`SECANT_TRUST` of the model's
    slope, none from amplitude steps under 1e-9 rad."""
    return SecantCorrection(tolerance, max_turn, first_secant=2, trust=SECANT_TRUST, min_step=1e-9)


def start_correction(
    arm: PlanarArm,
    law: Repetitive,
    theta: np.ndarray,
    rate: np.ndarray,
    *,
    rows: list[int],
    model_turn: Callable[[Repetitive], float],
) -> tuple[Repetitive, float, float] | None:
    r"""The repetitive law's correction, started after its first cycle: the null-space shape
    (:func:`null_shape`) of one cycle's motion θ, θ̇ (M, n) for the task's ``rows`` of J_G, and the
    model's slope ∂Δθ0/∂a by central differences (:data:`SLOPE_STEP`) of ``model_turn(law)``, the
    base's turn [rad] over one model cycle from the first cycle's end. Returns the shaped law, the slope
    and the turn at a = 0 (the next cycle's prediction), or None where there is nothing to correct
    with (no shape, or a slope under 1e-12)."""
    shape = null_shape(arm, theta, rate, rows)
    if shape is None:
        return None
    law = replace(law, shape=shape)
    up, still, down = (model_turn(law.with_amplitude(a)) for a in (SLOPE_STEP, 0.0, -SLOPE_STEP))
    slope = (up - down) / (2 * SLOPE_STEP)
    if not abs(slope) > 1e-12:
        return None
    return law, slope, still


__all__ = [
    "NullShape",
    "Repetitive",
    "RepetitiveTable",
    "amplitude_correction",
    "null_shape",
    "start_correction",
]
