r"""ζ of Eq. (9): the net change of θ0 around a loop, two ways, and its gradient.

Line integral (Eq. 3 around ∂D). With nodes :math:`t_k = k/N` of the trapezoid rule,

.. math:: \zeta = \oint g\cdot d\theta \approx \frac1N \sum_k g(\theta(t_k))\cdot\theta'(t_k).

The integrand is smooth and 1-periodic, so the error falls exponentially with N; 64 nodes
reach machine precision on the note's ellipses (``bench`` measures the node count).

Surface integral (Eq. 4). With the map :math:`(r, s) \mapsto c + r(a\cos 2\pi s\,u + b\sin
2\pi s\,v)` of Jacobian :math:`2\pi a b r`,

.. math:: \zeta = \int_D F\,dA = \int_0^1\!\!\int_0^1 F\,2\pi a b\,r\,dr\,ds,

Gauss–Legendre in r, trapezoid in s. By Stokes' theorem both give the same number; they are
computed from different quantities (g on the boundary, F inside), so their agreement checks
the model's curvature.

Gradient. Moving the boundary changes the enclosed integral by the flux of F through the
moving boundary: for a family θ(t; p) of closed loops,

.. math:: \frac{\partial\zeta}{\partial p} = \int_0^1 F(\theta(t))\,
          \Big(\frac{\partial\theta}{\partial p}\times\frac{\partial\theta}{\partial t}\Big)\,dt,

with × the planar cross product. One pass of F over the boundary nodes gives the exact
gradient with respect to (a, φ) at constant area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arm import FreeFloatingArm
from .loop import EllipticalLoop

LINE_NODES = 64  #: trapezoid nodes of the line integral (machine precision on the note's loops)
SURFACE_NODES = (24, 96)  #: (Gauss–Legendre radial, trapezoid angular) nodes of the surface integral


def plane_connection(arm: FreeFloatingArm, loop: EllipticalLoop, theta: np.ndarray) -> np.ndarray:
    """(g_p, g_q) at joint angles (..., n): the connection restricted to the loop plane."""
    g = arm.connection(theta)
    return g[..., list(loop.plane)]


def plane_curvature(arm: FreeFloatingArm, loop: EllipticalLoop, theta: np.ndarray) -> np.ndarray:
    """F_pq = ∂g_q/∂θ_p − ∂g_p/∂θ_q at joint angles (...); F of Eq. (6) for n = 2."""
    p, q = loop.plane
    return arm.curvature_matrix(theta)[..., p, q]


def zeta_line(arm: FreeFloatingArm, loop: EllipticalLoop, nodes: int = LINE_NODES) -> float:
    """ζ by the trapezoid rule on the line integral of g, rad."""
    t = np.arange(nodes) / nodes
    g = plane_connection(arm, loop, loop.points(t))
    return float(np.mean(np.sum(g * loop.plane_tangent(t), axis=-1)))


def surface_nodes(loop: EllipticalLoop, nodes: tuple[int, int] = SURFACE_NODES):
    """Interior quadrature points (R, S, n) and weights (R, S) whose sum is the area πab."""
    radial, angular = nodes
    x, w = np.polynomial.legendre.leggauss(radial)
    r, wr = 0.5 * (x + 1.0), 0.5 * w
    s = np.arange(angular) / angular
    weights = (2.0 * np.pi * loop.a * loop.b) * (wr * r)[:, None] * np.full(angular, 1.0 / angular)
    points = loop.interior_points(r[:, None], s[None, :])
    return points, weights


def zeta_surface(arm: FreeFloatingArm, loop: EllipticalLoop, nodes: tuple[int, int] = SURFACE_NODES) -> float:
    """ζ by the surface integral of F over the enclosed region, rad."""
    points, weights = surface_nodes(loop, nodes)
    return float(np.sum(weights * plane_curvature(arm, loop, points)))


@dataclass(frozen=True)
class ZetaGradient:
    """ζ and its exact partial derivatives at constant area, from one pass over the boundary."""

    zeta: float  #: rad
    d_a: float  #: ∂ζ/∂a with b = area/(π a), rad/rad
    d_phi: float  #: ∂ζ/∂φ, rad/rad


def zeta_gradient(arm: FreeFloatingArm, loop: EllipticalLoop, nodes: int = LINE_NODES) -> ZetaGradient:
    """ζ (line integral) and ∂ζ/∂a, ∂ζ/∂φ by the boundary-flux formula of the module doc."""
    t = np.arange(nodes) / nodes
    theta = loop.points(t)
    tangent = loop.plane_tangent(t)
    g = plane_connection(arm, loop, theta)
    f = plane_curvature(arm, loop, theta)
    d_a, d_phi = loop.parameter_derivatives(t)

    def flux(d):
        return float(np.mean(f * (d[:, 0] * tangent[:, 1] - d[:, 1] * tangent[:, 0])))

    return ZetaGradient(float(np.mean(np.sum(g * tangent, axis=-1))), flux(d_a), flux(d_phi))
