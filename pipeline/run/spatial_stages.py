"""The stages of an experiment on a spatial arm, from a validated spec: the loop search for the target net
rotation and the cycle simulation; the stages that need the planar model say so in one line and are skipped.

As :mod:`pipeline.run.stage_runs`: each returns a :class:`~pipeline.run.stage_runs.StageRun`; nothing here
records.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import NoLoopFound, SpecError
from ..model.spatial import SpatialArm
from ..results.rotation_search import RotationSearchStage
from ..results.simulation import SimulationStage
from ..stages.rotation_search import search_rotation, select_rotation, start_clearance, trace_curve
from ..stages.spatial_simulation import simulate_spatial_cycles
from .spec import Spec
from .stage_runs import StageRun

#: why each stage that needs the planar model does not run for a spatial arm, in one line
LATER = {
    "maps": "skipped: Fig. 2's maps are of a planar arm's scalar curvature over a joint plane",
    "tracking": "skipped: workspace tracking in 3-D does not run for a spatial arm yet",
    "robustness": "skipped: the plant and its correction on SO(3) do not run for a spatial arm yet",
    "mujoco": "skipped: MuJoCo's free-floating plant does not run for a spatial arm yet (simulation.engine = "
    '"kinematic" runs it)',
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
    traced = "" if curve is None else f"; traced {len(curve.points)} loops"
    if not selection.runnable:
        summary = f"loop search: {first}{traced} — {selection.summary}"
        return StageRun(stage, summary, NoLoopFound(selection.outcome, summary))
    return StageRun(
        stage,
        f"{first}{traced}; selected ({selection.mode}), net rotation {_vector(selection.rotation)} — "
        f"{selection.summary}",
    )


def stage_spatial_simulation(spec: Spec, arm: SpatialArm, initial: Any, loop: Any) -> StageRun:
    """Cycles of the initial and of the selected loop on the kinematic engine."""
    s = spec.simulation
    if s.engine != "kinematic":
        return StageRun(None, LATER["mujoco"])
    runs = [
        simulate_spatial_cycles(arm, lp, s, conditions=spec.conditions, name=name)
        for name, lp in (("initial", initial), ("converged", loop))
    ]
    return StageRun(
        SimulationStage(runs, s.cycles, s.period, s.engine),
        f"{s.cycles} cycles; "
        + "; ".join(
            f"{r.name}: rotation {r.rotation_drift_per_cycle:.3e} rad/cycle, x_E {r.ee_drift_per_cycle:.2e} m/cycle"
            for r in runs
        ),
    )
