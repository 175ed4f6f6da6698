"""A block of an atlas's tasks searched together: the same rows as one by one, for less.

An atlas task runs the loop search alone (``[sweep] stages = ["search"]``): the first root by
``newton`` and the ζ = target set at the scan's crossings (``search.trace = "scan"``). Tasks
that differ only in their start (and in nothing the search reads) are searched as one block
(:func:`~pipeline.stages.search_block.search_block`,
the traced set's ``trace_block``): every Newton step, regula falsi iteration and
clearance of the block is one batched model call instead of one per start. Each task's row is then
made exactly as :func:`~pipeline.sweep.task.task_row` makes it (selection, summary, results), so a
block's rows equal the one-by-one rows (tested, and compared side by side by the bench).

Any other sweep, or a block whose search raises, runs task by task.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import PipelineError
from ..loops import TRACED_SETS
from ..loops.family import PlaneLoop
from ..loops.zeta import zeta_surfaces
from ..plane_tables import shared_tables
from ..results.search import Searched
from ..run.spec import Spec
from ..run.stage_runs import traced_set
from ..stages.search_block import search_block
from ..stages.selection import Polish, choose_loop, start_clearances
from ..stages.selection_block import finish_block
from .task import task_arm, task_row

#: the stages a block runs: the loop search alone
BLOCK_STAGES = ("search",)
#: starts searched together at most: a block of 256 takes 6–15 % longer per start than four of 64
#: (its arrays no longer fit the cache); a Dask batch of more tasks runs as several blocks
BLOCK_SIZE = 64


def blockable(spec: Spec, stages: Sequence[str], initial: PlaneLoop | None = None) -> bool:
    """Whether a task of ``spec`` (its initial loop ``initial``, if made already) can be searched in a
    block: the search stage alone, ``newton``, ``trace = "scan"`` (or the first root alone), no second
    method, no angular momentum, and an initial loop of a family whose traced set traces blocks
    (:data:`~pipeline.loops.TRACED_SETS`) and whose parameters' derivatives come for many loops at once."""
    s = spec.search
    if tuple(stages) != BLOCK_STAGES or s.method != "newton" or s.compare or spec.start.momentum:
        return False
    if s.select not in ("nearest", "safest", "first"):
        return False
    loop = initial if initial is not None else spec.initial_loop()
    tracer = TRACED_SETS.get(loop.family)
    if tracer is None or tracer.member(loop) is not loop:
        return False
    if not hasattr(loop.make_family(), "parameter_derivatives_many"):
        return False
    return traced_set(s, loop) is None or s.trace == "scan"


def _key(spec: Spec, initial: PlaneLoop) -> tuple[Any, ...]:
    """What the tasks of one block share: the arm, the plane, the search settings, the area."""
    return (spec.urdf, spec.robot.end_effectors, spec.plane, spec.search, round(initial.area, 15))


def block_rows(specs: Sequence[Spec], stages: Sequence[str]) -> list[dict[str, Any]] | None:
    """The rows of ``specs`` (tasks of one sweep), the tasks that share an arm, plane, search settings
    and area (:func:`_key`) searched in blocks of at most :data:`BLOCK_SIZE`; None where they cannot
    be (:func:`blockable`)."""
    try:
        initials = [spec.initial_loop() for spec in specs]
        if not specs or not all(blockable(s, stages, i) for s, i in zip(specs, initials)):
            return None
        groups: dict[tuple[Any, ...], list[int]] = {}
        for k, (spec, initial) in enumerate(zip(specs, initials)):
            groups.setdefault(_key(spec, initial), []).append(k)
    except (PipelineError, OSError):  # a spec the tasks themselves will say is wrong
        return None
    rows: list[dict[str, Any]] = [{} for _ in specs]
    for group in groups.values():
        for first in range(0, len(group), BLOCK_SIZE):
            members = group[first : first + BLOCK_SIZE]
            block = [specs[k] for k in members]
            got = _block(block, [initials[k] for k in members], stages)
            for k, row in zip(members, got if got is not None else [task_row(spec, stages) for spec in block]):
                rows[k] = row
    return rows


def _block(specs: Sequence[Spec], initials: Sequence[PlaneLoop], stages: Sequence[str]) -> list[dict[str, Any]] | None:
    """The rows of tasks of one key (their initial loops ``initials``) searched together; None if the
    block's search raises (each task then runs on its own and says what it is)."""
    try:
        arm = task_arm(specs[0])
        settings = specs[0].search
        tables = shared_tables(arm, [initial.start for initial in initials], initials[0].plane)
        firsts = search_block(arm, initials, settings, tables)
        traced = traced_set(settings, initials[0])
        curves = traced[0].trace_block(arm, initials, settings, tables) if traced else [None] * len(specs)
        clearances = start_clearances(arm, np.array([spec.theta for spec in specs], float), specs[0].plane)
        selections, surfaces = _selections(
            arm, initials, firsts, curves, clearances=clearances, settings=settings, tables=tables
        )
    except Exception:  # a start that raises: every task on its own, so that each says what it is
        return None
    return [
        task_row(spec, stages, Searched(first, curve, clearance, selection, surface), arm)
        for spec, first, curve, clearance, selection, surface in zip(
            specs, firsts, curves, clearances, selections, surfaces
        )
    ]


def _selections(
    arm: Any,
    initials: Sequence[PlaneLoop],
    firsts: Sequence[Any],
    curves: Sequence[Any],
    *,
    clearances: Sequence[float],
    settings: Any,
    tables: Any,
) -> tuple[list[Any], list[float | None]]:
    """Each start's selection (None where choosing raises: the task's own stage then says why) and ζ
    of its selected loop by the surface integral (None where it has no loop to run), the polishes,
    checks and surface integrals of the block's starts made together
    (:mod:`pipeline.stages.selection_block`)."""
    chosen: list[Any] = []
    for initial, first, curve, start in zip(initials, firsts, curves, clearances):
        try:
            chosen.append(choose_loop(arm, initial, first, curve, settings=settings, start=start))
        except PipelineError:
            chosen.append(None)
    polish = [k for k, c in enumerate(chosen) if isinstance(c, Polish)]
    finished = finish_block(arm, [chosen[k] for k in polish], settings, [clearances[k] for k in polish], tables=tables)
    for k, selection in zip(polish, finished):
        chosen[k] = selection
    runnable = [k for k, c in enumerate(chosen) if c is not None and c.runnable]
    surfaces: list[float | None] = [None] * len(chosen)
    for k, value in zip(runnable, zeta_surfaces(arm, [chosen[k].loop for k in runnable])):
        surfaces[k] = value
    return chosen, surfaces
