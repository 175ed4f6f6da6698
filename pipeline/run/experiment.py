"""The stages of an experiment, run in order on a validated spec, returning plain results.

This module computes; it records nothing. :mod:`pipeline.run.runner` hands each stage's
result to the recorders. A script can call :func:`run_stages` (or each stage function of
:mod:`pipeline.run.stage_runs`) directly.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SpecError
from ..loops.family import PlaneLoop
from ..model.planar import PlanarArm
from ..model.plant import perturb_urdf
from ..records.results_json import results_dict
from ..results import ArmSummary, StageResults
from ..results.maps import CurvatureMap
from ..results.robustness import RobustnessResult
from ..results.search import SearchStage
from ..results.simulation import SimulationStage
from ..results.tracking import TrackingStage
from .spec import Spec, check_against_arm
from .stage_runs import StageRun, stage_maps, stage_robustness, stage_search, stage_simulation, stage_tracking


@dataclass
class ExperimentResult:
    """Everything the stages produced; fields are filled as stages complete."""

    spec: Spec
    arm: PlanarArm
    initial_loop: PlaneLoop
    maps: CurvatureMap | None = None
    search: SearchStage | None = None
    simulation: SimulationStage | None = None
    tracking: TrackingStage | None = None
    robustness: RobustnessResult | None = None
    plant: PlanarArm | None = None  #: the arm as it really is (``[plant]``), or None
    durations: dict[str, float] = field(default_factory=dict)  #: wall seconds per stage

    def results(self, status: str, error: str | None) -> dict[str, Any]:
        """results.json of a run (or of a sweep task): the stages that ran, and the reference."""
        spec = self.spec
        extra = {} if spec.reference.zeta_initial is None else {"reference_zeta_initial": spec.reference.zeta_initial}
        return results_dict(status, error, spec.name, self.arm, stage_results=self.stage_results, extra=extra)

    def snapshot(self) -> StageResults:
        """Every stage's result as it stands, without the arm's model: what the figures read."""
        return StageResults(
            self.spec,
            self.initial_loop,
            self.maps,
            self.search,
            self.simulation,
            self.tracking,
            self.robustness,
            ArmSummary.of(self.arm),
        )

    @property
    def stage_results(self) -> list[Any]:
        """The results of the stages that completed, in order."""
        return [r for r in (self.maps, self.search, self.simulation, self.tracking, self.robustness) if r is not None]


def build(spec: Spec, arm: PlanarArm | None = None) -> ExperimentResult:
    """Load the arm (and the plant, if the spec has one) and check the spec against them (no stage
    has run yet). A perturbed plant's URDF is written to a temporary folder; the runner keeps a copy.

    ``arm``: the spec's arm, already loaded from ``spec.urdf`` with ``spec.robot.end_effector`` (a
    sweep's tasks share one)."""
    arm = arm if arm is not None else PlanarArm(spec.urdf, spec.robot.end_effectors)
    check_against_arm(spec, arm.joint_names, arm.joint_limits.tolist())
    plant = None
    if spec.plant_urdf is not None:
        plant = PlanarArm(spec.plant_urdf, spec.robot.end_effectors)
    elif spec.plant.perturbed:
        p = spec.plant
        folder = Path(tempfile.mkdtemp(prefix="pipeline-plant-"))
        plant = PlanarArm(
            perturb_urdf(spec.urdf, folder / "plant.urdf", mass=p.mass, izz=p.izz, com=p.com, seed=p.seed),
            spec.robot.end_effectors,
        )
    elif spec.plant.engine == "mujoco":
        plant = arm  # the model's own arm, under full dynamics
    if plant is not None and plant.joint_names != arm.joint_names:
        raise SpecError(f"the plant's joints {plant.joint_names} are not the model's {arm.joint_names}")
    return ExperimentResult(spec, arm, spec.initial_loop(), plant=plant)


def _selected(res: ExperimentResult) -> PlaneLoop:
    """The loop the stages after the search run (the search has run: the stages are in order)."""
    assert res.search is not None
    return res.search.loop


@dataclass(frozen=True)
class Stage:
    """One stage of an experiment: its short name (as in ``[sweep] stages``), its name, the
    :class:`ExperimentResult` field its result goes to, and its call on the explicit inputs it takes."""

    short: str
    name: str
    field: str
    call: Callable[[ExperimentResult], StageRun]


#: every stage, in order, each called on the inputs it needs and nothing else
STAGES: tuple[Stage, ...] = (
    Stage("maps", "maps", "maps", lambda r: stage_maps(r.spec, r.arm)),
    Stage("search", "loop search", "search", lambda r: stage_search(r.spec, r.arm, r.initial_loop)),
    Stage(
        "simulation",
        "cycle simulation",
        "simulation",
        lambda r: stage_simulation(r.spec, r.arm, r.initial_loop, _selected(r)),
    ),
    Stage("tracking", "workspace tracking", "tracking", lambda r: stage_tracking(r.spec, r.arm, _selected(r))),
    Stage("robustness", "robustness", "robustness", lambda r: stage_robustness(r.spec, r.arm, r.plant, _selected(r))),
)


def run_stages(
    res: ExperimentResult,
    after_stage: Callable[[Any], None] | None = None,
    progress: Callable[[str], None] = print,
    only: Sequence[str] | None = None,
) -> ExperimentResult:
    """Run every stage in order (or those named in ``only``), each result stored in ``res`` and handed to
    ``after_stage`` (for recording), also when it ends the run (a search with no loop, a C_W that could
    not be tracked): that stage's error is raised after its result is recorded."""
    stages = [s for s in STAGES if only is None or s.short in only]
    for k, stage in enumerate(stages, 1):
        start = time.perf_counter()
        try:
            out = stage.call(res)
        finally:
            res.durations[stage.name] = time.perf_counter() - start
        if out.result is not None:
            setattr(res, stage.field, out.result)
            if after_stage is not None:
                after_stage(out.result)
        if out.failure is not None:
            raise out.failure
        progress(f"[{k}/{len(stages)}] {stage.name}: {out.summary} ({res.durations[stage.name]:.2f} s)")
    return res
