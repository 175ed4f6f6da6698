r"""Which holonomic loop to run: the selection on the traced ζ = target set (``search.select``).

- ``"nearest"`` (default): the traced loop nearest the initial one in (ln a, φ) whose
  clearance is at least ``min_clearance`` [rad] and that stays inside the joint limits; the
  boundary of that safe part is found by bisection along the branch, so the selected loop keeps
  exactly the clearance asked for when the nearest safe loop lies there. If no traced loop keeps
  ``min_clearance``, the loop with the largest clearance that crosses no singularity, with a
  warning.
- ``"safest"``: the traced loop with the largest clearance.
- ``"first"``: the first root the search method reaches (the note's behaviour).

It fails (:class:`Selection` with ``success = False``) only when no loop of the family is clear of
the singular set and inside the limits; the message says what was searched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..loops.ellipse import EllipseLoop
from ..loops.family import BOUNDARY_SAMPLES, PlaneLoop
from ..loops.fourier import FourierFamily
from ..loops.zeta import zeta_line
from ..model.arm import FreeFloatingArm
from ..model.clearance import path_clearance
from ..settings import SearchSettings
from .curve import CurvePoint, ZetaCurve, ZetaSet, chart_distance
from .optimal import optimal_loop
from .search import LoopCheck, LoopSearchResult, check_loop

BISECTIONS = 12  #: halvings of the chord between the nearest safe traced loop and its unsafe neighbour


@dataclass
class Selection:
    """The loop the later stages run, and why."""

    mode: str  #: "nearest", "safest" or "first"
    success: bool
    message: str
    loop: PlaneLoop
    zeta: float  #: rad
    check: LoopCheck  #: with the loop's clearance [rad] and whether it keeps inside the joint limits
    warning: str | None = None
    best_ellipse_clearance: float | None = None  #: for "optimal": the safest Eq. (8) ellipse of the same area [rad]

    @property
    def clearance(self) -> float:
        return self.check.clearance

    def to_json(self) -> dict[str, Any]:
        return {
            "select": self.mode,
            "success": self.success,
            "message": self.message,
            "warning": self.warning,
            "best_ellipse_clearance": self.best_ellipse_clearance,
        }


def evaluate(
    arm: FreeFloatingArm,
    loop: PlaneLoop,
    mode: str,
    message: str,
    warning: str | None = None,
    zeta: float | None = None,
    success: bool = True,
    check: LoopCheck | None = None,
) -> Selection:
    """A :class:`Selection` of ``loop`` with its check (clearance, limits) on :data:`BOUNDARY_SAMPLES` samples
    (``zeta`` and ``check`` when they are known already, as for the search's own root)."""
    zeta = zeta_line(arm, loop) if zeta is None else zeta
    return Selection(mode, success, message, loop, zeta, check or check_loop(arm, loop), warning)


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
        ok = zset.arm.within_limits(theta) and path_clearance(zset.arm, theta, loop.plane) >= settings.min_clearance
        good, bad = (mid[0], bad) if ok else (good, mid[0])
    return good


def select_loop(
    arm: FreeFloatingArm, initial: PlaneLoop, first: LoopSearchResult, curve: ZetaCurve | None, settings: SearchSettings
) -> Selection:
    """Select the loop of ``settings.select`` from the traced ``curve`` (``None``: only ``first``)."""
    if settings.select == "optimal":
        return select_optimal(arm, initial, first, curve, settings)
    if settings.select == "first" or curve is None:
        note = "" if settings.select == "first" else f" (select = {settings.select}: no traced set for this family)"
        return evaluate(
            arm, first.loop, "first", first.message + note, zeta=first.zeta, success=first.success, check=first.check
        )
    assert isinstance(initial, EllipseLoop)
    points = curve.points
    described = (
        f"traced b/a ∈ [{curve.aspect[0]:g}, {curve.aspect[1]:g}] and all φ at area "
        f"{math.pi * curve.product:.5g} rad²: {len(curve.branches)} branches, {len(points)} loops"
    )
    usable = [p for p in points if _usable(p)]
    if not points and curve.scan_zeta.size:
        lo, hi = float(curve.scan_zeta.min()), float(curve.scan_zeta.max())
        return evaluate(
            arm,
            first.loop,
            settings.select,
            f"no loop of the ellipse family reaches ζ = {curve.target:g} "
            f"rad: at area {math.pi * curve.product:.5g} rad² its loops give ζ from {lo:.3g} to {hi:.3g} rad "
            f"(b/a in [{curve.aspect[0]:g}, {curve.aspect[1]:g}]); choose a search.target_zeta in that "
            "range or a larger loop",
            zeta=first.zeta,
            check=first.check,
            success=False,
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
            zeta=first.zeta,
            check=first.check,
            success=False,
        )
    x0 = np.array([math.log(initial.a), initial.phi])
    safe = [p for p in usable if _safe(p, settings)]
    zset = ZetaSet(arm, initial, settings)
    if settings.select == "safest" or not safe:
        best = max(usable, key=lambda p: p.clearance)
        warning = None
        if settings.select == "nearest":
            warning = (
                f"no traced loop keeps search.min_clearance = {settings.min_clearance:g} rad; the safest keeps "
                f"{best.clearance:.3g} rad"
            )
        loop = zset.loop(zset.polish(best.x))
        return evaluate(arm, loop, settings.select, f"the safest of {described}", warning)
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
    return evaluate(
        arm,
        zset.loop(zset.polish(x)),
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
    arm: FreeFloatingArm, initial: PlaneLoop, first: LoopSearchResult, curve: ZetaCurve | None, settings: SearchSettings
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
            zeta=first.zeta,
            check=first.check,
            success=False,
        )
    baseline = max((evaluate(arm, loop, "optimal", "") for loop in starts), key=lambda s: s.clearance)
    loop, iterations = optimal_loop(arm, baseline.loop, settings, family)
    chosen = evaluate(arm, loop, "optimal", "")
    if (
        chosen.check.crosses_singularity
        or not chosen.check.within_limits
        or chosen.clearance < baseline.clearance
        or abs(chosen.zeta - settings.target_zeta) > settings.tolerance
    ):
        chosen = baseline  # the optimization did not improve on its start
    chosen.best_ellipse_clearance = best_ellipse.clearance if best_ellipse is not None else None
    gain = (
        ""
        if best_ellipse is None
        else f"; the safest Eq. (8) ellipse of this area keeps {best_ellipse.clearance:.3f} rad"
    )
    chosen.message = (
        f"the clearest {family.name} loop with ζ = {settings.target_zeta:g} rad found by SLSQP in "
        f"{iterations} iterations: clearance {chosen.clearance:.3f} rad{gain}"
    )
    return chosen
