"""Each stage of an experiment on a validated spec: its inputs taken from the spec, its result, its line.

A stage function returns a :class:`StageRun`: the stage's result (None where it was skipped), its line
for the progress output, and the error that ends the run after the result is recorded. This module
computes; it records nothing (:mod:`pipeline.run.experiment` runs the stages in order).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import NoLoopFound, PipelineError, StageError
from ..loops import FAMILIES, TRACED_SETS
from ..loops.family import PlaneLoop
from ..loops.turn import NetTurn, net_zeta
from ..loops.zeta import zeta_line, zeta_surface
from ..model.planar import PlanarArm
from ..motion.workspace_paths import Circle, LoopImage
from ..registry import ENGINES
from ..results.search import LoopSearchResult, ReferenceLoop, Searched, SearchStage, Selection
from ..results.simulation import SimulationStage
from ..results.tracking import TrackingResult, TrackingStage
from ..settings import SearchSettings
from ..stages.maps import curvature_map
from ..stages.plants import Plant
from ..stages.robustness import robustness
from ..stages.search import check_loop, search_loop
from ..stages.selection import select_loop
from ..stages.tracking import TrackedEndEffectors, start_on_path, track
from ..words import counted
from .spec import Spec

ROBUSTNESS_SAMPLES = 40  #: samples per cycle of the plant's motions in the robustness stage


@dataclass(frozen=True)
class StageRun:
    """What a stage function returns: its result (None where the stage was skipped), its line for the
    progress output, and the error that ends the run after this result is recorded (None: go on)."""

    result: Any | None
    summary: str
    failure: PipelineError | None = None


def stage_maps(spec: Spec, arm: PlanarArm) -> StageRun:
    """F and the singularity margin over the loop's joint plane."""
    maps = curvature_map(arm, spec.theta, spec.plane, spec.maps)
    grid = spec.maps.grid
    return StageRun(
        maps,
        f"F and the singularity margin on {grid}×{grid}: {counted(len(maps.curvature_zero), 'line')} F = 0, "
        f"{counted(len(maps.singular_set), 'line')} det J_G = 0",
    )


def net_turn(spec: Spec, arm: PlanarArm) -> NetTurn | None:
    """The dynamic part of the base's turn with the spec's angular momentum (None at zero momentum)."""
    return NetTurn.of(arm, spec.conditions)


def traced_set(s: SearchSettings, initial: PlaneLoop) -> tuple[Any, PlaneLoop] | None:
    """The traced ζ = target set the search stage needs, and the member of its family it is traced through:
    the initial family's own (:data:`~pipeline.loops.TRACED_SETS`) for the nearest and safest selections;
    for the optimal one, that or the set of a family with a member of the initial loop's area (its seeds).
    None where the stage traces none."""
    if s.select == "first":
        return None
    own = TRACED_SETS.get(initial.family)
    if own is not None and own.member(initial) is initial:
        return own, initial
    if s.select != "optimal":
        return None
    for name in TRACED_SETS:
        member = TRACED_SETS[name].member(initial)
        if member is not None:
            return TRACED_SETS[name], member
    return None


def plant_of(spec: Spec, arm: PlanarArm, *, robustness: bool = False) -> Plant:
    """What runs the cycles of ``arm`` (:data:`~pipeline.registry.ENGINES`): for the cycle simulation,
    ``simulation.engine`` on an ideal arm; for the robustness stage, ``plant.engine`` with the plant's
    imperfections, :data:`ROBUSTNESS_SAMPLES` samples a cycle."""
    if not robustness:
        return ENGINES[spec.simulation.engine].build(arm, simulation=spec.simulation, conditions=spec.conditions)
    simulation = replace(spec.simulation, samples_per_cycle=ROBUSTNESS_SAMPLES, integrator="quadrature")
    return ENGINES[spec.plant.engine].build(arm, simulation=simulation, conditions=spec.conditions, plant=spec.plant)


def reference_loop(spec: Spec, arm: PlanarArm, turn: NetTurn | None) -> ReferenceLoop | None:
    """The published holonomic ellipse of ``[reference]`` (Eq. 8), evaluated on this arm, or None."""
    if spec.reference.loop is None:
        return None
    loop = FAMILIES["ellipse"](spec.theta, spec.plane).loop(np.array(spec.reference.loop))
    net = net_zeta(arm, loop, turn) if turn is not None else None
    return ReferenceLoop(loop, zeta_line(arm, loop), check_loop(arm, loop), net)


def stage_search(spec: Spec, arm: PlanarArm, initial_loop: PlaneLoop, searched: Searched | None = None) -> StageRun:
    """The first root from ``initial_loop``, the other method for comparison, the traced ζ = target set
    and the selected loop; a search with no loop to run ends the run (``NoLoopFound``) after its record.

    ``searched``: the first root, the traced set and the start's clearance, and maybe the selection and
    its ζ by the surface integral, already computed for this spec (a block of an atlas's starts searched
    together, :mod:`pipeline.sweep.block`); the rest of the stage is the same."""
    s, turn = spec.search, net_turn(spec, arm)
    result = search_loop(arm, initial_loop, s, turn=turn) if searched is None else searched.first
    alternative, skipped = None, None
    if s.compare:
        other = replace(s, method="steepest-descent" if s.method == "newton" else "newton", max_iterations=None)
        skipped = comparison_too_large(other, initial_loop)
        if skipped is None:
            alternative = search_loop(arm, initial_loop, other, turn=turn)
    stage = SearchStage(result, alternative, reference_loop(spec, arm, turn), None, alternative_skipped=skipped)
    try:
        stage.curve, stage.selection = _selection(spec, arm, initial_loop, result, searched=searched, turn=turn)
    except PipelineError as exc:  # the first root is a result even when what follows it fails
        return StageRun(stage, str(exc), exc)
    selection = stage.selection
    if turn is not None:  # the selection drove the net turn to the target: ζ is the line integral alone
        net = selection.zeta
        stage.selection = selection = replace(selection, zeta=zeta_line(arm, selection.loop), net_turn=net)
    if not selection.runnable:
        summary = f"loop search: {selection.summary}"
        return StageRun(stage, summary, NoLoopFound(selection.outcome, summary))
    known = None if searched is None else searched.zeta_surface
    stage.zeta_surface = zeta_surface(arm, selection.loop) if known is None else known
    return StageRun(stage, _search_line(stage, result, selection, s))


#: ζ evaluations the comparison's steepest descent may need (its cap × the 2k + 1 of a central-difference
#: step on k chart coordinates): about 10 s at the note's loops' 50 µs each
MAX_COMPARISON_EVALUATIONS = 200_000


def comparison_too_large(settings: SearchSettings, loop: PlaneLoop) -> str | None:
    """Why the comparison search is not run, in words, where steepest descent by central differences
    could take more than :data:`MAX_COMPARISON_EVALUATIONS` ζ evaluations; None where it runs."""
    if settings.method != "steepest-descent":
        return None
    k = len(loop.params) - 1  # the constant-area chart's coordinates
    needed = settings.iteration_cap * (2 * k + 1)
    if needed <= MAX_COMPARISON_EVALUATIONS:
        return None
    return (
        f"steepest descent by central differences on {k} chart coordinates could take {needed} ζ evaluations "
        f"(at most {MAX_COMPARISON_EVALUATIONS}); set search.compare = false, or compare on fewer harmonics"
    )


def _selection(
    spec: Spec,
    arm: PlanarArm,
    initial: PlaneLoop,
    result: LoopSearchResult,
    *,
    searched: Searched | None,
    turn: NetTurn | None,
) -> tuple[Any, Selection]:
    """The traced set (None where the stage traces none) and the selected loop."""
    s = spec.search
    if searched is not None:
        if searched.selection is not None:
            return searched.curve, searched.selection
        curve = searched.curve
    else:
        traced = traced_set(s, initial)
        curve = None
        if traced is not None:
            tracer, member = traced
            seeds = [result.loop] if result.success and member is initial else []
            curve = tracer.trace(arm, member, s, seeds, turn=turn)
    start = None if searched is None else searched.start_clearance
    return curve, select_loop(arm, initial, result, curve, settings=s, turn=turn, start=start)


def _search_line(stage: SearchStage, result: LoopSearchResult, selection: Selection, s: SearchSettings) -> str:
    """The search stage's progress line: the first root, the traced set, the selection and its outcome."""
    loop = selection.loop
    named = ", ".join(f"{k} = {v:.5f}" for k, v in loop.describe().items() if isinstance(v, float))
    first = (
        f"{result.method}: ζ {result.initial_zeta:.4e} → {result.zeta:.2e} rad in {result.nit} "
        f"iterations, {result.nfev} ζ evaluations"
    )
    curve = stage.curve
    traced = (
        ""
        if curve is None
        else f"; traced {counted(len(curve.points), 'loop')} on {counted(len(curve.branches), 'branch')}"
    )
    fallback = (
        f" (select = {s.select}: the {loop.family} family has no traced set to choose on)"
        if selection.mode == "first" and s.select not in ("first", "optimal")
        else ""
    )
    return (
        f"{first}{traced}; selected ({selection.mode}) {loop.family} "
        + (named if named else f"with area {loop.area:.6f} rad²")
        + f"{fallback} — {selection.summary}"
    )


def stage_simulation(spec: Spec, arm: PlanarArm, initial_loop: PlaneLoop, loop: PlaneLoop) -> StageRun:
    """Cycles of the initial loop and of the selected ``loop``, by the spec's engine."""
    s = spec.simulation
    plant = plant_of(spec, arm)
    runs = [plant(loop, spec.base, s.cycles, name) for name, loop in (("initial", initial_loop), ("converged", loop))]
    engine = {"kinematic": "", "mujoco": " in MuJoCo"}.get(s.engine, f" on the {s.engine} engine")
    return StageRun(
        SimulationStage(runs, s.cycles, s.period, s.engine),
        f"{s.cycles} cycles{engine}; "
        + "; ".join(
            f"{r.name}: Δθ0 {r.theta0_drift_per_cycle:.3e} rad/cycle, x_E {r.ee_drift_per_cycle:.2e} m/cycle"
            + (f", max |θ − θ_d| {r.max_joint_error:.1e} rad" if r.max_joint_error is not None else "")
            for r in runs
        ),
    )


def stage_tracking(spec: Spec, arm: PlanarArm, loop: PlaneLoop) -> StageRun:
    """C_W, the image of the selected ``loop``, tracked (and the pseudoinverse beside another law, and the
    circle); a C_W that could not be tracked ends the run after its record."""
    skipped = _tracking_skipped(spec)
    if skipped is not None:
        return StageRun(None, skipped)
    settings, conditions = spec.tracking, spec.conditions
    tracked = TrackedEndEffectors.of(arm, settings).tracked
    image = LoopImage(arm, loop, settings.period, conditions=conditions, end_effector=tracked)
    start = np.asarray(spec.theta, float)
    if settings.start_offset is not None:
        try:
            offset = np.asarray(settings.start_offset)
            held = np.flatnonzero(offset)
            start = start_on_path(arm, image, start + offset, spec.base, held=held, end_effector=tracked)
        except ValueError as exc:
            raise StageError(str(exc)) from None
    law = spec.law_table
    c_w = track(arm, image, start, settings, conditions=conditions, name="C_W", law_table=law)
    compare = None
    if settings.law != "pseudoinverse":
        pinv = replace(settings, law="pseudoinverse")
        compare = track(arm, image, start, pinv, conditions=conditions, name="C_W_pseudoinverse")
    circle = None
    if settings.circle_center is not None:
        first = image.position(0.0)
        path = Circle(first, first + np.asarray(settings.circle_center), settings.period)
        circle = track(arm, path, start, settings, conditions=conditions, name="circle", law_table=law)
    moved = None if settings.start_offset is None else tuple(float(x) for x in start)
    stage = TrackingStage(c_w, circle, compare, moved)
    if not c_w.success:
        failure = f"workspace tracking of C_W failed: {c_w.message}"
        return StageRun(stage, failure, StageError(failure))
    return StageRun(stage, _tracking_line(c_w, compare, circle))


def _tracking_skipped(spec: Spec) -> str | None:
    """Why the tracking stage does not run for ``spec`` (None: it runs)."""
    if spec.search.target_zeta != 0:
        return (
            f"skipped: the loop turns the base by ζ = {spec.search.target_zeta:g} rad per cycle, so its "
            "end-effector image is not a closed path to track"
        )
    if spec.start.momentum and spec.tracking.period != spec.simulation.period:
        return (
            f"skipped: with angular momentum the loop closes at the timing it was found for (simulation.period "
            f"= {spec.simulation.period:g} s), and tracking.period is {spec.tracking.period:g} s"
        )
    return None


def _tracking_line(c_w: TrackingResult, compare: TrackingResult | None, circle: TrackingResult | None) -> str:
    """The tracking stage's progress line."""
    text = (
        f"C_W ({c_w.law}) for {c_w.cycles} cycles: max |Δθ| {np.max(np.abs(c_w.joint_drift)):.2e} rad, "
        f"max error {c_w.max_tracking_error:.2e} m"
    )
    if c_w.correction is not None:
        text += f"; {c_w.correction.summary}"
    if compare is not None and compare.success and compare.cycles:
        text += f"; pseudoinverse: last cycle's Δθ0 {compare.theta0_change_per_cycle[-1]:.2e} rad"
    if circle is not None:
        text += (
            f"; circle: max |Δθ| {np.max(np.abs(circle.joint_drift)):.2e} rad"
            if circle.success
            else f"; circle: {circle.message}"
        )
    return text


def stage_robustness(spec: Spec, arm: PlanarArm, plant: PlanarArm | None, loop: PlaneLoop) -> StageRun:
    """The model ``arm``'s ``loop`` on the ``plant``: open loop, C_W tracked, and the correction; a correction
    that does not make the loop holonomic on the plant ends the run after its record."""
    if plant is None:
        return StageRun(None, "skipped: the spec has no [plant]")
    if spec.search.target_zeta != 0:
        return StageRun(None, "skipped: the correction drives a holonomic loop, and this spec's loop has a target ζ")
    r = robustness(
        arm,
        plant,
        loop,
        spec.theta,
        settings=spec.robustness,
        plant=plant_of(spec, plant, robustness=True),
        conditions=spec.conditions,
        samples_per_cycle=ROBUSTNESS_SAMPLES,
        engine=spec.plant.engine,
    )
    if not r.success:
        if r.holonomic_cycles is None:
            why = (
                f"the correction did not reach |Δθ0| ≤ {r.tolerance:g} rad per cycle in "
                f"{len(r.cycles)} cycles (last {r.cycles[-1].theta0_change:.3e} rad)"
            )
        elif not r.correction.done:
            why = f"the correction {r.correction.summary}"
        else:
            why = f"the corrected loop did not hold: a held cycle turned the base by {r.hold_drift:.3e} rad "
            why += f"(tolerance {r.tolerance:g})"
        failure = f"robustness: {why}"
        return StageRun(r, failure, StageError(failure))
    tracked = (
        f"C_W on the plant with the model's J_G⁺: {r.tracking.message}"
        if r.tracking.stop is not None
        else f"C_W on the plant: max |Δθ| {np.max(np.abs(r.tracking.joint_drift)) / r.tracking.cycles:.2e} rad/cycle"
    )
    return StageRun(
        r,
        f"{tracked}; "
        f"open loop on the plant: Δθ0 {r.open_loop.theta0_drift_per_cycle:.3e} rad/cycle; corrected from the "
        f"measured attitude in {r.holonomic_cycles} cycles to {r.theta0_drift_per_cycle:.1e} rad/cycle, "
        f"attitude back after {r.correction.reoriented_cycle}"
        + (f", held {len(r.hold)} cycles at |Δθ0| ≤ {r.hold_drift:.1e} rad" if r.hold_drift is not None else "")
        + f"; attitude error {r.final_attitude_error:.1e} rad after {len(r.cycles)} cycles ({r.operation}, joints "
        f"back within {max(r.closures):.1e} rad each cycle)",
    )
