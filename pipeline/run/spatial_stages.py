"""The stages of an experiment on a spatial arm, from a validated spec: the loop search for the target net
rotation, the cycle simulation, workspace tracking in 3-D and the correction on SO(3); the maps, which need
the planar model, say so in one line and are skipped.

As :mod:`pipeline.run.stage_runs`: each returns a :class:`~pipeline.run.stage_runs.StageRun`; nothing here
records.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import NoLoopFound, SpecError, StageError
from ..model.spatial import SpatialArm
from ..motion.spatial_paths import SpatialCircle, SpatialLoopImage
from ..registry import ENGINES
from ..results.rotation_search import RotationSearchStage
from ..results.simulation import SimulationStage
from ..results.spatial_tracking import SpatialTrackingResult
from ..results.tracking import TrackingStage
from ..stages.rotation_search import search_rotation, select_rotation, start_clearance, trace_curve
from ..stages.spatial_robustness import spatial_robustness
from ..stages.spatial_simulation import base_pose, simulate_spatial_cycles
from ..stages.spatial_tracking import SpatialTask, track_spatial
from ..words import counted
from .spec import Spec
from .stage_runs import StageRun, plant_of

#: why each stage that needs the planar model does not run for a spatial arm, in one line
LATER = {
    "maps": "skipped: Fig. 2's maps are of a planar arm's scalar curvature over a joint plane",
}


def _vector(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.4e}" for x in v) + ") rad"


def stage_rotation_search(spec: Spec, arm: SpatialArm, initial: Any) -> StageRun:
    """The first root from ``initial`` toward ``search.target_rotation``, the traced set where the loops form
    a curve, the selection; no loop to run ends the run (``NoLoopFound``) after the record."""
    s = spec.search
    try:
        result, prob, root = search_rotation(arm, initial, s, target=s.target_rotation, joint_names=arm.joint_names)
    except ValueError as exc:
        raise SpecError(f"{spec.path}: {exc}") from None
    curve = trace_curve(arm, prob, root, s) if s.select in ("nearest", "safest") else None
    selection = select_rotation(prob, (result, root), curve, s, start=start_clearance(arm, initial))
    stage = RotationSearchStage(result, curve, selection)
    first = (
        f"gauss-newton: |log R*ᵀR_net| {result.iterates.zeta[0]:.4e} → {result.residual:.2e} rad in {result.nit} "
        f"steps, {result.nfev} net rotations ({result.equations} equations, {result.parameters} free parameters)"
    )
    traced = "" if curve is None else f"; traced {counted(len(curve.points), 'loop')}"
    if not selection.runnable:
        summary = f"loop search: {first}{traced} — {selection.summary}"
        return StageRun(stage, summary, NoLoopFound(selection.outcome, summary))
    return StageRun(
        stage,
        f"{first}{traced}; selected ({selection.mode}), net rotation {_vector(selection.rotation)} — "
        f"{selection.summary}",
    )


def stage_spatial_simulation(spec: Spec, arm: SpatialArm, initial: Any, loop: Any) -> StageRun:
    """Cycles of the initial and of the selected loop on ``simulation.engine``: the kinematic one, or MuJoCo's
    free-floating plant (:mod:`pipeline.stages.dynamics`)."""
    s = spec.simulation
    if s.engine == "kinematic":
        runs = [
            simulate_spatial_cycles(arm, lp, s, conditions=spec.conditions, name=name)
            for name, lp in (("initial", initial), ("converged", loop))
        ]
    else:
        plant = ENGINES[s.engine].build(arm, simulation=s, conditions=spec.conditions)
        base0 = base_pose(spec.conditions.base)
        runs = [plant(lp, base0, s.cycles, name) for name, lp in (("initial", initial), ("converged", loop))]
    return StageRun(
        SimulationStage(runs, s.cycles, s.period, s.engine),
        f"{s.cycles} cycles; "
        + "; ".join(
            f"{r.name}: rotation {r.rotation_drift_per_cycle:.3e} rad/cycle, x_E {r.ee_drift_per_cycle:.2e} m/cycle"
            for r in runs
        ),
    )


def stage_spatial_tracking(spec: Spec, arm: SpatialArm, loop: Any) -> StageRun:
    """C_W, the tool's 3-D image of the selected ``loop``, tracked (and by the pseudoinverse beside another law),
    and the circle in space (``tracking.circle_center``, ``tracking.circle_normal``)
    (:mod:`pipeline.stages.spatial_tracking`); a C_W that could not be tracked ends the run after its record."""
    if any(spec.search.target_rotation):
        return StageRun(
            None, "skipped: the loop turns the base by search.target_rotation, so the tool's image is not closed"
        )
    settings, base0, start = spec.tracking, base_pose(spec.conditions.base), np.asarray(spec.theta, float)
    tracked = SpatialTask.of(arm, settings).tracked
    image = SpatialLoopImage(arm, loop, settings.period, base0=base0, end_effector=tracked)
    law = spec.law_table
    c_w = track_spatial(arm, image, start, settings, base0=base0, name="C_W", law_table=law)
    compare = None
    if settings.law != "pseudoinverse":
        pinv = replace(settings, law="pseudoinverse")
        compare = track_spatial(arm, image, start, pinv, base0=base0, name="C_W_pseudoinverse")
    circle = None
    if settings.circle_center is not None:
        first = image.position(0.0)
        normal = settings.circle_normal or (0.0, 0.0, 1.0)
        offset = np.zeros(3)
        offset[: len(settings.circle_center)] = settings.circle_center  # two values: in the x-y plane
        path = SpatialCircle(first, first + offset, normal, settings.period)
        circle = track_spatial(arm, path, start, settings, base0=base0, name="circle", law_table=law)
    stage = TrackingStage(c_w, circle, compare)
    if not c_w.success:
        failure = f"workspace tracking of C_W failed: {c_w.message}"
        return StageRun(stage, failure, StageError(failure))
    runs = [t for t in (c_w, compare, circle) if t is not None]
    return StageRun(stage, f"{c_w.cycles} cycles in 3-D; " + "; ".join(_tracked(t) for t in runs))


def _tracked(t: SpatialTrackingResult) -> str:
    """One tracked path's part of the progress line."""
    if not t.cycles:
        return f"{t.name} ({t.law}): {t.message}"
    return (
        f"{t.name} ({t.law}): max error {t.max_tracking_error:.1e} m, last cycle's joints' drift "
        f"{t.joint_drift_per_cycle[-1]:.1e} rad, base rotation {t.rotation_drift_per_cycle:.1e} rad"
    )


def stage_spatial_robustness(spec: Spec, arm: SpatialArm, plant: Any, loop: Any) -> StageRun:
    """The model ``arm``'s ``loop`` on the ``plant``: open loop, then the correction on SO(3) and its hold
    (:mod:`pipeline.stages.spatial_robustness`); a correction that does not bring the base back ends the run after
    its record."""
    if plant is None:
        return StageRun(None, "skipped: the spec has no [plant]")
    if any(spec.search.target_rotation):
        return StageRun(
            None,
            "skipped: the correction drives a loop that brings the base back, and this spec's "
            "loop has a target rotation",
        )
    r = spatial_robustness(
        arm,
        loop,
        settings=spec.robustness,
        search=spec.search,
        plant=plant_of(spec, plant, robustness=True),
        base0=base_pose(spec.conditions.base),
        engine=spec.plant.engine,
    )
    opened = f"open loop on the plant: {r.open_loop.rotation_drift_per_cycle:.3e} rad/cycle"
    if not r.success:
        failure = f"robustness: {opened}; the correction on SO(3) {r.correction.summary}" + (
            f"; a held cycle turned the base by more than {r.tolerance:g} rad" if r.correction.done else ""
        )
        return StageRun(r, failure, StageError(failure))
    held = max((float(np.linalg.norm(c.rotation)) for c in r.hold), default=0.0)
    return StageRun(
        r,
        f"{opened}; corrected from the measured attitude: {r.correction.summary}; held {len(r.hold)} cycles, "
        f"the largest rotation {held:.1e} rad ({r.operation}, joints back within {max(r.closures):.1e} rad each cycle)",
    )
