r"""Loop search (Sec. III): drive ζ of the elliptical family to zero at constant area.

The unknowns are (a, φ); b follows a so that the area πab stays at its initial value
(a db + b da = 0, i.e. b = ab₀/a). A loop with ζ = 0 is a holonomic loop C_J.

Two methods:

``steepest-descent`` — the note's method. V = ζ², direction Eq. (10)
:math:`(d\phi, da) = -\zeta\,(\partial\zeta/\partial\phi, \partial\zeta/\partial a)`, partials
by central differences of ζ (step ``fd_step``, 4 extra ζ evaluations per iteration). The note
gives no step rule; this one takes :math:`p \leftarrow p + \eta\,(d\phi, da)` with a constant
gain :math:`\eta = \kappa / |\nabla\zeta(p_0)|^2` fixed at the start (κ = ``gain``, default
0.25), so that the first step removes the fraction κ of ζ at linear order and later steps
shrink with ζ; if |ζ| ever grows, η is halved. Convergence is linear.

``newton`` — the fast default. The same constraint and stopping rule; scipy's Newton root
finder (``scipy.optimize.root_scalar``) solves ζ(p₀ + s d) = 0 along the first steepest-descent
direction d, with the exact derivative dζ/ds = ∇ζ·d from the boundary-flux formula of
:mod:`pipeline.zeta`. Convergence is quadratic: a handful of ζ evaluations. If that line holds
no root (ζ keeps its sign along it and Newton circles its extremum), then after ``LINE_STEPS``
steps without convergence the search starts a new line from the best point met, along the
descent direction there.

Both stop at |ζ| ≤ ``tolerance`` (default 1e-10 rad). A search that cannot get there (too many
iterations, a collapsing ellipse, a dynamic singularity on the converged loop, a loop that
does not enclose F = 0) returns ``success = False`` with the reason; it never raises.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import root_scalar

from .arm import FreeFloatingArm
from .loop import EllipticalLoop
from .singularity import SINGULAR_THRESHOLD, crosses_singularity, singularity_measure
from .zeta import LINE_NODES, plane_curvature, surface_nodes, zeta_gradient, zeta_line

METHODS = ("newton", "steepest-descent")
METRICS = ("log", "radians")
CHECK_NODES = 256  #: boundary samples for the singularity check of a loop
INTERIOR_NODES = (8, 32)  #: interior samples for the sign check of F


@dataclass(frozen=True)
class LoopParams:
    a: float  #: rad
    b: float  #: rad
    phi: float  #: rad
    zeta: float  #: rad


@dataclass
class SearchIterates:
    """Every iterate of a search, for the recorders."""

    a: list[float] = field(default_factory=list)
    b: list[float] = field(default_factory=list)
    phi: list[float] = field(default_factory=list)
    zeta: list[float] = field(default_factory=list)
    evaluations: list[int] = field(default_factory=list)  #: ζ evaluations so far

    def add(self, loop: EllipticalLoop, zeta: float, evaluations: int) -> None:
        self.a.append(loop.a)
        self.b.append(loop.b)
        self.phi.append(loop.phi)
        self.zeta.append(zeta)
        self.evaluations.append(evaluations)


@dataclass
class LoopCheck:
    """The Proposition of Sec. II and the singularity condition of Sec. IV for one loop."""

    encloses_curvature_zero: bool  #: F takes both signs (or zero) inside the loop
    min_abs_det_jacobian: float  #: smallest |det J_G| (σ_min for n > 2) on the loop
    crosses_singularity: bool


@dataclass
class LoopSearchResult:
    """What a loop search returns (fields in the manner of scipy's OptimizeResult)."""

    method: str
    success: bool
    message: str
    initial: LoopParams
    converged: LoopParams  #: the last iterate (the holonomic loop when success)
    iterations: int
    zeta_evaluations: int  #: ζ values computed (a ``newton`` evaluation includes its gradient)
    gradient_evaluations: int  #: exact gradients from the boundary flux (``newton`` only)
    tolerance: float
    area: float  #: π a b, rad², kept constant
    initial_check: LoopCheck
    check: LoopCheck  #: of the converged loop
    iterates: SearchIterates
    initial_loop: EllipticalLoop
    loop: EllipticalLoop  #: the converged loop


def check_loop(arm: FreeFloatingArm, loop: EllipticalLoop) -> LoopCheck:
    """Does the loop enclose F = 0, and how close does it come to a dynamic singularity?"""
    points, _ = surface_nodes(loop, INTERIOR_NODES)
    f = plane_curvature(arm, loop, points)
    encloses = bool(np.min(f) <= 0.0 <= np.max(f))
    measure = singularity_measure(arm, loop.points(np.arange(CHECK_NODES) / CHECK_NODES))
    return LoopCheck(encloses, float(np.min(np.abs(measure))), crosses_singularity(measure))


class _Counter:
    """ζ of the constant-area family p = (a, φ) ↦ loop, counting evaluations."""

    def __init__(self, arm, initial: EllipticalLoop, nodes: int):
        self.arm, self.initial, self.nodes = arm, initial, nodes
        self.product = initial.a * initial.b
        self.count = 0
        self.gradients = 0

    def loop(self, a: float, phi: float) -> EllipticalLoop:
        return self.initial.with_params(a, self.product / a, phi)

    def zeta(self, a: float, phi: float) -> float:
        self.count += 1
        return zeta_line(self.arm, self.loop(a, phi), self.nodes)

    def gradient(self, a: float, phi: float):
        self.count += 1
        self.gradients += 1
        return zeta_gradient(self.arm, self.loop(a, phi), self.nodes)


def _collapsed(a: float, b: float) -> bool:
    return not (np.isfinite(a) and np.isfinite(b)) or min(a, b) < 1e-6


def _steepest_descent(z: _Counter, tolerance, max_iterations, gain, fd_step, metric, iterates):
    a, phi = z.initial.a, z.initial.phi
    zeta = z.zeta(a, phi)
    iterates.add(z.loop(a, phi), zeta, z.count)
    eta = None
    for iteration in range(max_iterations + 1):
        if abs(zeta) <= tolerance:
            return a, phi, zeta, iteration, True, f"|ζ| ≤ {tolerance:g} after {iteration} iterations"
        if iteration == max_iterations:
            break
        d_phi = (z.zeta(a, phi + fd_step) - z.zeta(a, phi - fd_step)) / (2 * fd_step)
        d_a = (z.zeta(a + fd_step, phi) - z.zeta(a - fd_step, phi)) / (2 * fd_step)
        scale = a if metric == "log" else 1.0  # ∂ζ/∂(ln a) = a ∂ζ/∂a
        if eta is None:
            eta = gain / (d_phi**2 + (scale * d_a) ** 2)
        while True:
            step_a = -eta * zeta * scale * d_a
            new_a = a * np.exp(step_a) if metric == "log" else a + step_a
            new_phi = phi - eta * zeta * d_phi
            if _collapsed(new_a, z.product / new_a):
                return new_a, new_phi, zeta, iteration, False, "the ellipse collapsed (a or b → 0)"
            new_zeta = z.zeta(new_a, new_phi)
            if abs(new_zeta) < abs(zeta) or eta < 1e-12:
                break
            eta *= 0.5
        a, phi, zeta = new_a, new_phi, new_zeta
        iterates.add(z.loop(a, phi), zeta, z.count)
    return a, phi, zeta, max_iterations, False, f"no convergence in {max_iterations} iterations (|ζ| = {abs(zeta):.3e})"


LINE_STEPS = 8  #: Newton steps along one direction before the search restarts from its best point


def _newton_line(z: _Counter, a0, phi0, first, maxiter, log, iterates):
    """Newton (``root_scalar``) on ζ(p₀ + s d) = 0 along the descent direction d at p₀.

    Returns (sol or None, params(s), evaluated), ``evaluated`` mapping each s tried to its
    (a, φ, gradient); None when ∇ζ = 0 at p₀.
    """
    scale = a0 if log else 1.0
    norm = np.hypot(scale * first.d_a, first.d_phi)
    if norm == 0:
        return None, None, {}
    direction = -np.sign(first.zeta) * np.array([scale * first.d_a, first.d_phi]) / norm

    def params(s: float):
        x = s * direction[0]
        return (a0 * np.exp(x) if log else a0 + x), phi0 + s * direction[1]

    evaluated = {0.0: (a0, phi0, first)}

    def along(s: float):
        a, phi = params(s)
        if s not in evaluated:
            if _collapsed(a, z.product / a):
                raise FloatingPointError("the ellipse collapsed (a or b → 0)")
            evaluated[s] = (a, phi, z.gradient(a, phi))
            iterates.add(z.loop(a, phi), evaluated[s][2].zeta, z.count)
        grad = evaluated[s][2]
        # d/ds of a(s) is a·direction[0] on the log metric, direction[0] on the radians one
        return grad.zeta, grad.d_a * direction[0] * (a if log else 1.0) + grad.d_phi * direction[1]

    sol = root_scalar(along, x0=0.0, fprime=True, method="newton", xtol=1e-12, rtol=0.0, maxiter=maxiter)
    return sol, params, evaluated


def _newton(z: _Counter, tolerance, max_iterations, metric, iterates):
    a, phi = z.initial.a, z.initial.phi
    log = metric == "log"
    first = z.gradient(a, phi)
    iterates.add(z.initial, first.zeta, z.count)
    if abs(first.zeta) <= tolerance:
        return a, phi, first.zeta, 0, True, "the initial loop is already holonomic"
    steps = 0
    while True:
        try:
            sol, params, evaluated = _newton_line(z, a, phi, first, min(LINE_STEPS, max_iterations - steps), log,
                                                  iterates)
        except FloatingPointError as exc:
            return iterates.a[-1], iterates.phi[-1], iterates.zeta[-1], steps, False, str(exc)
        if sol is None:
            return a, phi, first.zeta, steps, False, "∇ζ = 0: no descent direction"
        steps += sol.iterations
        if sol.converged:
            a, phi = params(sol.root)
            zeta = z.zeta(a, phi)
            iterates.add(z.loop(a, phi), zeta, z.count)
            if abs(zeta) <= tolerance:
                return a, phi, zeta, steps, True, f"|ζ| ≤ {tolerance:g} after {steps} Newton steps"
            return a, phi, zeta, steps, False, f"Newton stopped at |ζ| = {abs(zeta):.3e}"
        # Not converged on this line (it may hold no root: ζ keeps its sign and Newton circles
        # its extremum): start a new line from the best point met, along the descent direction there.
        best = min(evaluated.values(), key=lambda e: abs(e[2].zeta))
        if steps >= max_iterations or best[2] is first:
            zeta = best[2].zeta
            return best[0], best[1], zeta, steps, False, (
                f"no convergence in {steps} Newton steps (|ζ| = {abs(zeta):.3e})")
        a, phi, first = best


def search_loop(
    arm: FreeFloatingArm,
    initial: EllipticalLoop,
    method: str = "newton",
    tolerance: float = 1e-10,
    max_iterations: int | None = None,
    gain: float = 0.25,
    fd_step: float = 1e-6,
    metric: str = "log",
    nodes: int = LINE_NODES,
) -> LoopSearchResult:
    """Search the constant-area family through ``initial`` for a holonomic loop (ζ = 0).

    Args:
        arm: the model.
        initial: the initial ellipse (Eq. 14).
        method: ``"newton"`` (fast default) or ``"steepest-descent"`` (the note's).
        tolerance: stop at |ζ| ≤ tolerance, rad.
        max_iterations: iteration cap (default 50 for newton, 5000 for steepest descent).
        gain: κ of the steepest-descent step rule.
        fd_step: step of the central differences of steepest descent, rad.
        metric: ``"log"`` (steps in ln a, default) or ``"radians"`` (steps in a, Eq. 10 literally).
        nodes: trapezoid nodes of each ζ.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown search metric '{metric}' (choose from {', '.join(METRICS)})")
    if method not in METHODS:
        raise ValueError(f"unknown search method '{method}' (choose from {', '.join(METHODS)})")
    z = _Counter(arm, initial, nodes)
    iterates = SearchIterates()
    if method == "newton":
        a, phi, zeta, iterations, success, message = _newton(z, tolerance, max_iterations or 50, metric, iterates)
    else:
        a, phi, zeta, iterations, success, message = _steepest_descent(
            z, tolerance, max_iterations or 5000, gain, fd_step, metric, iterates
        )
    loop = z.loop(a, phi) if not _collapsed(a, z.product / a) else initial
    initial_check = check_loop(arm, initial)
    check = check_loop(arm, loop)
    if success and check.crosses_singularity:
        success = False
        message = (
            f"the converged loop meets a dynamic singularity (min |det J_G| = "
            f"{check.min_abs_det_jacobian:.3e} < {SINGULAR_THRESHOLD:g} or a sign change)"
        )
    elif success and not check.encloses_curvature_zero:
        success = False
        message = "the converged loop does not enclose a point where F = 0"
    return LoopSearchResult(
        method=method,
        success=success,
        message=message,
        initial=LoopParams(initial.a, initial.b, initial.phi, iterates.zeta[0]),
        converged=LoopParams(loop.a, loop.b, loop.phi, zeta),
        iterations=int(iterations),
        zeta_evaluations=z.count,
        gradient_evaluations=z.gradients,
        tolerance=tolerance,
        area=initial.area,
        initial_check=initial_check,
        check=check,
        iterates=iterates,
        initial_loop=initial,
        loop=loop,
    )
