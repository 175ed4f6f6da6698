r"""Which holonomic loop to run: the selection on the traced ζ = target set (``search.select``).

- ``"nearest"`` (default): the traced loop nearest the initial one whose clearance is at least
  ``min_clearance`` [rad] and that stays inside the joint limits (the ellipse family's: nearest in
  (ln a, φ), the boundary of that safe part found by bisection along the branch, so the selected loop
  keeps exactly the clearance asked for when the nearest safe loop lies there). If no traced loop
  keeps ``min_clearance``, the loop with the largest clearance that crosses no singularity (outcome
  ``below_margin``).
- ``"safest"``: the traced loop with the largest clearance.

``nearest`` and ``safest`` choose on the initial family's traced ζ = target set, a capability of the
family (:data:`pipeline.loops.TRACED_SETS`); for a family without one the first root is selected, and
the selection says so.
- ``"first"``: the first root the search method reaches (the note's behaviour).
- ``"optimal"``: the clearest simple loop of the family (:mod:`pipeline.stages.optimal`).

Every selection says what it found (:data:`OUTCOMES`); only ``safe`` is a success, and only
``no_root`` and ``singular`` leave the later stages nothing to run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..loops import TRACED_SETS
from ..loops.ellipse import ZetaCurve
from ..loops.family import PlaneLoop
from ..loops.turn import NetTurn, net_zeta
from ..model.planar import PlanarArm
from ..model.singular_set import point_clearances
from ..model.singularity import margin_label, singularity_margin
from ..results.search import Selection
from ..settings import SearchSettings
from ..words import counted, distance
from .optimal import STEP_BOUND, optimal_loop
from .search import LoopCheck, LoopSearchResult, check_loop

#: the optimizer's trust regions, tried in turn until its optimum is a simple loop
OPTIMAL_STEP_BOUNDS = (STEP_BOUND / 2, STEP_BOUND / 4)
OPTIMAL_STARTS = 6  #: traced loops the optimal selection starts from, spread along the traced set
OPTIMAL_ROUNDS = 4  #: climbs of one start, each from the last one's optimum
OPTIMAL_GAIN = 1e-5  #: rad: a climb's round that gains less ends it


def outcome_of(check: LoopCheck, settings: SearchSettings) -> str:
    """The outcome of a loop at the target ζ: ``singular`` if it meets the singular set or leaves the
    limits, else ``safe`` or ``below_margin`` by its clearance against ``settings.min_clearance``."""
    if check.crosses_singularity or not check.within_limits or not check.clearance > 0:
        return "singular"
    return "safe" if check.clearance >= settings.min_clearance else "below_margin"


def start_clearance(arm: PlanarArm, start: Sequence[float], plane: tuple[int, int]) -> float:
    """The start's own distance [rad] from the singular set of its plane
    (:mod:`pipeline.model.singular_set`; inf where the plane holds none): every loop through the start
    passes it, so none keeps more."""
    return start_clearances(arm, np.asarray(start, float)[None], plane)[0]


def start_clearances(arm: PlanarArm, starts: np.ndarray, plane: tuple[int, int]) -> list[float]:
    """:func:`start_clearance` of starts (N, n), their margins from one model call."""
    margins = singularity_margin(arm.generalized_jacobian(starts))
    return [float(d) for d in point_clearances(arm, starts, plane, margins)]


def evaluate(
    arm: PlanarArm,
    loop: PlaneLoop,
    settings: SearchSettings,
    *,
    mode: str,
    message: str,
    zeta: float | None = None,
    check: LoopCheck | None = None,
    outcome: str | None = None,
    turn: NetTurn | None = None,
    start: float | None = None,
) -> Selection:
    """A :class:`Selection` of ``loop`` with its check (clearance, limits) on :data:`BOUNDARY_SAMPLES` samples
    (``zeta`` and ``check`` when they are known already, as for the search's own root, and ``start``, the
    start's clearance); the outcome from the check unless given."""
    zeta = net_zeta(arm, loop, turn) if zeta is None else zeta
    check = check or check_loop(arm, loop)
    return Selection(
        mode,
        outcome or outcome_of(check, settings),
        message,
        loop,
        zeta,
        check,
        start_clearance(arm, loop.start, loop.plane) if start is None else start,
        settings.min_clearance,
        margin_label(arm.n, arm.jacobian_rows),
    )


def first_outcome(first: LoopSearchResult, settings: SearchSettings) -> str:
    """The outcome of the search method's own root: ``no_root`` where it did not reach the target,
    ``singular`` where its root meets the singular set or leaves the limits, else by its clearance."""
    at_target = abs(first.zeta - settings.target_zeta) <= settings.tolerance
    if not first.success and not (at_target and first.check.crosses_singularity):
        return "no_root"
    return outcome_of(first.check, settings)


@dataclass(frozen=True)
class Polish:
    """A selection still to be finished: the traced point x of ``zset`` (the traced set's corrector) to
    polish onto the set, and what the selected loop will say of itself (:func:`finish`)."""

    zset: Any
    x: np.ndarray  #: chart coordinates
    mode: str
    message: str


def select_loop(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    *,
    settings: SearchSettings,
    turn: NetTurn | None = None,
    start: float | None = None,
) -> Selection:
    """Select the loop of ``settings.select`` from the traced ``curve`` (``None``: only ``first``); with
    angular momentum (``turn``) the target is the net turn per cycle (:mod:`pipeline.loops.turn`).
    ``start``: the start's clearance [rad], where it is known already."""
    chosen = choose_loop(arm, initial, first, curve, settings=settings, turn=turn, start=start)
    return chosen if isinstance(chosen, Selection) else finish(arm, chosen, settings, start)


def finish(arm: PlanarArm, chosen: Polish, settings: SearchSettings, start: float | None = None) -> Selection:
    """The selection of a chosen traced point: polished onto the set (Newton steps along ∇ζ), then checked."""
    zset = chosen.zset
    loop = zset.loop(zset.polish(chosen.x))
    return evaluate(arm, loop, settings, mode=chosen.mode, message=chosen.message, turn=zset.turn, start=start)


def _first(
    arm: PlanarArm,
    first: LoopSearchResult,
    settings: SearchSettings,
    *,
    mode: str,
    message: str,
    outcome: str,
    start: float | None = None,
) -> Selection:
    """A selection of the search's own root, as it is (its ζ and check known)."""
    check = first.check
    return evaluate(
        arm,
        first.loop,
        settings,
        mode=mode,
        message=message,
        zeta=first.zeta,
        check=check,
        outcome=outcome,
        start=start,
    )


def choose_loop(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    *,
    settings: SearchSettings,
    turn: NetTurn | None = None,
    start: float | None = None,
) -> Selection | Polish:
    """:func:`select_loop` up to the polish: the selection where it needs none (the first root, no loop,
    the optimal one), else the traced point to polish (:class:`Polish`)."""
    if settings.select == "optimal":
        return select_optimal(arm, initial, first, curve, settings=settings, turn=turn)
    if settings.select == "first" or curve is None:
        note = "" if settings.select == "first" else f" (select = {settings.select}: no traced set for this family)"
        outcome = first_outcome(first, settings)
        return _first(arm, first, settings, mode="first", message=first.message + note, outcome=outcome, start=start)
    points = curve.points
    if not points:
        return _first(
            arm, first, settings, mode=settings.select, message=curve.unreached, outcome="no_root", start=start
        )
    tracer = TRACED_SETS[curve.family]
    if not any(tracer.usable(p) for p in points):
        top = max((p.clearance for p in points), default=0.0)
        message = (
            f"no loop of the {curve.family} family with ζ = {curve.target:g} rad is clear of dynamic singularities "
            f"and joint limits ({curve.described}; best clearance {distance(top)})"
        )
        return _first(arm, first, settings, mode=settings.select, message=message, outcome="singular", start=start)
    zset, x, mode, message = tracer.choose(arm, initial, curve, settings, turn=turn)
    return Polish(zset, x, mode, message)


def select_optimal(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    *,
    settings: SearchSettings,
    turn: NetTurn | None = None,
) -> Selection:
    """``"optimal"``: the family's clearest simple loop with ζ = target (:mod:`pipeline.stages.optimal`), from
    several starts: the method's root and up to :data:`OPTIMAL_STARTS` traced loops of the same area spread
    along the traced set, as members of ``initial``'s family (its ``holds``: the Fourier family holds Eq. (8)'s
    ellipses). The clearance has many local optima on a family's chart (each SLSQP run stops at the one
    uphill of its start, and most of the clearest are bounded by the loop touching itself), so one start is
    not enough."""
    family = initial.make_family()
    starts: list[PlaneLoop] = []
    if first.success and not first.check.crosses_singularity:
        starts.append(first.loop)
    best = None
    if curve is not None:
        usable = [p for p in curve.points if TRACED_SETS[curve.family].usable(p)]
        best = max(usable, key=lambda p: p.clearance) if usable else None
        spread = np.unique(np.linspace(0, len(usable) - 1, min(OPTIMAL_STARTS, len(usable))).round().astype(int))
        points = [best] + [usable[i] for i in spread if usable[i] is not best] if best is not None else []
        holds = getattr(family, "holds", lambda _: None)
        for point in points:
            held = holds(curve.loop_of(point))
            if held is not None:
                starts.append(family.loop(held))
    if not starts:
        outcome = "singular" if first.success or (curve is not None and curve.points) else "no_root"
        message = (
            "no loop with ζ = target clear of the singular set to start the optimization from (the method's "
            "root crosses it, and no traced ellipse is clear)"
        )
        return _first(arm, first, settings, mode="optimal", message=message, outcome=outcome)
    chosen, iterations, retries = _optimized(arm, starts, settings, family, turn=turn)
    chosen.best_ellipse_clearance = best.clearance if best is not None else None
    kept = "" if best is None else distance(best.clearance, ".3f")
    gain = "" if best is None else f"; the safest traced Eq. (8) ellipse of this area keeps {kept}"
    crossing = f" ({retries} optimum{'s' if retries > 1 else ''} that crossed itself set aside)" if retries else ""
    chosen.message = (
        f"the clearest simple {family.name} loop with ζ = {settings.target_zeta:g} rad found by SLSQP from "
        f"{counted(len(starts), 'start')} in {iterations} iterations{crossing}: clearance "
        f"{distance(chosen.clearance, '.3f')}{gain}"
    )
    return chosen


def _optimized(
    arm: PlanarArm, starts: list[PlaneLoop], settings: SearchSettings, family: Any, *, turn: NetTurn | None
) -> tuple[Selection, int, int]:
    """The clearest of the climbs from each of ``starts``, and the SLSQP iterations and the optima set aside
    for crossing themselves over all of them. A climb runs SLSQP within each trust region of
    :data:`OPTIMAL_STEP_BOUNDS` in turn until its optimum is a simple loop clearer than where it started and
    still at the target, then again from there, until a round gains less than :data:`OPTIMAL_GAIN` [rad] (at
    most :data:`OPTIMAL_ROUNDS` rounds): the clearest simple loops lie where the loop nearly touches itself,
    which one run from afar overshoots."""

    def selection(loop: PlaneLoop) -> Selection:
        return evaluate(arm, loop, settings, mode="optimal", message="", turn=turn)

    def kept(loop: PlaneLoop, candidate: Selection, than: Selection) -> bool:
        return (
            loop.simple
            and not candidate.check.crosses_singularity
            and candidate.check.within_limits
            and candidate.clearance >= than.clearance + OPTIMAL_GAIN
            and abs(candidate.zeta - settings.target_zeta) <= settings.tolerance
        )

    iterations, retries = 0, 0
    climbs = []
    for start in starts:
        top = selection(start)
        for _ in range(OPTIMAL_ROUNDS):
            for bound in OPTIMAL_STEP_BOUNDS:
                loop, its = optimal_loop(arm, top.loop, settings, family=family, step_bound=bound, turn=turn)
                iterations += its
                candidate = selection(loop)
                retries += not loop.simple
                if kept(loop, candidate, top):
                    top = candidate
                    break
            else:  # no trust region gained: the climb is at its top
                break
        climbs.append(top)
    return max(climbs, key=lambda c: c.clearance), iterations, retries
