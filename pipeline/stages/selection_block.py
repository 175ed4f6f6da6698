r"""The selections of a block of starts finished together: polish, check, ζ by the surface integral.

A start whose selection is a traced point (:class:`~pipeline.stages.selection.Polish`) is finished
as :func:`~pipeline.stages.selection.finish` does it: Newton steps along ∇ζ while they shrink
|ζ − target| (:meth:`~pipeline.loops.ellipse_set.ZetaSet.polish`), then ζ and the check of the
polished loop. Here every step is one model call for all the block's starts still stepping, the
checks are one call (:func:`~pipeline.stages.search.check_loops`) and so is ζ by the surface
integral of F (:func:`~pipeline.loops.zeta.zeta_surfaces`). The numbers are those of one start at a time (tested).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..loops.ellipse_set import GRADIENT_NODES
from ..model.planar import PlanarArm
from ..plane_tables import PlaneTables
from ..results.search import Selection
from ..settings import SearchSettings
from .search import check_loops
from .search_block import answers, loop_zetas
from .selection import Polish, evaluate

POLISH_STEPS = 4  #: at most, as :meth:`~pipeline.loops.ellipse_set.ZetaSet.polish`


def polish_block(arm: PlanarArm, chosen: Sequence[Polish], steps: int = POLISH_STEPS) -> list[np.ndarray]:
    """:meth:`~pipeline.loops.ellipse_set.ZetaSet.polish` of every chosen point, in lockstep:
    x ← x − (ζ − target) ∇ζ / |∇ζ|² while |ζ − target| shrinks."""
    xs = [np.asarray(c.x, float) for c in chosen]
    residual = answers(arm, [(c.zset, ("zeta", x)) for c, x in zip(chosen, xs)])
    active = list(range(len(chosen)))
    for _ in range(steps):
        if not active:
            break
        grads = answers(arm, [(chosen[k].zset, ("gradient", xs[k])) for k in active], GRADIENT_NODES)
        new = [xs[k] - residual[k] * g / float(g @ g) for k, (_, g) in zip(active, grads)]
        new_residual = answers(arm, [(chosen[k].zset, ("zeta", x)) for k, x in zip(active, new)])
        still = []
        for k, x, r in zip(active, new, new_residual):
            if abs(r) < abs(residual[k]):
                xs[k], residual[k] = x, r
                still.append(k)
        active = still
    return xs


def finish_block(
    arm: PlanarArm,
    chosen: Sequence[Polish],
    settings: SearchSettings,
    starts: Sequence[float],
    *,
    tables: PlaneTables | None = None,
) -> list[Selection]:
    """:func:`~pipeline.stages.selection.finish` of chosen points of one plane (no angular momentum),
    with their starts' clearances [rad] (``tables``: the plane's, if the loops share one)."""
    if not chosen:
        return []
    loops = [c.zset.loop(x) for c, x in zip(chosen, polish_block(arm, chosen))]
    zetas = loop_zetas(arm, loops)
    checks = check_loops(arm, loops, tables)
    return [
        evaluate(arm, loop, settings, mode=c.mode, message=c.message, zeta=float(z), check=check, start=start)
        for c, loop, z, check, start in zip(chosen, loops, zetas, checks, starts)
    ]
