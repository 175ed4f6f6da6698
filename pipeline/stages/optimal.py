r"""Optimal loops: the loop of a family that keeps farthest from the dynamic singular set.

For any family, on its constant-area chart x ↦ p(x) (:mod:`pipeline.loops.family`), solve

.. math:: \max_{x,\,c}\; c \quad\text{s.t.}\quad \zeta(p(x)) = \zeta^*, \qquad
          d_k(p(x)) = \frac{|m(\theta(t_k; p))|}{\|\nabla m(\theta(t_k; p))\|} \ge c \;(k = 1..K),
          \qquad \theta_{lo} \le \theta(t_k; p) \le \theta_{hi},

with scipy's SLSQP. The gradients are analytic where the quantities are: ∂ζ/∂p by the boundary
flux of :mod:`pipeline.loops.zeta`, ∂θ/∂p from the family; for the clearance of each sample,
∂d_k/∂p = sign(m_k) ∇m_k·∂θ_k/∂p / |∇m_k| (the first-order distance moves with the margin; the
change of |∇m| is left out), ∇m by central differences (:mod:`pipeline.model.clearance`). The
start is a loop with ζ = ζ* that crosses no singularity (the search's root); the result is
checked again on :data:`~pipeline.loops.family.BOUNDARY_SAMPLES` samples and kept only if it is
still holonomic to the tolerance, inside the limits, and clearer than the start.

The first-order d_k is the optimization's smooth stand-in for the distance: the loops are judged, and
their clearance reported, by the distance itself (:mod:`pipeline.model.singular_set`), which is where
the selection's climbs (:func:`~pipeline.stages.selection.select_optimal`) compare them. Optimizing the
distance itself, whose gradient jumps wherever a sample's nearest singular point changes branch, stops
short (0.082 rad against 0.094 on ``fourier_no_safe_ellipse``) or runs into loops that cross themselves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import minimize

from ..loops.family import LoopFamily, PlaneLoop
from ..loops.turn import NetTurn, net_zeta, net_zeta_gradient
from ..model.clearance import margin_and_gradient
from ..model.planar import PlanarArm
from ..settings import SearchSettings

SAMPLES = 64  #: loop samples whose clearance the optimization constrains
MAX_ITERATIONS = 40
STEP_BOUND = 0.6  #: the optimization keeps each chart coordinate within this of the start [rad]


def optimal_loop(
    arm: PlanarArm,
    start: PlaneLoop,
    settings: SearchSettings,
    *,
    family: LoopFamily | None = None,
    step_bound: float = STEP_BOUND,
    turn: NetTurn | None = None,
) -> tuple[PlaneLoop, int]:
    """The clearest loop of ``start``'s family and area with ζ = target, from ``start`` (each chart
    coordinate within ``step_bound`` of the start's); and the number of SLSQP iterations. Returns
    ``start`` itself when the optimization leaves the chart. The result may cross itself: the caller
    checks (:attr:`~pipeline.loops.family.PlaneLoop.simple`)."""
    problem = _Clearest(arm, start, settings, family or start.make_family(), turn=turn)
    x0 = problem.chart.x0.copy()
    _, margin, grad, *_ = problem.sample(x0)
    c0 = float(np.min(np.abs(margin) / np.linalg.norm(grad, axis=1)))
    bounds = [(xi - step_bound, xi + step_bound) for xi in x0] + [(0.0, None)]
    result = minimize(
        lambda z: -z[-1],
        np.append(x0, c0),
        jac=lambda z: np.append(np.zeros(len(x0)), -1.0),
        method="SLSQP",
        bounds=bounds,
        constraints=problem.constraints(),
        options={"maxiter": MAX_ITERATIONS, "ftol": 1e-8},
    )
    x = result.x[:-1]
    if not problem.chart.valid(x):
        return start, int(result.nit)
    return problem.polish(x), int(result.nit)


class _Clearest:
    """The optimization of the module doc on one family's chart: its samples at a chart point (cached: SLSQP
    asks for the constraints and their Jacobians at one point in turn), its constraints, and the polish."""

    def __init__(
        self, arm: PlanarArm, start: PlaneLoop, settings: SearchSettings, family: LoopFamily, *, turn: NetTurn | None
    ):
        self.arm, self.settings, self.family, self.turn = arm, settings, family, turn
        self.chart = family.chart(start.params, settings.metric)
        self.plane = start.plane
        self.t = np.arange(SAMPLES) / SAMPLES
        self._cache: dict[bytes, tuple[Any, ...]] = {}

    def sample(self, x: np.ndarray) -> tuple[Any, ...]:
        """At chart point x: plane angles (T, 2), margins (T,), ∇m (T, 2), ∂θ/∂x (T, 2, m), ζ, ∇_x ζ."""
        key = x.tobytes()
        if key not in self._cache:
            self._cache.clear()
            self._cache[key] = self._at(x)
        return self._cache[key]

    def _at(self, x: np.ndarray) -> tuple[Any, ...]:
        chart, family, m = self.chart, self.family, len(x)
        if not chart.valid(x):  # off the chart (a collapsed loop): every constraint violated
            return (
                np.zeros((SAMPLES, 2)),
                np.zeros(SAMPLES),
                np.ones((SAMPLES, 2)),
                np.zeros((SAMPLES, 2, m)),
                np.inf,
                np.zeros(m),
            )
        p = chart.params(x)
        theta = family.loop(p).points(self.t)
        margin, grad = margin_and_gradient(self.arm, theta, self.plane)
        jac = chart.jacobian(x)
        dtheta = np.einsum("ktj,km->tjm", family.parameter_derivatives(p, self.t), jac)
        zeta, gradient = net_zeta_gradient(self.arm, family, p, self.turn)  # the net turn with angular momentum
        return theta[:, list(self.plane)], margin, grad, dtheta, zeta, gradient @ jac

    def constraints(self) -> list[dict[str, Any]]:
        """SLSQP's constraints on z = (x, c): ζ = target, every sample's clearance ≥ c, and the joint limits
        where the plane's joints have them."""
        out = [
            {"type": "eq", "fun": self.zeta_residual, "jac": self.zeta_jac},
            {"type": "ineq", "fun": self.clearance, "jac": self.clearance_jac},
        ]
        lo, hi = self.limits
        if np.all(np.isfinite(np.concatenate([lo, hi]))):
            out.append({"type": "ineq", "fun": self.within, "jac": self.within_jac})
        return out

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        plane = list(self.plane)
        return self.arm.joint_limits[plane, 0], self.arm.joint_limits[plane, 1]

    def clearance(self, z: np.ndarray) -> np.ndarray:
        _, margin, grad, *_ = self.sample(z[:-1])
        return np.abs(margin) / np.linalg.norm(grad, axis=1) - z[-1]

    def clearance_jac(self, z: np.ndarray) -> np.ndarray:
        _, margin, grad, dtheta, *_ = self.sample(z[:-1])
        norm = np.linalg.norm(grad, axis=1)
        d = np.sign(margin)[:, None] * np.einsum("tj,tjm->tm", grad, dtheta) / norm[:, None]
        return np.hstack([d, -np.ones((SAMPLES, 1))])

    def zeta_residual(self, z: np.ndarray) -> float:
        return float(self.sample(z[:-1])[4]) - self.settings.target_zeta

    def zeta_jac(self, z: np.ndarray) -> np.ndarray:
        return np.append(self.sample(z[:-1])[5], 0.0)

    def within(self, z: np.ndarray) -> np.ndarray:
        lo, hi = self.limits
        angles = self.sample(z[:-1])[0]
        return np.concatenate([(angles - lo).ravel(), (hi - angles).ravel()])

    def within_jac(self, z: np.ndarray) -> np.ndarray:
        dtheta = self.sample(z[:-1])[3].reshape(-1, len(z) - 1)
        return np.hstack([np.concatenate([dtheta, -dtheta]), np.zeros((4 * SAMPLES, 1))])

    def polish(self, x: np.ndarray) -> PlaneLoop:
        """The loop at x with ζ polished back onto the target by Newton steps along ∇ζ (SLSQP meets the
        equality to its ftol only)."""
        chart, family, turn, target = self.chart, self.family, self.turn, self.settings.target_zeta
        best = family.loop(chart.params(x))
        for _ in range(4):
            r = net_zeta(self.arm, best, turn) - target
            if abs(r) <= 1e-15:
                break
            g = net_zeta_gradient(self.arm, family, chart.params(x), turn)[1] @ chart.jacobian(x)
            x = x - r * g / float(g @ g)
            best = family.loop(chart.params(x))
        return best
