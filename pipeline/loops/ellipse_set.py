r"""The whole ζ = target set of the constant-area ellipse family, traced branch by branch.

At a fixed area the ellipses through the start form a cylinder of coordinates
x = (u, φ) = (ln a, φ) with b = ab₀/a, φ periodic (φ and φ + π are different ellipses: the
start is at the other end of the a-axis). The loops that turn the base by ``target`` per cycle
form curves ζ(x) = target on it (holonomic loops for target 0). Within the aspect bounds
b/a ∈ [r₀, r₁], i.e. u ∈ [½ ln(ab₀/r₁), ½ ln(ab₀/r₀)]:

1. **scan**: ζ on a coarse grid of x (one batched model call); every sign change of ζ − target
   between neighbouring grid points brackets a point of the set, refined by Brent's method
   (``scipy.optimize.brentq``) along the grid line. Seeds also come from the search's own root.
2. **continuation**: from each seed not already on a traced branch, pseudo-arclength steps along
   the tangent t ⟂ ∇ζ (predictor x + h t), then Newton projection back onto the set along ∇ζ
   (corrector x ← x − (ζ − target) ∇ζ / |∇ζ|²) to |ζ − target| ≤ tolerance, with the exact gradient
   of :mod:`pipeline.loops.zeta`; the step h adapts (halved where the corrector fails or the
   tangent turns by more than :data:`MAX_TURN`). A branch ends where it closes on itself, or *on*
   the aspect bounds: its last point is the set's crossing of the bound (Newton in φ on the bound's
   line), so the loops at the bounds are among the traced ones. Where a branch passes out of the
   joint limits, the last loop inside them is added (bisection along the set).

With ``search.trace = "scan"`` step 2 is left out: the set is sampled at the scan's crossings only,
every edge refined at once by regula falsi in one batched model call per iteration. That is the
set to the scan's resolution (a safe stretch shorter than a grid cell can be missed) at about a
tenth of the cost: the mode for sweeps over many starts.

Every point carries its loop's clearance (:mod:`pipeline.model.clearance`), whether it lies
inside the joint limits, and whether it encloses F = 0 (for target 0 it must: ζ = ∫_D F dA = 0
over a region of non-zero area makes F take both signs or vanish in D).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..model.clearance import path_margins
from ..model.planar import PlanarArm
from ..model.singular_set import loop_clearances
from ..plane_tables import PlaneTables
from ..plane_tables.spectrum import PlaneSpectrum
from ..settings import SearchSettings
from .ellipse import CurvePoint, EllipseFamily, EllipseLoop, ZetaCurve
from .family import BOUNDARY_SAMPLES, TWO_PI, PlaneLoop, points_of
from .turn import NetTurn, net_zeta, net_zeta_gradient
from .zeta import LINE_NODES, encloses_curvature_zero

SCAN = (16, 48)  #: grid of the scan: (ln a rows, φ columns)
SCAN_NODES = 16  #: trapezoid nodes of the scan's ζ: its sign is all the scan needs (16 nodes: ~1e-10 rad)
STEP = (0.002, 0.02, 0.08)  #: continuation step in x: smallest, first, largest
GRADIENT_NODES = 32  #: boundary nodes of the corrector's gradient (its residual keeps LINE_NODES)
MAX_TURN = 0.3  #: rad, the largest turn of the tangent per step
MAX_POINTS = 400  #: per branch
CORRECTOR_STEPS = 8
CLEARANCE_SAMPLES = 64  #: loop samples for the clearance of each traced point
LIMIT_BISECTIONS = 12  #: halvings along the set to the joint limits' edge
LIMIT_SAMPLES = 1024  #: loop samples of that edge's limit test (a loop's extreme between them: ~5e-6 a)
REFINE_ITERATIONS = 40  #: regula falsi steps of the batched refinement (it converges superlinearly)
REFINE_NODES = 32  #: trapezoid nodes of the batched refinement (32 reach rounding on the note's arm: ~1e-16 rad)


def ellipse_nodes(
    start: np.ndarray, plane: tuple[int, int], product: Any, xs: np.ndarray, *, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (M, N, n) and plane tangents (M, N, 2) of the ellipses at chart points xs (M, 2)
    through the starts (n,) or (M, n) with a·b = ``product`` (a number or (M,)), at angles w = 2πt
    (N,): θ(t) = s + a (cos w − 1) u + b sin w v with u = (cos φ, sin φ), v = u⊥ (Eq. 8 through the
    start s), a = e^x₀, b = ab₀/a, φ = x₁."""
    p, q = plane
    start = np.asarray(start, float)
    sx, sy = (start[p], start[q]) if start.ndim == 1 else (start[:, p, None], start[:, q, None])
    a = np.exp(xs[:, 0])[:, None]  # (M, 1); the products below are (M, N), a component at a time
    b = (product if np.ndim(product) == 0 else np.asarray(product)[:, None]) / a
    ux, uy = np.cos(xs[:, 1])[:, None], np.sin(xs[:, 1])[:, None]  # u; v = (−u_y, u_x)
    c, s = np.cos(w)[None, :], np.sin(w)[None, :]
    ac, bs = a * (c - 1.0), b * s
    a_s, bc = -a * s, b * c
    tangent = np.stack([TWO_PI * (a_s * ux + bc * -uy), TWO_PI * (a_s * uy + bc * ux)], -1)
    lead = ac.shape
    theta = np.broadcast_to(start if start.ndim == 1 else start[:, None, :], lead + (start.shape[-1],)).copy()
    theta[..., p], theta[..., q] = sx + ac * ux + bs * -uy, sy + ac * uy + bs * ux
    return theta, tangent


def ellipse_zeta(
    arm: PlanarArm, start: np.ndarray, plane: tuple[int, int], product: Any, *, xs: np.ndarray, nodes: int
) -> np.ndarray:
    """ζ (M,) [rad] of the ellipses at chart points xs (M, 2) (:func:`ellipse_nodes`'s starts and
    products) by the trapezoid rule on ``nodes`` nodes, one batched model call: the numbers of
    :func:`~pipeline.loops.zeta.zeta_line` for each loop."""
    theta, tangent = ellipse_nodes(start, plane, product, xs, w=TWO_PI * np.arange(nodes) / nodes)
    g = arm.connection(theta)[..., list(plane)]
    return np.mean(np.sum(g * tangent, axis=-1), axis=-1)


def scan_brackets(u: np.ndarray, phi: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ends (K, 2), (K, 2) of the scan grid's edges across which r = ζ − target (len u, len phi)
    changes sign: along the rows (φ, periodic: the last edge ends at φ₀ + 2π) row by row, then along
    the columns (ln a) column by column."""
    x0, x1, _ = scan_brackets_many(u, phi, r[None])
    return x0, x1


def scan_brackets_many(u: np.ndarray, phi: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`scan_brackets` of many scans of one grid, r (S, len u, len phi), in one pass: the edges'
    ends (K, 2), (K, 2) and the scan each is of (K,), scan by scan in the order of :func:`scan_brackets`."""
    nxt = np.roll(r, -1, axis=2)
    s, i, j = np.nonzero(r * nxt < 0)
    end_phi = np.where(j + 1 < len(phi), phi[(j + 1) % len(phi)], phi[0] + 2 * math.pi)
    sc, jc, ic = np.nonzero((r[:, :-1] * r[:, 1:] < 0).transpose(0, 2, 1))
    x0 = np.concatenate([np.stack([u[i], phi[j]], -1), np.stack([u[ic], phi[jc]], -1)]).reshape(-1, 2)
    x1 = np.concatenate([np.stack([u[i], end_phi], -1), np.stack([u[ic + 1], phi[jc]], -1)]).reshape(-1, 2)
    owner = np.concatenate([s, sc])
    order = np.argsort(owner, kind="stable")  # each scan's row edges, then its column edges
    return x0[order], x1[order], owner[order]


def _at_ends(
    residuals: Callable[[np.ndarray, np.ndarray], np.ndarray], x0: np.ndarray, x1: np.ndarray, owner: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """The residuals at both ends of every edge, each distinct end (of one scan: ``owner``, bit for bit
    the same point) evaluated once: neighbouring edges of a scan grid share their ends."""
    ends = np.concatenate([x0, x1])
    edge = np.concatenate([np.arange(len(x0))] * 2)
    scan = np.zeros(len(ends), np.int64) if owner is None else np.concatenate([owner, owner]).astype(np.int64)
    _, first, again = np.unique(
        np.column_stack([scan, ends.view(np.int64)]), axis=0, return_index=True, return_inverse=True
    )
    values = residuals(edge[first], ends[first])[again.ravel()]
    return values[: len(x0)], values[len(x0) :]


def refine_crossings(
    residuals: Callable[[np.ndarray, np.ndarray], np.ndarray],
    x0: np.ndarray,
    x1: np.ndarray,
    tol: float,
    *,
    owner: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The points (K, 2) and residuals (K,) of the set on grid edges x₀–x₁ (K, 2): regula falsi on
    every edge at once, ``residuals(rows, xs)`` evaluating ζ − target at points xs of the edges
    ``rows`` in one batched model call per iteration (the ends, shared by neighbouring edges, once
    each; ``owner``: the scan of each edge, if there are several). An edge whose ends do not bracket a
    root at the full node count, or that does not converge, has a NaN point.

    The step is the secant s = h − f_h (h − l) / (f_h − f_l) of the bracket [l, h]; where the new point
    keeps the side of h, the end l that stays has its value scaled by m = 1 − f_s / f_h (0.5 where
    m ≤ 0), the Anderson–Björck variant (Illinois halves it): on the scan's edges it reaches
    |ζ − target| ≤ ``tol`` a step sooner, 18 % fewer evaluations."""
    dx = x1 - x0
    lo, hi = np.zeros(len(x0)), np.ones(len(x0))
    f_lo, f_hi = _at_ends(residuals, x0, x0 + dx, owner)
    live = f_lo * f_hi < 0
    s, f_s = np.full(len(x0), np.nan), np.full(len(x0), np.inf)
    for _ in range(REFINE_ITERATIONS):
        idx = np.flatnonzero(live)
        if not idx.size:
            break
        new = hi[idx] - f_hi[idx] * (hi[idx] - lo[idx]) / (f_hi[idx] - f_lo[idx])
        f_new = residuals(idx, x0[idx] + new[:, None] * dx[idx])
        s[idx], f_s[idx] = new, f_new
        crossed = f_new * f_hi[idx] < 0
        m = 1.0 - f_new / f_hi[idx]  # f_hi ≠ 0 on a live edge
        lo[idx] = np.where(crossed, hi[idx], lo[idx])
        f_lo[idx] = np.where(crossed, f_hi[idx], np.where(m > 0, m, 0.5) * f_lo[idx])
        hi[idx], f_hi[idx] = new, f_new
        live[idx] = np.abs(f_new) > tol
    found = np.abs(f_s) <= tol
    x = x0 + s[:, None] * dx
    x[:, 1] = np.where(found, [wrap(v) if math.isfinite(v) else v for v in x[:, 1]], np.nan)
    x[~found] = np.nan
    return x, f_s


def wrap(phi: float) -> float:
    """φ in (−π, π]."""
    return math.pi - (math.pi - phi) % (2 * math.pi)


def chart_distance(x: np.ndarray, y: np.ndarray) -> float:
    """Distance in (ln a, φ) with φ periodic."""
    return math.hypot(x[0] - y[0], wrap(x[1] - y[1]))


class ZetaSet:
    """The set ζ = target of one constant-area ellipse family, as a scan, a corrector and points."""

    def __init__(self, arm: PlanarArm, initial: EllipseLoop, settings: SearchSettings, turn: NetTurn | None = None):
        self.arm, self.settings, self.turn = arm, settings, turn
        self.family = EllipseFamily(initial.start, initial.plane)
        self.start = initial.start_in_plane
        self.product = initial.a * initial.b
        self.chart = self.family.chart(initial.params, "log")
        lo, hi = settings.aspect
        self.u_range = (0.5 * math.log(self.product / hi), 0.5 * math.log(self.product / lo))
        self.target, self.tol = settings.target_zeta, settings.tolerance
        self.njev = 0  #: gradient evaluations

    def loop(self, x: np.ndarray) -> EllipseLoop:
        return self.family.loop(self.chart.params(x))

    def residual(self, x: np.ndarray) -> float:
        """ζ − target at chart point x, the line integral's nodes doubled until converged (a loop of
        the set may sweep tens of radians at a wide ``search.aspect``)."""
        return net_zeta(self.arm, self.loop(x), self.turn, adapt=True) - self.target

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """∇_x ζ (exact formula, :data:`GRADIENT_NODES` nodes: only the Newton direction needs it)."""
        self.njev += 1
        _, gradient = net_zeta_gradient(self.arm, self.family, self.chart.params(x), self.turn, nodes=GRADIENT_NODES)
        return gradient @ self.chart.jacobian(x)

    def correct(self, x: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, int] | None:
        """Newton projection onto ζ = target along ∇ζ: (x, ζ − target, ∇ζ, steps), or None if it
        does not converge. The gradient returned is the last step's (for the tangent)."""
        g = None
        for k in range(CORRECTOR_STEPS):
            r = self.residual(x)
            if abs(r) <= self.tol and g is not None:
                return x, r, g, k
            g = self.gradient(x)
            if abs(r) > self.tol:
                x = x - r * g / float(g @ g)
            if not self.inside(x, slack=0.5):
                return None
        return None

    def polish(self, x: np.ndarray, steps: int = 4) -> np.ndarray:
        """More Newton steps along ∇ζ, while they shrink |ζ − target| (to rounding for a selected loop)."""
        r = self.residual(x)
        for _ in range(steps):
            g = self.gradient(x)
            new = x - r * g / float(g @ g)
            new_r = self.residual(new)
            if not abs(new_r) < abs(r):
                break
            x, r = new, new_r
        return x

    def inside(self, x: np.ndarray, slack: float = 0.0) -> bool:
        return self.u_range[0] - slack <= x[0] <= self.u_range[1] + slack

    def residuals(self, xs: np.ndarray, nodes: int = LINE_NODES) -> np.ndarray:
        """ζ − target at chart points xs (M, 2) by the trapezoid rule, one batched model call.

        θ(t) = s + a (cos 2πt − 1) u + b sin 2πt v with u = (cos φ, sin φ), v = u⊥ (Eq. 8 through
        the start s), a = e^x₀, b = ab₀/a, φ = x₁: the numbers of :func:`zeta_line` for each loop.
        """
        zeta = ellipse_zeta(
            self.arm, np.asarray(self.family.start), self.family.plane, self.product, xs=xs, nodes=nodes
        )
        if self.turn is not None:  # the dynamic part, at the timing law's nodes of each loop
            zeta = zeta + self.turn.dynamic_of(self._loops_at(xs, TWO_PI * self.turn.nodes_sigma)[0])
        return zeta - self.target

    def _loops_at(self, xs: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (M, N, n) and plane tangents (M, N, 2) of the loops at chart points xs (M, 2)."""
        return ellipse_nodes(np.asarray(self.family.start), self.family.plane, self.product, xs, w=w)

    def scan_grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scan's ln a (U,) and φ (P,) and its chart points (U·P, 2), row by row."""
        u = np.linspace(*self.u_range, SCAN[0])
        phi = -math.pi + 2 * math.pi * np.arange(SCAN[1]) / SCAN[1]
        return u, phi, np.stack(np.meshgrid(u, phi, indexing="ij"), -1).reshape(-1, 2)

    def scan(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u, phi, grid = self.scan_grid()
        zeta = self.residuals(grid, SCAN_NODES).reshape(len(u), len(phi)) + self.target
        return u, phi, zeta

    def brackets(self, u: np.ndarray, phi: np.ndarray, zeta: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Grid edges (x₀, x₁) across which ζ − target changes sign, along rows (φ) and columns (ln a)."""
        x0, x1 = scan_brackets(u, phi, zeta - self.target)
        return list(zip(x0, x1))

    def refine_all(self, brackets: Sequence[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, float]]:
        """The points (x, ζ − target) of the set on many grid edges at once (:func:`refine_crossings`)."""
        if not brackets:
            return []
        x, r = refine_crossings(
            lambda _, xs: self.residuals(xs, REFINE_NODES),
            np.array([e[0] for e in brackets]),
            np.array([e[1] for e in brackets]),
            self.tol,
        )
        return [(x[k], float(r[k])) for k in np.flatnonzero(np.isfinite(x[:, 0]))]

    def refine(self, x0: np.ndarray, x1: np.ndarray) -> np.ndarray | None:
        """The point of the set on the grid edge x₀–x₁ (Brent's method); None where the scan's coarse
        quadrature saw a sign change that the full one does not (very eccentric loops at a wide
        ``search.aspect``): no crossing to refine there."""
        ends = self.residual(x0), self.residual(x1)
        if not (np.isfinite(ends).all() and ends[0] * ends[1] <= 0):
            return None
        s = brentq(lambda s: self.residual(x0 + s * (x1 - x0)), 0.0, 1.0, xtol=1e-13)
        x = x0 + s * (x1 - x0)
        return np.array([x[0], wrap(x[1])])

    def follow(self, start: tuple[np.ndarray, float, np.ndarray, int], sign: float) -> list[tuple[np.ndarray, float]]:
        """Points (x, ζ − target) from a corrected seed in one direction along the set (the seed excluded)."""
        x, _, g, _ = start
        seed = x
        tangent = sign * np.array([-g[1], g[0]]) / float(np.linalg.norm(g))
        h = STEP[1]
        out: list[tuple[np.ndarray, float]] = []
        while len(out) < MAX_POINTS:
            guess = x + h * tangent
            corrected = self.correct(guess) if self.inside(guess, slack=STEP[2]) else None
            if corrected is not None:
                new, r, g, steps = corrected
                new_tangent = np.array([-g[1], g[0]]) / float(np.linalg.norm(g))
                new_tangent *= np.sign(new_tangent @ tangent) or 1.0
                if float(new_tangent @ tangent) >= math.cos(MAX_TURN):
                    if not self.inside(new):  # the branch leaves the aspect box: it ends on the edge
                        edge = self.to_edge(x, new)
                        if edge is not None:
                            out.append(edge)
                        break
                    out.append((new, r))
                    x, tangent = new, new_tangent
                    if chart_distance(x, seed) < 0.5 * h and len(out) > 3:
                        break  # the branch closed on itself
                    h = min(1.5 * h, STEP[2]) if steps <= 2 else h
                    continue
            h *= 0.5
            if h < STEP[0]:
                break
        return out

    def to_edge(self, inside: np.ndarray, outside: np.ndarray) -> tuple[np.ndarray, float] | None:
        """The point (x, ζ − target) of the set on the edge of the aspect box that the branch crosses
        between ``inside`` and ``outside``: Newton in φ on the edge line u = const, from the chord's
        crossing; None if it does not converge."""
        u = self.u_range[1] if outside[0] > self.u_range[1] else self.u_range[0]
        s = (u - inside[0]) / (outside[0] - inside[0])
        x = np.array([u, inside[1] + s * (outside[1] - inside[1])])
        for _ in range(CORRECTOR_STEPS):
            r = self.residual(x)
            if abs(r) <= self.tol:
                return np.array([u, wrap(x[1])]), r
            g = self.gradient(x)
            if g[1] == 0:
                return None
            x = np.array([u, x[1] - r / g[1]])
        return None

    def limit_edges(self, xs: list[tuple[np.ndarray, float]]) -> list[tuple[np.ndarray, float]]:
        """``xs`` (one branch, in order) with, between each neighbour pair of which one keeps inside the
        joint limits and the other does not, the last point of the set inside them (bisection along
        the set, :data:`LIMIT_BISECTIONS` halvings): so a branch's part inside the limits ends on the limit."""
        lo, hi = self.arm.joint_limits[:, 0], self.arm.joint_limits[:, 1]
        if not (np.isfinite(lo).any() or np.isfinite(hi).any()) or len(xs) < 2:
            return xs
        t = np.arange(LIMIT_SAMPLES) / LIMIT_SAMPLES

        def inside_limits(x: np.ndarray) -> bool:
            return self.arm.within_limits(self.loop(x).points(t))

        flags = [inside_limits(x) for x, _ in xs]
        out = [xs[0]]
        for (x0, _), (x1, _), f0, f1 in zip(xs[:-1], xs[1:], flags[:-1], flags[1:]):
            if f0 != f1:
                good, bad = (x0, x1.copy()) if f0 else (x1, x0.copy())
                bad[1] = good[1] + math.remainder(bad[1] - good[1], 2 * math.pi)
                last = None
                for _ in range(LIMIT_BISECTIONS):
                    mid = self.correct(0.5 * (good + bad))
                    if mid is None:
                        break
                    if inside_limits(mid[0]):
                        good, last = mid[0], (np.array([mid[0][0], wrap(mid[0][1])]), mid[1])
                    else:
                        bad = mid[0]
                if last is not None:
                    out.append(last)
            out.append((x1, _))
        return out

    def points(self, xs: Sequence[tuple[np.ndarray, float]], branches: Sequence[int]) -> list[CurvePoint]:
        """Curve points of chart points (x, ζ − target) on the given branches: every loop's clearance
        from one batched model call, its joint limits, and (for a target ≠ 0) whether it encloses F = 0."""
        return curve_points([(self, xs, branches)])[0]


def curve_points(
    sets: Sequence[tuple[ZetaSet, Sequence[tuple[np.ndarray, float]], Sequence[int]]],
    tables: PlaneTables | None = None,
) -> list[list[CurvePoint]]:
    """:meth:`ZetaSet.points` of several sets of one arm and plane, the clearances of all their loops
    from one batched model call (``tables``: the plane's, if the sets share one: its margin table and
    gradient bound leave the model only the samples that decide them,
    :func:`~pipeline.model.clearance.path_margins`)."""
    loops = [[zset.loop(x) for x, _ in xs] for zset, xs, _ in sets]
    every = [loop for group in loops for loop in group]
    if not every:
        return [[] for _ in sets]
    zset0 = sets[0][0]
    t = np.arange(CLEARANCE_SAMPLES) / CLEARANCE_SAMPLES
    theta = points_of(every, t)  # (M, S, n)
    crosses = path_margins(zset0.arm, theta, zset0.family.plane, None if tables is None else tables.margin).crosses
    clearance = loop_clearances(zset0.arm, every, crosses)
    limits = zset0.arm.paths_within_limits(theta)
    # ζ = ∫ F dA = 0 over a non-zero area: F takes both signs or vanishes; any other target is tested
    tested = [
        loop for (zset, _, _), group in zip(sets, loops) if zset.target != 0 or zset.turn is not None for loop in group
    ]
    found = iter(encloses_curvature_zero(zset0.arm, tested, tables) if tested else [])
    out, k = [], 0
    for (zset, xs, branches), group in zip(sets, loops):
        points = []
        for loop, (_, residual), branch in zip(group, xs, branches):
            encloses = True if zset.target == 0 and zset.turn is None else next(found)
            point = CurvePoint(
                loop.a,
                loop.b,
                wrap(loop.phi),
                residual + zset.target,
                float(clearance[k]),
                encloses,
                bool(limits[k]),
                branch,
            )
            points.append(point)
            k += 1
        out.append(points)
    return out


class _Block:
    """ζ − target of ellipses of many sets (one plane, one arm), each row of its own set's start."""

    def __init__(self, arm: PlanarArm, sets: Sequence[ZetaSet]):
        self.arm, self.sets = arm, sets
        self.starts = np.array([zset.family.start for zset in sets])
        self.products = np.array([zset.product for zset in sets])
        self.plane, self.target = sets[0].family.plane, sets[0].target

    def residuals(self, owner: np.ndarray, xs: np.ndarray, nodes: int) -> np.ndarray:
        """:meth:`ZetaSet.residuals` of chart points xs (M, 2) of the sets ``owner`` (M,): the same numbers."""
        return (
            ellipse_zeta(self.arm, self.starts[owner], self.plane, self.products[owner], xs=xs, nodes=nodes)
            - self.target
        )

    def scans(self, spectrum: PlaneSpectrum | None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`ZetaSet.scan` of every set (sets of one area: one grid). With the plane's spectrum, ζ of
        every scan loop through every start comes from the connection's trigonometric polynomial (ζ^K,
        :class:`~pipeline.plane_tables.spectrum.LoopSpectrum`: two matrix products for the block), and
        from the model wherever ζ^K cannot tell the sign of ζ − target (|ζ^K − target| within the
        loop's bound) or where the loop may be its scan's lowest or highest. The signs, the extremes and
        the values there are the model's (one call for the block); elsewhere the values are within the
        bound."""
        first = self.sets[0]
        if spectrum is None or len({zset.u_range for zset in self.sets}) != 1:
            return [zset.scan() for zset in self.sets]
        u, phi, grid = first.scan_grid()
        w = TWO_PI * np.arange(SCAN_NODES) / SCAN_NODES
        theta, tangent = ellipse_nodes(np.zeros(first.arm.n), self.plane, first.product, grid, w=w)
        loops = spectrum.loops(theta[..., list(self.plane)], tangent)
        zeta = loops(self.starts[:, list(self.plane)])  # (starts, loops)
        band = loops.bound
        owner, row = np.nonzero(
            (np.abs(zeta - self.target) <= band)
            | (zeta - band <= np.min(zeta + band, axis=1, keepdims=True))
            | (zeta + band >= np.max(zeta - band, axis=1, keepdims=True))
        )
        zeta[owner, row] = self.residuals(owner, grid[row], SCAN_NODES) + self.target
        return [(u, phi, values.reshape(len(u), len(phi))) for values in zeta]


def trace_scan_block(
    arm: PlanarArm, initials: Sequence[EllipseLoop], settings: SearchSettings, tables: PlaneTables | None = None
) -> list[ZetaCurve]:
    """:func:`trace_zeta_curve` with ``trace = "scan"`` (no angular momentum) for many initial loops in
    one plane: each start's scan, then the crossings of all of them refined together (one model call
    per regula falsi iteration) and their clearances from one call. The same curves as one by one."""
    sets = [ZetaSet(arm, initial, settings) for initial in initials]
    block = _Block(arm, sets)
    scans = block.scans(None if tables is None else tables.spectrum)
    u, phi = scans[0][0], scans[0][1]
    if all(np.array_equal(s[0], u) and np.array_equal(s[1], phi) for s in scans):  # one grid: in one pass
        x0, x1, owner = scan_brackets_many(u, phi, np.array([s[2] for s in scans]) - settings.target_zeta)
    else:
        brackets = [scan_brackets(u, phi, zeta - zset.target) for zset, (u, phi, zeta) in zip(sets, scans)]
        owner = np.concatenate([np.full(len(b[0]), k) for k, b in enumerate(brackets)]).astype(int)
        x0, x1 = np.concatenate([b[0] for b in brackets]), np.concatenate([b[1] for b in brackets])
    x, r = (
        refine_crossings(
            lambda rows, xs: block.residuals(owner[rows], xs, REFINE_NODES), x0, x1, settings.tolerance, owner=owner
        )
        if len(owner)
        else (np.zeros((0, 2)), np.zeros(0))
    )
    crossings: list[list[tuple[np.ndarray, float]]] = [[] for _ in sets]
    for k in np.flatnonzero(np.isfinite(x[:, 0])):  # each set's refined crossings, in its edges' order
        crossings[owner[k]].append((x[k], float(r[k])))
    points = curve_points([(zset, xs, range(len(xs))) for zset, xs in zip(sets, crossings)], tables)
    target = settings.target_zeta
    curves = []
    for zset, (u, phi, zeta), group in zip(sets, scans, points):
        curve = ZetaCurve(
            target,
            zset.product,
            (settings.aspect[0], settings.aspect[1]),
            scan_u=u,
            scan_phi=phi,
            scan_zeta=zeta,
            start=zset.family.start,
            plane=zset.family.plane,
        )
        curve.branches = [[p] for p in group]
        curves.append(curve)
    return curves


def trace_zeta_curve(
    arm: PlanarArm,
    initial: EllipseLoop,
    settings: SearchSettings = SearchSettings(),
    seeds: Sequence[PlaneLoop] = (),
    *,
    turn: NetTurn | None = None,
) -> ZetaCurve:
    """Every branch of ζ = ``settings.target_zeta`` in the ellipse family of ``initial``'s area,
    within ``settings.aspect``; ``seeds`` (loops of the family, e.g. the search's root) are traced first.
    With angular momentum (``turn``) the set is that of the net turn per cycle, ζ + L0 ∫ dt/I."""
    tracer = ZetaSet(arm, initial, settings, turn)
    u, phi, zeta = tracer.scan()
    curve = ZetaCurve(
        settings.target_zeta,
        tracer.product,
        (settings.aspect[0], settings.aspect[1]),
        scan_u=u,
        scan_phi=phi,
        scan_zeta=zeta,
        start=tracer.family.start,
        plane=tracer.family.plane,
    )
    if settings.trace == "scan":
        crossings = tracer.refine_all(tracer.brackets(u, phi, zeta))
        curve.branches = [[p] for p in tracer.points(crossings, range(len(crossings)))]
        return curve
    cell = max(u[1] - u[0], phi[1] - phi[0])
    traced: list[np.ndarray] = []

    def covered(x: np.ndarray, radius: float) -> bool:
        return any(chart_distance(x, p) < radius for p in traced)

    candidates: list[Any] = [np.array([math.log(s.a), wrap(s.phi)]) for s in seeds if isinstance(s, EllipseLoop)]
    candidates += tracer.brackets(u, phi, zeta)
    for candidate in candidates:
        if isinstance(candidate, tuple):  # a scan bracket: skip it if a traced branch passes by
            if covered(0.5 * (candidate[0] + candidate[1]), cell):
                continue
            candidate = tracer.refine(*candidate)
        if candidate is None or not tracer.inside(candidate) or covered(candidate, STEP[2]):
            continue
        start = tracer.correct(candidate)
        if start is None:
            continue
        ahead, back = tracer.follow(start, 1.0), tracer.follow(start, -1.0)
        xs = tracer.limit_edges(back[::-1] + [(start[0], start[1])] + ahead)
        traced += [x for x, _ in xs]
        index = len(curve.branches)
        curve.branches.append(tracer.points(xs, [index] * len(xs)))
    curve.njev = tracer.njev
    return curve


EDGE_SLACK = 1e-6  #: the safe end keeps this much more than the margin, relative (so the polished loop keeps it)
BISECTIONS = 12  #: halvings of the chord between the nearest safe traced loop and its unsafe neighbour


def member(loop: PlaneLoop) -> EllipseLoop | None:
    """The Eq. (8) ellipse family's member with ``loop``'s start, plane and signed area (a circle), or
    None for a clockwise loop (Eq. 8's ellipses run counter-clockwise)."""
    if isinstance(loop, EllipseLoop):
        return loop
    if loop.area <= 0:
        return None
    radius = math.sqrt(loop.area / math.pi)
    return EllipseLoop(loop.start, loop.plane, radius, radius, 0.0)


def safe(p: CurvePoint, settings: SearchSettings) -> bool:
    """A traced loop that keeps the margin, inside the joint limits, around F = 0."""
    return p.within_limits and p.encloses_curvature_zero and p.clearance >= settings.min_clearance


def usable(p: CurvePoint) -> bool:
    """A traced loop the later stages can run: inside the limits, around F = 0, clear of the singular set."""
    return p.within_limits and p.encloses_curvature_zero and p.clearance > 0


def bisect_to_safe_edge(zset: ZetaSet, good: np.ndarray, bad: np.ndarray, settings: SearchSettings) -> np.ndarray:
    """The point (chart coordinates) of the set between a safe traced loop ``good`` and an unsafe neighbour
    ``bad`` where the clearance crosses the minimum (:data:`BISECTIONS` halvings)."""
    bad[1] = good[1] + math.remainder(bad[1] - good[1], 2 * math.pi)
    for _ in range(BISECTIONS):
        mid = zset.correct(0.5 * (good + bad))
        if mid is None:
            break
        loop = zset.loop(mid[0])
        theta = loop.points(np.arange(BOUNDARY_SAMPLES) / BOUNDARY_SAMPLES)  # as the selection measures
        crosses = path_margins(zset.arm, theta[None], loop.plane).crosses
        keeps = loop_clearances(zset.arm, [loop], crosses)[0] >= settings.min_clearance * (1 + EDGE_SLACK)
        ok = zset.arm.within_limits(theta) and keeps
        good, bad = (mid[0], bad) if ok else (good, mid[0])
    return good


class EllipseSet:
    """The ellipse family's traced set as a capability the generic stages ask for
    (:data:`pipeline.loops.TRACED_SETS`): its member for a loop, the trace, a block of traces, and the
    nearest and safest choices on it."""

    member = staticmethod(member)
    usable = staticmethod(usable)
    trace = staticmethod(trace_zeta_curve)
    trace_block = staticmethod(trace_scan_block)

    @staticmethod
    def choose(
        arm: PlanarArm, initial: EllipseLoop, curve: ZetaCurve, settings: SearchSettings, *, turn: NetTurn | None = None
    ) -> tuple[ZetaSet, np.ndarray, str, str]:
        """``settings.select``'s traced point, to polish onto the set: (the set, its chart point, the mode and
        the message). ``nearest``: the safe traced loop nearest the initial one in (ln a, φ), moved along its
        branch to the safe edge where an unsafe neighbour lies nearer; ``safest`` (or no safe loop): the
        clearest usable one. The curve has usable points (the caller checks)."""
        described = curve.described
        points = [p for p in curve.points if usable(p)]
        x0 = np.array([math.log(initial.a), initial.phi])
        good = [p for p in points if safe(p, settings)]
        zset = ZetaSet(arm, initial, settings, turn)
        if settings.select == "safest" or not good:
            best = max(points, key=lambda p: p.clearance)
            return zset, best.x, settings.select, f"the safest of {described}"
        nearest = min(good, key=lambda p: chart_distance(p.x, x0))
        branch = curve.branches[nearest.branch]
        k = branch.index(nearest)
        x = nearest.x
        for j in (k - 1, k + 1):  # an unsafe neighbour nearer the initial loop: the safe edge lies between
            if (
                0 <= j < len(branch)
                and not safe(branch[j], settings)
                and chart_distance(branch[j].x, x0) < chart_distance(nearest.x, x0)
            ):
                x = bisect_to_safe_edge(zset, nearest.x, branch[j].x, settings)
        message = f"the loop nearest the initial one with clearance ≥ {settings.min_clearance:g} rad, of {described}"
        return zset, x, "nearest", message
