r"""Which holonomic loop to run: the selection on the traced ζ = target set (``search.select``).

- ``"nearest"`` (default): the traced loop nearest the initial one in (ln a, φ) whose
  clearance is at least ``min_clearance`` [rad] and that stays inside the joint limits; the
  boundary of that safe part is found by bisection along the branch, so the selected loop keeps
  exactly the clearance asked for when the nearest safe loop lies there. If no traced loop keeps
  ``min_clearance``, the loop with the largest clearance that crosses no singularity (outcome
  ``below_margin``).
- ``"safest"``: the traced loop with the largest clearance (branches end on the edges of the
  aspect box, so a loop on the edge is among them).
- ``"first"``: the first root the search method reaches (the note's behaviour).
- ``"optimal"``: the clearest simple loop of the family (:mod:`pipeline.stages.optimal`).

Every selection says what it found (:data:`OUTCOMES`); only ``safe`` is a success, and only
``no_root`` and ``singular`` leave the later stages nothing to run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..loops.ellipse import CurvePoint, EllipseLoop, ZetaCurve
from ..loops.ellipse_set import ZetaSet, chart_distance
from ..loops.family import BOUNDARY_SAMPLES, PlaneLoop
from ..loops.fourier import FourierFamily
from ..loops.turn import NetTurn, net_zeta
from ..model.clearance import clearance_of, margin_and_gradient, path_clearance
from ..model.planar import PlanarArm
from ..model.singularity import margin_label
from ..results.search import Selection
from ..settings import SearchSettings
from .optimal import STEP_BOUND, optimal_loop
from .search import LoopCheck, LoopSearchResult, check_loop

#: the optimizer's trust regions, tried in turn until its optimum is a simple loop
OPTIMAL_STEP_BOUNDS = (STEP_BOUND, STEP_BOUND / 2, STEP_BOUND / 4)
EDGE_SLACK = 1e-6  #: the safe end keeps this much more than the margin, relative (so the polished loop keeps it)
BISECTIONS = 12  #: halvings of the chord between the nearest safe traced loop and its unsafe neighbour


def outcome_of(check: LoopCheck, settings: SearchSettings) -> str:
    """The outcome of a loop at the target ζ: ``singular`` if it meets the singular set or leaves the
    limits, else ``safe`` or ``below_margin`` by its clearance against ``settings.min_clearance``."""
    if check.crosses_singularity or not check.within_limits or not check.clearance > 0:
        return "singular"
    return "safe" if check.clearance >= settings.min_clearance else "below_margin"


def start_clearance(arm: PlanarArm, start: Sequence[float], plane: tuple[int, int]) -> float:
    """The start's own distance [rad] from the singular set, first order (:mod:`pipeline.model.clearance`):
    every loop through the start passes it, so none keeps more."""
    return start_clearances(arm, np.asarray(start, float)[None], plane)[0]


def start_clearances(arm: PlanarArm, starts: np.ndarray, plane: tuple[int, int]) -> list[float]:
    """:func:`start_clearance` of starts (N, n) from one model call."""
    margin, grad = margin_and_gradient(arm, starts, plane)
    return [clearance_of(margin[k : k + 1], grad[k : k + 1]) for k in range(len(starts))]


def evaluate(
    arm: PlanarArm,
    loop: PlaneLoop,
    mode: str,
    message: str,
    settings: SearchSettings,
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


def _safe(p: CurvePoint, settings: SearchSettings) -> bool:
    return p.within_limits and p.encloses_curvature_zero and p.clearance >= settings.min_clearance


def _usable(p: CurvePoint) -> bool:
    return p.within_limits and p.encloses_curvature_zero and p.clearance > 0


def _bisect_to_safe_edge(zset: ZetaSet, safe: CurvePoint, unsafe: CurvePoint, settings: SearchSettings) -> np.ndarray:
    """The loop on the set between a safe and an unsafe neighbour where the clearance crosses the minimum."""
    good, bad = safe.x, unsafe.x
    bad[1] = good[1] + math.remainder(bad[1] - good[1], 2 * math.pi)
    for _ in range(BISECTIONS):
        mid = zset.correct(0.5 * (good + bad))
        if mid is None:
            break
        loop = zset.loop(mid[0])
        theta = loop.points(np.arange(BOUNDARY_SAMPLES) / BOUNDARY_SAMPLES)  # as the selection measures
        keeps = path_clearance(zset.arm, theta, loop.plane) >= settings.min_clearance * (1 + EDGE_SLACK)
        ok = zset.arm.within_limits(theta) and keeps
        good, bad = (mid[0], bad) if ok else (good, mid[0])
    return good


def first_outcome(first: LoopSearchResult, settings: SearchSettings) -> str:
    """The outcome of the search method's own root: ``no_root`` where it did not reach the target,
    ``singular`` where its root meets the singular set or leaves the limits, else by its clearance."""
    at_target = abs(first.zeta - settings.target_zeta) <= settings.tolerance
    if not first.success and not (at_target and first.check.crosses_singularity):
        return "no_root"
    return outcome_of(first.check, settings)


@dataclass(frozen=True)
class Polish:
    """A selection still to be finished: the traced point x of ``zset`` to polish onto the set, and
    what the selected loop will say of itself (:func:`finish`)."""

    zset: ZetaSet
    x: np.ndarray  #: chart coordinates (ln a, φ)
    mode: str
    message: str


def select_loop(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    settings: SearchSettings,
    turn: NetTurn | None = None,
    start: float | None = None,
) -> Selection:
    """Select the loop of ``settings.select`` from the traced ``curve`` (``None``: only ``first``); with
    angular momentum (``turn``) the target is the net turn per cycle (:mod:`pipeline.loops.turn`).
    ``start``: the start's clearance [rad], where it is known already."""
    chosen = choose_loop(arm, initial, first, curve, settings, turn, start)
    return chosen if isinstance(chosen, Selection) else finish(arm, chosen, settings, start)


def finish(arm: PlanarArm, chosen: Polish, settings: SearchSettings, start: float | None = None) -> Selection:
    """The selection of a chosen traced point: polished onto the set (Newton steps along ∇ζ), then checked."""
    zset = chosen.zset
    loop = zset.loop(zset.polish(chosen.x))
    return evaluate(arm, loop, chosen.mode, chosen.message, settings, turn=zset.turn, start=start)


def choose_loop(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    settings: SearchSettings,
    turn: NetTurn | None = None,
    start: float | None = None,
) -> Selection | Polish:
    """:func:`select_loop` up to the polish: the selection where it needs none (the first root, no loop,
    the optimal one), else the traced point to polish (:class:`Polish`)."""
    if settings.select == "optimal":
        return select_optimal(arm, initial, first, curve, settings, turn)
    if settings.select == "first" or curve is None:
        note = "" if settings.select == "first" else f" (select = {settings.select}: no traced set for this family)"
        return evaluate(
            arm,
            first.loop,
            "first",
            first.message + note,
            settings,
            zeta=first.zeta,
            check=first.check,
            outcome=first_outcome(first, settings),
            start=start,
        )
    assert isinstance(initial, EllipseLoop)
    points = curve.points
    described = (
        f"traced b/a ∈ [{curve.aspect[0]:g}, {curve.aspect[1]:g}] and all φ at area "
        f"{math.pi * curve.product:.5g} rad²: {len(curve.branches)} branches, {len(points)} loops"
    )
    usable = [p for p in points if _usable(p)]
    if not points:
        lo, hi = float(curve.scan_zeta.min()), float(curve.scan_zeta.max())
        return evaluate(
            arm,
            first.loop,
            settings.select,
            f"no loop of the ellipse family reaches ζ = {curve.target:g} "
            f"rad: at area {math.pi * curve.product:.5g} rad² its loops give ζ from {lo:.3g} to {hi:.3g} rad "
            f"(b/a in [{curve.aspect[0]:g}, {curve.aspect[1]:g}]); choose a search.target_zeta in that "
            "range or a larger loop",
            settings,
            zeta=first.zeta,
            check=first.check,
            outcome="no_root",
            start=start,
        )
    if not usable:
        top = max((p.clearance for p in points), default=0.0)
        return evaluate(
            arm,
            first.loop,
            settings.select,
            f"no loop of the ellipse family with ζ = {curve.target:g} rad "
            f"is clear of dynamic singularities and joint limits ({described}; best clearance "
            f"{top:.3g} rad)",
            settings,
            zeta=first.zeta,
            check=first.check,
            outcome="singular",
            start=start,
        )
    x0 = np.array([math.log(initial.a), initial.phi])
    safe = [p for p in usable if _safe(p, settings)]
    zset = ZetaSet(arm, initial, settings, turn)
    if settings.select == "safest" or not safe:
        best = max(usable, key=lambda p: p.clearance)
        return Polish(zset, best.x, settings.select, f"the safest of {described}")
    nearest = min(safe, key=lambda p: chart_distance(p.x, x0))
    branch = curve.branches[nearest.branch]
    k = branch.index(nearest)
    x = nearest.x
    for j in (k - 1, k + 1):  # an unsafe neighbour nearer the initial loop: the safe edge lies between
        if (
            0 <= j < len(branch)
            and not _safe(branch[j], settings)
            and chart_distance(branch[j].x, x0) < chart_distance(nearest.x, x0)
        ):
            x = _bisect_to_safe_edge(zset, nearest, branch[j], settings)
    return Polish(
        zset,
        x,
        "nearest",
        f"the loop nearest the initial one with clearance ≥ {settings.min_clearance:g} rad, of {described}",
    )


def ellipse_of(loop: PlaneLoop) -> EllipseLoop | None:
    """The Eq. (8) ellipse family's member with ``loop``'s start, plane and signed area (a circle), or
    None for a clockwise loop (Eq. 8's ellipses run counter-clockwise)."""
    if isinstance(loop, EllipseLoop):
        return loop
    if loop.area <= 0:
        return None
    radius = math.sqrt(loop.area / math.pi)
    return EllipseLoop(loop.start, loop.plane, radius, radius, 0.0)


def select_optimal(
    arm: PlanarArm,
    initial: PlaneLoop,
    first: LoopSearchResult,
    curve: ZetaCurve | None,
    settings: SearchSettings,
    turn: NetTurn | None = None,
) -> Selection:
    """``"optimal"``: the family's clearest loop with ζ = target (:mod:`pipeline.stages.optimal`), started
    from the clearer of the method's root and the safest traced ellipse of the same area."""
    family = initial.make_family()
    starts: list[PlaneLoop] = []
    if first.success and not first.check.crosses_singularity:
        starts.append(first.loop)
    best_ellipse = None
    usable = [p for p in (curve.points if curve is not None else []) if _usable(p)]
    if usable:
        best_ellipse = max(usable, key=lambda p: p.clearance)
        if isinstance(initial, EllipseLoop):
            starts.append(EllipseLoop(initial.start, initial.plane, best_ellipse.a, best_ellipse.b, best_ellipse.phi))
        elif isinstance(family, FourierFamily):  # the Fourier family holds Eq. (8)'s ellipses
            _, p = family.from_ellipse(
                initial.start, initial.plane, best_ellipse.a, best_ellipse.b, best_ellipse.phi, family.harmonics
            )
            starts.append(family.loop(p))
    if not starts:
        return evaluate(
            arm,
            first.loop,
            "optimal",
            "no loop with ζ = target clear of the singular set to start "
            "the optimization from (the method's root crosses it, and no traced ellipse is clear)",
            settings,
            zeta=first.zeta,
            check=first.check,
            outcome="singular" if first.success or (curve is not None and curve.points) else "no_root",
        )
    baseline = max(
        (evaluate(arm, loop, "optimal", "", settings, turn=turn) for loop in starts), key=lambda s: s.clearance
    )
    chosen, iterations, retries = baseline, 0, 0
    for bound in OPTIMAL_STEP_BOUNDS:  # a loop that crosses itself is not kept: try again closer to the start
        loop, its = optimal_loop(arm, baseline.loop, settings, family, bound, turn)
        iterations += its
        candidate = evaluate(arm, loop, "optimal", "", settings, turn=turn)
        if not loop.simple:
            retries += 1
            continue
        if (
            not candidate.check.crosses_singularity
            and candidate.check.within_limits
            and candidate.clearance >= baseline.clearance
            and abs(candidate.zeta - settings.target_zeta) <= settings.tolerance
        ):
            chosen = candidate  # else the optimization did not improve on its start
        break
    chosen.best_ellipse_clearance = best_ellipse.clearance if best_ellipse is not None else None
    gain = (
        ""
        if best_ellipse is None
        else f"; the safest Eq. (8) ellipse of this area keeps {best_ellipse.clearance:.3f} rad"
    )
    crossing = f" ({retries} optimum{'s' if retries > 1 else ''} that crossed itself set aside)" if retries else ""
    chosen.message = (
        f"the clearest simple {family.name} loop with ζ = {settings.target_zeta:g} rad found by SLSQP in "
        f"{iterations} iterations{crossing}: clearance {chosen.clearance:.3f} rad{gain}"
    )
    return chosen
