r"""ζ of Eq. (9): the net change of θ0 around a loop, two ways, and its exact gradient.

Line integral (Eq. 3 around ∂D). With nodes :math:`t_k = k/N` of the trapezoid rule,

.. math:: \zeta = \oint g\cdot d\theta \approx \frac1N \sum_k g(\theta(t_k))\cdot\theta'(t_k).

The integrand is smooth and 1-periodic, so the error falls exponentially with N; 64 nodes
reach machine precision on the note's ellipses (``bench`` measures the node count).

Surface integral (Eq. 4). :math:`\zeta = \int_D F\,dA` with the loop's own surface rule
(:meth:`~pipeline.loops.family.PlaneLoop.surface_quadrature`, strips from a fixed line). By
Stokes' theorem both give the same number; they are computed from different quantities (g on
the boundary, F inside), so their agreement checks the model's curvature.

Gradient. Moving the boundary changes the enclosed integral by the flux of F through the
moving boundary: for a family θ(t; p) of closed loops,

.. math:: \frac{\partial\zeta}{\partial p_i} = \int_0^1 F(\theta(t))\,
          \Big(\frac{\partial\theta}{\partial p_i}\times\frac{\partial\theta}{\partial t}\Big)\,dt,

with × the planar cross product. One pass of F over the boundary nodes gives every partial,
for any family (its ∂θ/∂p from :meth:`~pipeline.loops.family.LoopFamily.parameter_derivatives`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.arm import FreeFloatingArm
from .family import SURFACE_NODES, LoopFamily, PlaneLoop

LINE_NODES = 64  #: trapezoid nodes of the line integral (machine precision on the note's loops)


def plane_connection(arm: FreeFloatingArm, loop: PlaneLoop, theta: np.ndarray) -> np.ndarray:
    """(g_p, g_q) at joint angles (..., n): the connection restricted to the loop plane."""
    return arm.connection(theta)[..., list(loop.plane)]


def plane_curvature(arm: FreeFloatingArm, loop: PlaneLoop, theta: np.ndarray) -> np.ndarray:
    """F_pq = ∂g_q/∂θ_p − ∂g_p/∂θ_q at joint angles (...) [1/rad]; F of Eq. (6) for n = 2."""
    p, q = loop.plane
    return arm.curvature_matrix(theta)[..., p, q]


def zeta_line(arm: FreeFloatingArm, loop: PlaneLoop, nodes: int = LINE_NODES) -> float:
    """ζ by the trapezoid rule on the line integral of g, rad."""
    t = np.arange(nodes) / nodes
    return line_sum(plane_connection(arm, loop, loop.points(t)), loop.plane_tangent(t))


def line_sum(g: np.ndarray, tangent: np.ndarray) -> float:
    """The trapezoid rule's ζ = (1/N) Σ_k g(θ(t_k))·θ′(t_k) from the plane connection (N, 2) and the
    tangents (N, 2) at the nodes, rad."""
    return float(np.mean(np.sum(g * tangent, axis=-1)))


def zeta_surface(arm: FreeFloatingArm, loop: PlaneLoop, nodes: tuple[int, int] = SURFACE_NODES) -> float:
    """ζ by the surface integral of F over the enclosed region, rad."""
    points, weights = loop.surface_quadrature(nodes)
    return float(np.sum(weights * plane_curvature(arm, loop, points)))


@dataclass(frozen=True)
class ZetaGradient:
    """ζ [rad] and ∂ζ/∂p [rad per unit of each parameter] from one pass over the boundary."""

    zeta: float
    gradient: np.ndarray  #: (k,)


def zeta_gradient(arm: FreeFloatingArm, family: LoopFamily, p: np.ndarray, nodes: int = LINE_NODES) -> ZetaGradient:
    """ζ (line integral) and every ∂ζ/∂p_i by the boundary-flux formula of the module doc."""
    loop = family.loop(p)
    t = np.arange(nodes) / nodes
    theta = loop.points(t)
    return boundary_flux(
        family, p, t, loop.plane_tangent(t), plane_connection(arm, loop, theta), plane_curvature(arm, loop, theta)
    )


def boundary_flux(
    family: LoopFamily, p: np.ndarray, t: np.ndarray, tangent: np.ndarray, g: np.ndarray, f: np.ndarray
) -> ZetaGradient:
    """ζ and ∂ζ/∂p of ``family.loop(p)`` from its nodes t (N,), tangents (N, 2), plane connection
    (N, 2) and curvature F_pq (N,) there (the model's part, evaluated by the caller)."""
    d = family.parameter_derivatives(p, t)  # (k, N, 2)
    flux = np.mean(f * (d[..., 0] * tangent[:, 1] - d[..., 1] * tangent[:, 0]), axis=-1)
    return ZetaGradient(line_sum(g, tangent), flux)
