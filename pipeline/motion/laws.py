r"""Tracking laws: the joint rates that follow a workspace path, and the repetitive law's correction.

A law maps the measured state to joint rates that realise the path's velocity ẋ_d,
:math:`J_G\dot\theta = \dot x_d`. For n = 2 that fixes θ̇; for n > 2 a law also chooses the
motion in the null space of J_G, :math:`N = I - J_G^{+}J_G`, and that choice decides whether the
motion repeats.

- :class:`Pseudoinverse` (Eq. 12, the note's): :math:`\dot\theta = J_G^{+}\dot x_d`, no null-space
  motion. The joints need not come back after a cycle, and the base drifts.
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
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from ..model.planar import PlanarArm
from ..results.correction import SecantCorrection
from .workspace_paths import WorkspacePath

Reference = Callable[[float], tuple[np.ndarray, np.ndarray]]  #: t ↦ θ_r(t), θ̇_r(t) [rad, rad/s]


def resolved_rates(j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    r"""Joint rates :math:`J_G^{+}\dot x = J_G^T (J_G J_G^T)^{-1} \dot x` [rad/s] for one (m, n) task Jacobian.

    For one end effector :math:`J_G J_G^T` is 2×2 for every n and is inverted in closed form; a task of
    several end effectors' rows (m > 2) is solved by LAPACK.
    """
    if j_g.shape[0] != 2:
        return j_g.T @ np.linalg.solve(j_g @ j_g.T, xdot)
    (p, r), (_, s) = (j_g @ j_g.T).tolist()
    x, y = xdot.tolist()
    det = p * s - r * r
    return j_g.T @ np.array([(s * x - r * y) / det, (p * y - r * x) / det])


class TrackingLaw(Protocol):
    """Joint rates [rad/s] from the time [s], the measured joints θ [rad], J_G [m/rad] there and ẋ_d [m/s]."""

    @property
    def name(self) -> str: ...

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Pseudoinverse:
    r""":math:`\dot\theta = J_G^{+}\dot x_d` (Eq. 12)."""

    name: str = "pseudoinverse"

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        return resolved_rates(j_g, xdot)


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


TWO_PI = 2.0 * math.pi
SHAPE_NODES = 64  #: samples of a cycle for the null-space shape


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
    feedback K_θ [1/s] toward it, and ``amplitude`` [rad] of ``shape``; ``period`` [s] of a cycle."""

    reference: Reference
    gain: float
    period: float
    shape: NullShape | None = None
    amplitude: float = 0.0
    name: str = "repetitive"

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        ref, ref_rate = self.reference(t)
        u = ref_rate + self.gain * (ref - theta)
        if self.shape is not None and self.amplitude:
            w, dw = self.shape((t / self.period) % 1.0)
            u = u + self.amplitude * (dw / self.period + self.gain * w)
        return resolved_rates(j_g, xdot) + u - resolved_rates(j_g, j_g @ u)

    def with_amplitude(self, amplitude: float) -> Repetitive:
        return replace(self, amplitude=float(amplitude))


def pseudoinverse_rhs(
    arm: PlanarArm, path: WorkspacePath, end_effector: int = 0
) -> Callable[[float, np.ndarray], np.ndarray]:
    r"""d/dt (θ0, θ) under Eq. (12) on the model, on Python floats: :math:`\dot\theta = J_G^T (J_G J_G^T)^{-1}
    \dot x_d`, :math:`\dot\theta_0 = g\cdot\dot\theta` (the same numbers as the general right-hand side with
    :class:`~pipeline.motion.laws.Pseudoinverse`, without its arrays), J_G the rows of end effector
    ``end_effector`` (an index)."""

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        theta0, *theta = y.tolist()
        g, _, _, jacobian = arm.rows_at(theta, theta0)
        jx, jy = jacobian[2 * end_effector], jacobian[2 * end_effector + 1]
        vx, vy = path.velocity(t)
        p = r = s = 0.0
        for a, b in zip(jx, jy):
            p += a * a
            r += a * b
            s += b * b
        det = p * s - r * r
        lx, ly = (s * vx - r * vy) / det, (p * vy - r * vx) / det
        rate = [a * lx + b * ly for a, b in zip(jx, jy)]
        return np.array([sum(gi * ri for gi, ri in zip(g, rate)), *rate])

    return rhs


SLOPE_STEP = 1e-2  #: rad of amplitude, the central difference of the model's slope
SECANT_TRUST = 5.0  #: a measured secant slope is used within this factor of the model's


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
    "Pseudoinverse",
    "Repetitive",
    "TrackingLaw",
    "amplitude_correction",
    "null_shape",
    "pseudoinverse_rhs",
    "resolved_rates",
    "start_correction",
]
