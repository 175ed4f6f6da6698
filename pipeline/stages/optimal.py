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
    family: LoopFamily | None = None,
    step_bound: float = STEP_BOUND,
    turn: NetTurn | None = None,
) -> tuple[PlaneLoop, int]:
    """The clearest loop of ``start``'s family and area with ζ = target, from ``start`` (each chart
    coordinate within ``step_bound`` of the start's); and the number of SLSQP iterations. Returns
    ``start`` itself when the optimization leaves the chart. The result may cross itself: the caller
    checks (:attr:`~pipeline.loops.family.PlaneLoop.simple`)."""
    family = family or start.make_family()
    chart = family.chart(start.params, settings.metric)
    t = np.arange(SAMPLES) / SAMPLES
    plane = start.plane
    x0 = chart.x0.copy()

    cache: dict[bytes, tuple[Any, ...]] = {}

    def sample(x: np.ndarray) -> tuple[Any, ...]:
        """At chart point x: plane angles (T, 2), margins (T,), ∇m (T, 2), ∂θ/∂x (T, 2, m), ζ, ∇_x ζ."""
        key = x.tobytes()
        if key not in cache:
            if not chart.valid(x):  # off the chart (a collapsed loop): every constraint violated
                m = len(x)
                cache[key] = (
                    np.zeros((SAMPLES, 2)),
                    np.zeros(SAMPLES),
                    np.ones((SAMPLES, 2)),
                    np.zeros((SAMPLES, 2, m)),
                    np.inf,
                    np.zeros(m),
                )
            else:
                p = chart.params(x)
                loop = family.loop(p)
                theta = loop.points(t)
                margin, grad = margin_and_gradient(arm, theta, plane)
                jac = chart.jacobian(x)
                dtheta = np.einsum("ktj,km->tjm", family.parameter_derivatives(p, t), jac)
                zeta, gradient = net_zeta_gradient(arm, family, p, turn)  # the net turn with angular momentum
                cache.clear()
                cache[key] = (theta[:, list(plane)], margin, grad, dtheta, zeta, gradient @ jac)
        return cache[key]

    def clearance(z: np.ndarray) -> np.ndarray:
        _, margin, grad, *_ = sample(z[:-1])
        return np.abs(margin) / np.linalg.norm(grad, axis=1) - z[-1]

    def clearance_jac(z: np.ndarray) -> np.ndarray:
        _, margin, grad, dtheta, *_ = sample(z[:-1])
        norm = np.linalg.norm(grad, axis=1)
        d = np.sign(margin)[:, None] * np.einsum("tj,tjm->tm", grad, dtheta) / norm[:, None]
        return np.hstack([d, -np.ones((SAMPLES, 1))])

    def zeta_residual(z: np.ndarray) -> float:
        return float(sample(z[:-1])[4]) - settings.target_zeta

    def zeta_jac(z: np.ndarray) -> np.ndarray:
        return np.append(sample(z[:-1])[5], 0.0)

    lo, hi = arm.joint_limits[list(plane), 0], arm.joint_limits[list(plane), 1]
    constraints = [
        {"type": "eq", "fun": zeta_residual, "jac": zeta_jac},
        {"type": "ineq", "fun": clearance, "jac": clearance_jac},
    ]
    if np.all(np.isfinite(np.concatenate([lo, hi]))):
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda z: np.concatenate([(sample(z[:-1])[0] - lo).ravel(), (hi - sample(z[:-1])[0]).ravel()]),
                "jac": lambda z: np.hstack(
                    [
                        np.concatenate(
                            [sample(z[:-1])[3].reshape(-1, len(x0)), -sample(z[:-1])[3].reshape(-1, len(x0))]
                        ),
                        np.zeros((4 * SAMPLES, 1)),
                    ]
                ),
            }
        )
    _, margin, grad, *_ = sample(x0)
    c0 = float(np.min(np.abs(margin) / np.linalg.norm(grad, axis=1)))
    bounds = [(xi - step_bound, xi + step_bound) for xi in x0] + [(0.0, None)]
    result = minimize(
        lambda z: -z[-1],
        np.append(x0, c0),
        jac=lambda z: np.append(np.zeros(len(x0)), -1.0),
        method="SLSQP",
        bounds=bounds,
        constraints=constraints,
        options={"maxiter": MAX_ITERATIONS, "ftol": 1e-8},
    )
    x = result.x[:-1]
    if not chart.valid(x):
        return start, int(result.nit)
    best = family.loop(chart.params(x))
    # polish ζ back onto the target with Newton steps along ∇ζ (SLSQP meets the equality to its ftol only)
    for _ in range(4):
        r = net_zeta(arm, best, turn) - settings.target_zeta
        if abs(r) <= 1e-15:
            break
        g = net_zeta_gradient(arm, family, chart.params(x), turn)[1] @ chart.jacobian(x)
        x = x - r * g / float(g @ g)
        best = family.loop(chart.params(x))
    return best, int(result.nit)
