r"""Loop search (Sec. III): drive ζ to zero over the loops of one family and one area.

The search moves on the family's :class:`~pipeline.loops.family.AreaChart`: coordinates x on
the loops with the initial loop's signed area (for the ellipse x = (ln a, φ) with b = ab₀/a, the
note's constraint a db + b da = 0). A loop with ζ = 0 is a holonomic loop C_J. The chart's
coordinates are also the step metric; the gradient in them is
:math:`\nabla_x\zeta = (\partial\zeta/\partial p)\,(dp/dx)`, exact from the boundary flux of
:mod:`pipeline.loops.zeta`.

Two methods:

``steepest-descent`` — the note's method. V = ζ², direction Eq. (10)
:math:`dx = -\zeta\,\nabla_x\zeta`, partials by central differences of ζ (step ``fd_step``, 2
extra ζ evaluations per coordinate and iteration). The note gives no step rule; this one takes
:math:`x \leftarrow x + \eta\,dx` with a constant gain :math:`\eta = \kappa / |\nabla\zeta(x_0)|^2`
fixed at the start (κ = ``gain``, default 0.25), so that the first step removes the fraction κ
of ζ at linear order and later steps shrink with ζ; if |ζ| ever grows, η is halved.
Convergence is linear.

``newton`` — the fast default. scipy's Newton root finder (``scipy.optimize.root_scalar``)
solves ζ(x₀ + s d) = 0 along the first steepest-descent direction d, with the exact derivative
dζ/ds = ∇ζ·d. Convergence is quadratic: a handful of ζ evaluations. If that line holds no
root (ζ keeps its sign along it and Newton circles its extremum), then after ``LINE_STEPS``
steps without convergence the search starts a new line from the best point met.

Both stop at |ζ| ≤ ``tolerance``. A search that cannot get there (too many iterations, a
collapsing loop, a dynamic singularity on the converged loop, a loop that does not enclose
F = 0) returns ``success = False`` with the reason; it never raises.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import root_scalar

from ..loops.family import BOUNDARY_SAMPLES, AreaChart, LoopFamily, PlaneLoop, points_of
from ..loops.turn import NetTurn, net_zeta, net_zeta_gradient
from ..loops.zeta import encloses_curvature_zero, line_nodes
from ..model.clearance import path_margins
from ..model.planar import PlanarArm
from ..model.singular_set import loop_clearances
from ..model.singularity import SINGULAR_THRESHOLD, margin_label, margin_unit
from ..plane_tables import PlaneTables
from ..results.search import LoopCheck, LoopSearchResult, SearchIterates
from ..settings import SearchSettings

LINE_STEPS = 8  #: Newton steps along one direction before the search restarts from its best point


def check_loop(arm: PlanarArm, loop: PlaneLoop) -> LoopCheck:
    """Does the loop enclose F = 0, how close does it come to a dynamic singularity, does it keep
    inside the joint limits? (:data:`BOUNDARY_SAMPLES` samples of the boundary.)"""
    return check_loops(arm, [loop])[0]


def check_loops(arm: PlanarArm, loops: Sequence[PlaneLoop], tables: PlaneTables | None = None) -> list[LoopCheck]:
    """:func:`check_loop` of loops in one plane, in a few model calls for all of them. With the
    plane's ``tables`` (loops that share one, :mod:`pipeline.plane_tables`): F's table decides
    whether a loop encloses F = 0 where F is surely of both signs, or surely of one, inside it
    (:func:`~pipeline.loops.zeta.encloses_curvature_zero`); the margin's table and gradient bound
    leave the model only the samples that decide a crossing and the smallest |m|
    (:func:`~pipeline.model.clearance.path_margins`); the checks are the same. The clearance is the loop's
    distance to its plane's singular set (:func:`~pipeline.model.singular_set.loop_clearances`)."""
    theta = points_of(loops, np.arange(BOUNDARY_SAMPLES) / BOUNDARY_SAMPLES)
    got = path_margins(arm, theta, loops[0].plane, None if tables is None else tables.margin, least=True)
    assert got.least is not None
    clearance = loop_clearances(arm, loops, got.crosses)  # the distance, where the samples cross nothing
    return [
        LoopCheck(inside, float(m), bool(c), float(d), bool(limits))
        for inside, m, c, d, limits in zip(
            encloses_curvature_zero(arm, loops, tables),
            got.least,
            got.crosses,
            clearance,
            arm.paths_within_limits(theta),
        )
    ]


class Objective:
    """The residual ζ − target on a chart x ↦ loop, counting evaluations and recording iterates (ζ)."""

    def __init__(
        self,
        arm: PlanarArm,
        family: LoopFamily,
        chart: AreaChart,
        nodes: int,
        *,
        target: float,
        turn: NetTurn | None = None,
    ):
        self.arm, self.family, self.chart, self.nodes, self.target = arm, family, chart, nodes, target
        self.turn = turn
        self.nfev = 0  #: ζ evaluations
        self.njev = 0  #: gradient evaluations
        self.iterates = SearchIterates()

    def record(self, x: np.ndarray, residual: float) -> None:
        self.iterates.add(self.chart.params(x), residual + self.target, self.nfev)

    def zeta(self, x: np.ndarray) -> float:
        """ζ(x) − target (one evaluation counted)."""
        self.nfev += 1
        return self.zeta_at(x)

    def gradient(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """ζ(x) − target and ∇_x ζ (one evaluation and one gradient counted)."""
        self.nfev += 1
        self.njev += 1
        return self.gradient_at(x)

    def zeta_at(self, x: np.ndarray) -> float:
        """ζ(x) − target, not counted (for a caller that counts its requests itself)."""
        return net_zeta(self.arm, self.family.loop(self.chart.params(x)), self.turn, self.nodes) - self.target

    def gradient_at(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """ζ(x) − target and ∇_x ζ, not counted."""
        zeta, gradient = net_zeta_gradient(self.arm, self.family, self.chart.params(x), self.turn, nodes=self.nodes)
        return zeta - self.target, gradient @ self.chart.jacobian(x)


@dataclass
class Outcome:
    x: np.ndarray
    zeta: float
    iterations: int
    success: bool
    message: str


def _goal(s: SearchSettings) -> str:
    return "|ζ|" if s.target_zeta == 0 else f"|ζ − {s.target_zeta:g}|"


COLLAPSED = "the loop collapsed (an axis or the area → 0)"
FLAT = "∇ζ = 0: no descent direction"


def already_message(s: SearchSettings) -> str:
    return "the initial loop already " + (
        "is holonomic" if s.target_zeta == 0 else f"turns the base by ζ = {s.target_zeta:g} rad"
    )


def converged_message(s: SearchSettings, steps: int) -> str:
    return f"{_goal(s)} ≤ {s.tolerance:g} after {steps} Newton steps"


def stopped_message(s: SearchSettings, residual: float) -> str:
    return f"Newton stopped at {_goal(s)} = {abs(residual):.3e}"


def unconverged_message(s: SearchSettings, steps: int, residual: float) -> str:
    return f"no convergence in {steps} Newton steps ({_goal(s)} = {abs(residual):.3e})"


def _steepest_descent(z: Objective, s: SearchSettings) -> Outcome:
    x, cap, h = z.chart.x0.copy(), s.iteration_cap, s.fd_step
    zeta = z.zeta(x)
    z.record(x, zeta)
    eta = None
    unit = np.eye(len(x))
    for iteration in range(cap + 1):
        if abs(zeta) <= s.tolerance:
            return Outcome(x, zeta, iteration, True, f"{_goal(s)} ≤ {s.tolerance:g} after {iteration} iterations")
        if iteration == cap:
            break
        grad = np.array([(z.zeta(x + h * e) - z.zeta(x - h * e)) / (2 * h) for e in unit])
        if eta is None:
            eta = s.gain / float(grad @ grad)
        while True:
            new_x = x - eta * zeta * grad
            if not z.chart.valid(new_x):
                return Outcome(new_x, zeta, iteration, False, COLLAPSED)
            new_zeta = z.zeta(new_x)
            if abs(new_zeta) < abs(zeta) or eta < 1e-12:
                break
            eta *= 0.5
        x, zeta = new_x, new_zeta
        z.record(x, zeta)
    return Outcome(x, zeta, cap, False, f"no convergence in {cap} iterations ({_goal(s)} = {abs(zeta):.3e})")


def _newton_line(
    z: Objective, x0: np.ndarray, zeta0: float, grad0: np.ndarray, *, maxiter: int
) -> tuple[Any, np.ndarray | None, dict[float, tuple[np.ndarray, float, np.ndarray]]]:
    """Newton (``root_scalar``) on ζ(x₀ + s d) = 0 along the descent direction d at x₀.

    Returns (sol or None, d, evaluated), ``evaluated`` mapping each s tried to (x, ζ, ∇ζ);
    None when ∇ζ = 0 at x₀.
    """
    norm = float(np.linalg.norm(grad0))
    if norm == 0:
        return None, None, {}
    direction = -np.sign(zeta0) * grad0 / norm
    evaluated = {0.0: (x0, zeta0, grad0)}

    def along(s: float) -> tuple[float, float]:
        if s not in evaluated:
            x = x0 + s * direction
            if not z.chart.valid(x):
                raise FloatingPointError(COLLAPSED)
            zeta, grad = z.gradient(x)
            evaluated[s] = (x, zeta, grad)
            z.record(x, zeta)
        _, zeta, grad = evaluated[s]
        return zeta, float(grad @ direction)

    sol = root_scalar(along, x0=0.0, fprime=True, method="newton", xtol=1e-12, rtol=0.0, maxiter=maxiter)
    return sol, direction, evaluated


#: a request of the Newton search: ("gradient", x) → (ζ − target, ∇_x ζ), or ("zeta", x) → ζ − target
Request = tuple[str, np.ndarray]
#: one line of the search from x₀ (z, x₀, ζ₀, ∇ζ₀, maxiter): a generator of requests that returns
#: (converged, root s, iterations, direction, evaluated) or None where ∇ζ = 0, and raises
#: FloatingPointError where a step leaves the chart
Line = Callable[..., Generator[Request, Any, Any]]


def newton_steps(z: Objective, s: SearchSettings, line: Line) -> Generator[Request, Any, Outcome]:
    """The ``newton`` search as a generator of its evaluations (counted here, as they are asked for):
    lines of Newton steps, each restarted from the best point met, to |ζ − target| ≤ tolerance. The
    one-start search answers each request at once and runs each line with scipy (:func:`_scipy_line`);
    a block of starts answers the requests of all of them together and replays the lines step by step
    (:mod:`pipeline.stages.search_block`)."""
    x = z.chart.x0.copy()
    z.nfev += 1
    z.njev += 1
    zeta, grad = yield ("gradient", x)
    z.record(x, zeta)
    if abs(zeta) <= s.tolerance:
        return Outcome(x, zeta, 0, True, already_message(s))
    steps, cap = 0, s.iteration_cap
    while True:
        try:
            found = yield from line(z, x, zeta, grad, maxiter=min(LINE_STEPS, cap - steps))
        except FloatingPointError as exc:  # the line left the chart: report where it started
            return Outcome(x, zeta, steps, False, str(exc))
        if found is None:
            return Outcome(x, zeta, steps, False, FLAT)
        converged, root, iterations, direction, evaluated = found
        steps += iterations
        if converged:
            x = x + root * direction
            z.nfev += 1
            zeta = yield ("zeta", x)
            z.record(x, zeta)
            if abs(zeta) <= s.tolerance:
                return Outcome(x, zeta, steps, True, converged_message(s, steps))
            return Outcome(x, zeta, steps, False, stopped_message(s, zeta))
        # Not converged on this line (it may hold no root: ζ keeps its sign and Newton circles
        # its extremum): start a new line from the best point met, along the descent direction there.
        best = min(evaluated.values(), key=lambda e: abs(e[1]))
        if steps >= cap or best is evaluated[0.0]:
            return Outcome(best[0], best[1], steps, False, unconverged_message(s, steps, best[1]))
        x, zeta, grad = best


def _scipy_line(
    z: Objective, x0: np.ndarray, zeta0: float, grad0: np.ndarray, *, maxiter: int
) -> Generator[Request, Any, Any]:
    """A :data:`Line` by scipy's Newton (:func:`_newton_line`), evaluating through ``z`` at once: it asks
    for nothing."""
    sol, direction, evaluated = _newton_line(z, x0, zeta0, grad0, maxiter=maxiter)
    if sol is None:
        return None
    return sol.converged, sol.root, sol.iterations, direction, evaluated
    yield  # a generator that never yields (the block's lines do)


def _newton(z: Objective, s: SearchSettings) -> Outcome:
    """The one-start ``newton`` search: :func:`newton_steps`, every request answered at once."""
    steps = newton_steps(z, s, _scipy_line)
    try:
        kind, x = next(steps)
        while True:
            kind, x = steps.send(z.gradient_at(x) if kind == "gradient" else z.zeta_at(x))
    except StopIteration as stop:
        return stop.value


def search_loop(
    arm: PlanarArm,
    initial: PlaneLoop,
    settings: SearchSettings = SearchSettings(),
    family: LoopFamily | None = None,
    *,
    turn: NetTurn | None = None,
) -> LoopSearchResult:
    """Search the loops of ``initial``'s family and area for a holonomic loop (ζ = 0).

    Args:
        arm: the model.
        initial: the initial loop (Eq. 14 for the note's ellipse).
        settings: method, tolerance, caps and metric (:class:`~pipeline.settings.SearchSettings`).
        family: the family to search (default: the one ``initial`` belongs to).
        turn: with angular momentum, the dynamic part of the base's turn (:mod:`pipeline.loops.turn`):
            the search then drives the *net* turn per cycle, ζ + L0 ∫ dt/I, to the target, and ``zeta``
            in the result is that net turn.
    """
    family = family or initial.make_family()
    chart = family.chart(initial.params, settings.metric)
    z = Objective(arm, family, chart, nodes=line_nodes(family), target=settings.target_zeta, turn=turn)
    outcome = (_newton if settings.method == "newton" else _steepest_descent)(z, settings)
    loop = last_loop(initial, z, outcome)
    return search_result(
        arm, initial, loop, z, outcome=outcome, settings=settings, checks=check_loops(arm, [initial, loop]), turn=turn
    )


def last_loop(initial: PlaneLoop, z: Objective, outcome: Outcome) -> PlaneLoop:
    """The loop the search ended on (the initial one where its last step left the chart)."""
    return z.family.loop(z.chart.params(outcome.x)) if z.chart.valid(outcome.x) else initial


def search_result(
    arm: PlanarArm,
    initial: PlaneLoop,
    loop: PlaneLoop,
    z: Objective,
    *,
    outcome: Outcome,
    settings: SearchSettings,
    checks: Sequence[LoopCheck],
    turn: NetTurn | None = None,
) -> LoopSearchResult:
    """The result of a search that ended in ``outcome`` on ``loop``, with the checks of the initial
    loop and of ``loop``: a converged loop that meets the singular set, or (for ζ = 0) encloses no
    F = 0, is no success."""
    zeta = outcome.zeta + settings.target_zeta if z.chart.valid(outcome.x) else z.iterates.zeta[0]
    initial_check, check = checks
    success, message = outcome.success, outcome.message
    if success and check.crosses_singularity:
        success = False
        label, unit = margin_label(arm.n, arm.jacobian_rows), margin_unit(arm.n, arm.jacobian_rows)
        message = (
            f"the converged loop meets a dynamic singularity (min |{label}| = "
            f"{check.singularity_margin:.3e} {unit} < {SINGULAR_THRESHOLD:g} or a sign change)"
        )
    elif success and settings.target_zeta == 0 and turn is None and not check.encloses_curvature_zero:
        success = False
        message = "the converged loop does not enclose a point where F = 0"
    return LoopSearchResult(
        method=settings.method,
        success=success,
        message=message,
        initial_loop=initial,
        loop=loop,
        initial_zeta=z.iterates.zeta[0],
        zeta=zeta,
        nit=int(outcome.iterations),
        nfev=z.nfev,
        njev=z.njev,
        tolerance=settings.tolerance,
        initial_check=initial_check,
        check=check,
        iterates=z.iterates,
        parameter_names=initial.parameter_names,
    )
