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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.planar import PlanarArm
from ..plane_tables import PlaneTables
from .family import SURFACE_NODES, LoopFamily, PlaneLoop, interior_points_of

LINE_NODES = 64  #: trapezoid nodes of the line integral (machine precision on the note's loops)
#: the line integral's sum and its every-other-node half agree this well [rad], or the nodes double
LINE_AGREEMENT = 1e-13
MAX_LINE_NODES = 8192  #: where the doubling stops (a loop of tens of radians, or many harmonics)


def line_nodes(family: LoopFamily) -> int:
    """Trapezoid nodes for ζ and its gradient on a family's loops: :data:`LINE_NODES`, or four per
    harmonic for a family of more than 16 (``harmonics``): the gradient's integrands, g times a
    harmonic's derivative, then stay clear of aliasing."""
    return max(LINE_NODES, 4 * int(getattr(family, "harmonics", 0)))


def plane_connection(arm: PlanarArm, loop: PlaneLoop, theta: np.ndarray) -> np.ndarray:
    """(g_p, g_q) at joint angles (..., n): the connection restricted to the loop plane."""
    return arm.connection(theta)[..., list(loop.plane)]


def plane_curvature(arm: PlanarArm, loop: PlaneLoop, theta: np.ndarray) -> np.ndarray:
    """F_pq = ∂g_q/∂θ_p − ∂g_p/∂θ_q at joint angles (...) [1/rad]; F of Eq. (6) for n = 2."""
    p, q = loop.plane
    return arm.curvature_matrix(theta)[..., p, q]


def zeta_line(arm: PlanarArm, loop: PlaneLoop, nodes: int = LINE_NODES, *, adapt: bool = False) -> float:
    """ζ = ∮ g·dθ by the trapezoid rule on ``nodes`` nodes t_k = k/N, rad.

    On a smooth closed loop the rule converges geometrically, at a rate set by how far the
    integrand extends into the complex t-plane: ``LINE_NODES`` reach rounding on the note's loops,
    not on a loop that sweeps tens of radians or carries many harmonics. A search keeps its nodes
    fixed (its Newton steps need ζ and ∇ζ from one rule); with ``adapt`` (the traced set's
    residual, whose gradient only gives a direction) the sum is
    compared with its own half (every other node, the rule on N/2): where they differ by more than
    :data:`LINE_AGREEMENT` the nodes double (up to :data:`MAX_LINE_NODES`), so the value returned is
    the N-node sum whenever N nodes already converged. A doubling evaluates g only at the N new
    nodes, between the old ones."""

    def terms_at(t: np.ndarray) -> np.ndarray:
        return np.sum(plane_connection(arm, loop, loop.points(t)) * loop.plane_tangent(t), axis=-1)

    terms = terms_at(np.arange(nodes) / nodes)
    while True:
        full = float(np.mean(terms))
        if (
            not adapt
            or nodes % 2
            or nodes >= MAX_LINE_NODES
            or abs(full - float(np.mean(terms[::2]))) <= LINE_AGREEMENT
        ):
            return full
        both = np.empty(2 * nodes)
        both[0::2], both[1::2] = terms, terms_at(np.arange(1, 2 * nodes, 2) / (2 * nodes))
        terms, nodes = both, 2 * nodes


def line_sum(g: np.ndarray, tangent: np.ndarray) -> float:
    """The trapezoid rule's ζ = (1/N) Σ_k g(θ(t_k))·θ′(t_k) from the plane connection (N, 2) and the
    tangents (N, 2) at the nodes, rad."""
    return float(np.mean(np.sum(g * tangent, axis=-1)))


def zeta_surface(arm: PlanarArm, loop: PlaneLoop, nodes: tuple[int, int] = SURFACE_NODES) -> float:
    """ζ by the surface integral of F over the enclosed region, rad."""
    return zeta_surfaces(arm, [loop], nodes)[0]


def zeta_surfaces(arm: PlanarArm, loops: Sequence[PlaneLoop], nodes: tuple[int, int] = SURFACE_NODES) -> list[float]:
    """:func:`zeta_surface` of loops in one plane, F at every loop's quadrature points from one model call."""
    if not loops:
        return []
    rules = [loop.surface_quadrature(nodes) for loop in loops]
    p, q = loops[0].plane
    f = arm.curvature_matrix(np.concatenate([points.reshape(-1, points.shape[-1]) for points, _ in rules]))
    out, at = [], 0
    for points, weights in rules:
        size = int(np.prod(points.shape[:-1]))
        out.append(float(np.sum(weights * f[at : at + size, p, q].reshape(points.shape[:-1]))))
        at += size
    return out


def encloses_curvature_zero(
    arm: PlanarArm, loops: Sequence[PlaneLoop], tables: PlaneTables | None = None
) -> list[bool]:
    """Whether F takes both signs (or vanishes) at each loop's interior points (its lattice and
    boundary, :func:`~pipeline.loops.family.interior_points_of`), loops in one plane: from the plane's
    curvature table (``tables``, :mod:`pipeline.plane_tables`) where it is beyond its bound on
    both sides (yes) or on one side at every point (no), else from the model at every point (one
    call for all those loops)."""
    interior = interior_points_of(loops)
    p, q = loops[0].plane
    found: list[bool | None] = [None] * len(loops)
    if tables is not None:
        f = tables.curvature(np.concatenate(interior)[:, [p, q]])
        bound = tables.curvature.bound
        for k, fk in enumerate(np.split(f, np.cumsum([len(i) for i in interior])[:-1])):
            low, high = fk.min(), fk.max()
            if low < -bound and high > bound:
                found[k] = True
            elif low > bound or high < -bound:  # F surely of one sign at every point
                found[k] = False
    rest = [k for k, v in enumerate(found) if v is None]
    if rest:
        points = [interior[k] for k in rest]
        f = arm.curvature_matrix(np.concatenate(points))[:, p, q]
        for k, fk in zip(rest, np.split(f, np.cumsum([len(i) for i in points])[:-1])):
            found[k] = bool(np.min(fk) <= 0.0 <= np.max(fk))
    return [bool(v) for v in found]


@dataclass(frozen=True)
class ZetaGradient:
    """ζ [rad] and ∂ζ/∂p [rad per unit of each parameter] from one pass over the boundary."""

    zeta: float
    gradient: np.ndarray  #: (k,)


def zeta_gradient(arm: PlanarArm, family: LoopFamily, p: np.ndarray, nodes: int = LINE_NODES) -> ZetaGradient:
    """ζ (line integral) and every ∂ζ/∂p_i by the boundary-flux formula of the module doc."""
    loop = family.loop(p)
    t = np.arange(nodes) / nodes
    theta = loop.points(t)
    return boundary_flux(
        family, p, t, loop.plane_tangent(t), g=plane_connection(arm, loop, theta), f=plane_curvature(arm, loop, theta)
    )


def boundary_flux(
    family: LoopFamily, p: np.ndarray, t: np.ndarray, tangent: np.ndarray, *, g: np.ndarray, f: np.ndarray
) -> ZetaGradient:
    """ζ and ∂ζ/∂p of ``family.loop(p)`` from its nodes t (N,), tangents (N, 2), plane connection
    (N, 2) and curvature F_pq (N,) there (the model's part, evaluated by the caller)."""
    d = family.parameter_derivatives(p, t)  # (k, N, 2)
    flux = np.mean(f * (d[..., 0] * tangent[:, 1] - d[..., 1] * tangent[:, 0]), axis=-1)
    return ZetaGradient(line_sum(g, tangent), flux)
