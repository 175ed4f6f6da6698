r"""The loop search of many starts at once: the ``newton`` search of :mod:`pipeline.stages.search`
for a block of starts (an atlas's), each model call batched over every start still searching.

Each start runs the same iteration as :func:`~pipeline.stages.search.search_loop` with
``method = "newton"``: Newton on ζ(x₀ + s d) = 0 along the descent direction d, restarted from the
best point met after ``LINE_STEPS`` steps (one generator for both,
:func:`~pipeline.stages.search.newton_steps`). The line's Newton steps are scipy's scalar
``newton`` (the iteration ``root_scalar(method="newton")`` runs: s ← s − f/f′ until
|Δs| ≤ ``xtol``, an exact zero or a zero derivative ending it), replayed here one step at a time so
that a block of starts advances in lockstep, each step one model call for all of them. scipy's
vectorized ``newton`` is not used: it steps every element until all have converged, which would
change each start's iteration count. The model gives a configuration the same numbers in any batch
whose size is a multiple of four (its products take four configurations at a time; a remainder
rounds differently in the last bit), and every batch here is one (``LINE_NODES`` nodes a loop), so a
start's iterates, counts and messages are those of the one-start search (tested).

A step's requests are of two kinds: ζ and ∇ζ at a point (the line's steps: g and F at the
:data:`~pipeline.loops.zeta.LINE_NODES` boundary nodes) and ζ alone (the converged point).
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

import numpy as np

from ..loops.family import PlaneLoop, plane_tangents_of, points_of
from ..loops.zeta import LINE_NODES
from ..model.planar import PlanarArm
from ..plane_tables import PlaneTables
from ..results.search import LoopSearchResult
from ..settings import SearchSettings
from .search import COLLAPSED, Objective, Outcome, Request, check_loops, last_loop, newton_steps, search_result

XTOL = 1e-12  #: the line's Newton tolerance in s (``root_scalar``'s ``xtol`` in the one-start search)


def _line(
    z: Objective, x0: np.ndarray, zeta0: float, grad0: np.ndarray, *, maxiter: int
) -> Generator[Request, Any, Any]:
    """A :data:`~pipeline.stages.search.Line`: scipy's scalar Newton on ζ(x₀ + s d) = 0 replayed one
    step at a time, each step's evaluation a request (answered with the block's others)."""
    norm = float(np.linalg.norm(grad0))
    if norm == 0:
        return None
    direction = -np.sign(zeta0) * grad0 / norm
    evaluated = {0.0: (x0, zeta0, grad0)}
    p0 = 0.0
    for itr in range(maxiter):
        if p0 not in evaluated:
            x = x0 + p0 * direction
            if not z.chart.valid(x):
                raise FloatingPointError(COLLAPSED)
            z.nfev += 1
            z.njev += 1
            zeta, grad = yield ("gradient", x)
            evaluated[p0] = (x, zeta, grad)
            z.record(x, zeta)
        _, fval, grad = evaluated[p0]
        if fval == 0:
            return True, p0, itr, direction, evaluated
        fder = float(grad @ direction)
        if fder == 0:
            return False, p0, itr + 1, direction, evaluated
        p = p0 - fval / fder
        if abs(p - p0) <= XTOL:  # np.isclose(p, p0, rtol=0, atol=xtol), as scipy tests it
            return True, p, itr + 1, direction, evaluated
        p0 = p
    return False, p0, maxiter, direction, evaluated


def loop_zetas(arm: PlanarArm, loops: Sequence[PlaneLoop], nodes: int = LINE_NODES) -> np.ndarray:
    """ζ (R,) [rad] of loops in one plane by the trapezoid rule on ``nodes`` nodes, one model call: the
    numbers of :func:`~pipeline.loops.zeta.zeta_line`, loop by loop."""
    return _line_sums(arm, loops, nodes)[-1]


def _line_sums(arm: PlanarArm, loops: Sequence[PlaneLoop], nodes: int) -> tuple[np.ndarray, ...]:
    """t (N,), the loops' nodes θ (R, N, n), tangents (R, N, 2) and ζ (R,)."""
    t = np.arange(nodes) / nodes
    theta, tangent = points_of(loops, t), plane_tangents_of(loops, t)
    zeta = np.mean(np.sum(arm.connection(theta)[..., list(loops[0].plane)] * tangent, axis=-1), axis=-1)
    return t, theta, tangent, zeta


def answers(arm: PlanarArm, requests: Sequence[tuple[Any, Request]], nodes: int = LINE_NODES) -> list[Any]:
    """The answers to requests of many starts (each an :class:`~pipeline.stages.search.Objective`, or
    anything with its ``chart``, ``family`` and ``target``; loops of one family, which gives its parameters'
    derivatives for many loops at once, ``parameter_derivatives_many``): their loops' ``nodes`` nodes in one
    pass, one connection call for all, one curvature call for those that need ∇ζ, and the boundary flux of
    all of them at once (the numbers of :func:`~pipeline.loops.zeta.zeta_gradient` and ``zeta_line``, loop
    by loop)."""
    params = [z.chart.params(x) for z, (_, x) in requests]
    loops = [z.family.loop(p) for (z, _), p in zip(requests, params)]
    t, theta, tangent, zeta = _line_sums(arm, loops, nodes)
    p, q = loops[0].plane
    wants = np.array([kind == "gradient" for _, (kind, _) in requests])
    flux = None
    if wants.any():
        f = arm.curvature_matrix(theta[wants])[..., p, q][:, None, :]  # (W, 1, N)
        family = requests[0][0].family
        d = family.parameter_derivatives_many(np.array(params)[wants], t)  # (W, k, N, 2)
        w_tangent = tangent[wants][:, None]
        flux = np.mean(f * (d[..., 0] * w_tangent[..., 1] - d[..., 1] * w_tangent[..., 0]), axis=-1)
    out: list[Any] = []
    row = 0
    for k, (z, (kind, x)) in enumerate(requests):
        if kind == "zeta":
            out.append(float(zeta[k]) - z.target)
            continue
        assert flux is not None
        out.append((float(zeta[k]) - z.target, flux[row] @ z.chart.jacobian(x)))
        row += 1
    return out


def search_block(
    arm: PlanarArm, initials: Sequence[PlaneLoop], settings: SearchSettings, tables: PlaneTables | None = None
) -> list[LoopSearchResult]:
    """:func:`~pipeline.stages.search.search_loop` (``newton``, no angular momentum) of every initial
    loop, all in one plane: the same results, from a few model calls per Newton step for the block
    (``tables``: the plane's, if the loops share one, for their checks)."""
    if settings.method != "newton":
        raise ValueError("the block search runs the newton method only")
    objectives = []
    for initial in initials:
        family = initial.make_family()
        objectives.append(
            Objective(
                arm,
                family,
                family.chart(initial.params, settings.metric),
                nodes=LINE_NODES,
                target=settings.target_zeta,
            )
        )
    steps = [newton_steps(z, settings, _line) for z in objectives]
    pending = {k: next(gen) for k, gen in enumerate(steps)}
    outcomes: dict[int, Outcome] = {}
    while pending:
        order = sorted(pending)
        got = answers(arm, [(objectives[k], pending[k]) for k in order])
        for k, answer in zip(order, got):
            try:
                pending[k] = steps[k].send(answer)
            except StopIteration as stop:
                outcomes[k] = stop.value
                del pending[k]
    loops = [last_loop(initial, z, outcomes[k]) for k, (initial, z) in enumerate(zip(initials, objectives))]
    checks = check_loops(arm, [*initials, *loops], tables)
    count = len(initials)
    return [
        search_result(
            arm, initial, loop, z, outcome=outcomes[k], settings=settings, checks=(checks[k], checks[count + k])
        )
        for k, (initial, loop, z) in enumerate(zip(initials, loops, objectives))
    ]
