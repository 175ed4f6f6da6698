"""The stages of an experiment, run in order on a validated spec, returning plain results.

This module computes; it records nothing. :mod:`pipeline.run.runner` hands each stage's
result to the recorders. A script can call :func:`run_stages` (or each stage function of
:mod:`pipeline.run.stage_runs`) directly.
"""

from __future__ import annotations

import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SpecError
from ..model.arm import Arm
from ..model.load import load_arm
from ..model.plant import perturb_urdf
from ..records.results_json import results_dict
from ..results import ArmSummary, StageResults
from ..results.maps import CurvatureMap
from ..results.robustness import RobustnessResult
from ..results.simulation import SimulationStage
from ..results.spatial_robustness import SpatialRobustnessResult
from ..results.tracking import TrackingStage
from ..stages.rotation_search import problem
from .spatial_stages import (
    LATER,
    stage_rotation_search,
    stage_spatial_robustness,
    stage_spatial_simulation,
    stage_spatial_tracking,
)
from .spec import Spec, check_against_arm, check_model
from .stage_runs import StageRun, stage_maps, stage_robustness, stage_search, stage_simulation, stage_tracking


@dataclass
class ExperimentResult:
    """Everything the stages produced; fields are filled as stages complete."""

    spec: Spec
    arm: Any  #: the model's :class:`~pipeline.model.planar.PlanarArm` or :class:`~pipeline.model.spatial.SpatialArm`
    initial_loop: Any
    maps: CurvatureMap | None = None
    search: Any = None  #: :class:`~pipeline.results.search.SearchStage` or the spatial ``RotationSearchStage``
    simulation: SimulationStage | None = None
    tracking: TrackingStage | None = None
    robustness: RobustnessResult | SpatialRobustnessResult | None = None
    plant: Any = None  #: the arm as it really is (``[plant]``, the model's kind), or None
    plant_urdf: bytes | None = None  #: the URDF the plant was loaded from (None without a plant)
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


def build(spec: Spec, arm: Arm | None = None) -> ExperimentResult:
    """Load the arm in the spec's model (and the plant, if the spec has one) and check the spec against them
    (no stage has run yet). A perturbed plant's URDF is written to a temporary folder; the runner keeps a copy.

    ``arm``: the spec's arm, already loaded from ``spec.urdf`` with ``spec.robot`` (a sweep's tasks share one)."""
    robot = spec.robot
    if arm is None:
        arm = load_arm(spec.urdf, robot.end_effectors, model=robot.model, locked=robot.locked, task=robot.task)
    check_against_arm(spec, arm.joint_names, arm.joint_limits.tolist())
    check_model(spec, arm.kind)
    initial = spec.initial_loop()
    if arm.kind == "spatial":
        try:  # the loop's equations and free parameters: known before any stage
            problem(arm, initial, spec.search, target=spec.search.target_rotation)  # type: ignore[arg-type]
        except ValueError as exc:
            raise SpecError(f"{spec.path}: {exc}") from None
    plant, plant_urdf = _plant(spec, arm)
    return ExperimentResult(spec, arm, initial, plant=plant, plant_urdf=plant_urdf)


def _plant(spec: Spec, arm: Arm) -> tuple[Arm | None, bytes | None]:
    """The arm as it really is (``[plant]``), in the model's kind: another URDF, the model's perturbed, or the
    model's own under full dynamics; None without a ``[plant]``. And its URDF's bytes (the file it was loaded
    from, which a perturbed plant's temporary folder does not keep: the folder is removed once it is loaded)."""
    robot, p = spec.robot, spec.plant

    def load(urdf: Path) -> Arm:
        return load_arm(urdf, robot.end_effectors, model=arm.kind, locked=robot.locked, task=robot.task)

    plant, text = None, None
    if spec.plant_urdf is not None:
        plant = load(spec.plant_urdf)
        text = spec.plant_urdf.read_bytes()
    elif p.perturbed:
        with tempfile.TemporaryDirectory(prefix="pipeline-plant-") as folder:
            out = Path(folder) / "plant.urdf"
            plant = load(
                perturb_urdf(spec.urdf, out, mass=p.mass, izz=p.izz, com=p.com, seed=p.seed, inertia=p.inertia)
            )
            text = out.read_bytes()
    elif p.engine == "mujoco":
        plant, text = arm, spec.urdf.read_bytes()  # the model's own arm, under full dynamics
    if plant is not None and plant.joint_names != arm.joint_names:
        raise SpecError(f"the plant's joints {plant.joint_names} are not the model's {arm.joint_names}")
    return plant, text


def _selected(res: ExperimentResult) -> Any:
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


def _planar(short: str, call: Callable[[ExperimentResult], StageRun]) -> Callable[[ExperimentResult], StageRun]:
    """A stage of the planar model: on a spatial arm its line says why it does not run (skipped, not failed)."""
    return lambda r: call(r) if r.arm.kind == "planar" else StageRun(None, LATER[short])


def _search(r: ExperimentResult) -> StageRun:
    if r.arm.kind == "planar":
        return stage_search(r.spec, r.arm, r.initial_loop)
    return stage_rotation_search(r.spec, r.arm, r.initial_loop)


def _simulation(r: ExperimentResult) -> StageRun:
    if r.arm.kind == "planar":
        return stage_simulation(r.spec, r.arm, r.initial_loop, _selected(r))
    return stage_spatial_simulation(r.spec, r.arm, r.initial_loop, _selected(r))


def _tracking(r: ExperimentResult) -> StageRun:
    if r.arm.kind == "planar":
        return stage_tracking(r.spec, r.arm, _selected(r))
    return stage_spatial_tracking(r.spec, r.arm, _selected(r))


def _robustness(r: ExperimentResult) -> StageRun:
    if r.arm.kind == "planar":
        return stage_robustness(r.spec, r.arm, r.plant, _selected(r))
    return stage_spatial_robustness(r.spec, r.arm, r.plant, _selected(r))


HEARTBEAT = 10.0  #: s between a long stage's "still running" lines

#: every stage, in order, each called on the inputs it needs and nothing else
STAGES: tuple[Stage, ...] = (
    Stage("maps", "maps", "maps", _planar("maps", lambda r: stage_maps(r.spec, r.arm))),
    Stage("search", "loop search", "search", _search),
    Stage("simulation", "cycle simulation", "simulation", _simulation),
    Stage("tracking", "workspace tracking", "tracking", _tracking),
    Stage("robustness", "robustness", "robustness", _robustness),
)


@contextmanager
def _still_running(say: Callable[[str], None] | None, label: str, every: float = HEARTBEAT) -> Iterator[None]:
    """While the block runs, ``say`` "label: still running after N s" every ``every`` seconds (from a thread
    that the block's end stops); nothing without ``say``."""
    if say is None:
        yield
        return
    done, start = threading.Event(), time.perf_counter()

    def beat() -> None:
        while not done.wait(every):
            say(f"      {label}: still running after {time.perf_counter() - start:.0f} s")

    thread = threading.Thread(target=beat, name="still-running", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def run_stages(
    res: ExperimentResult,
    after_stage: Callable[[Any], None] | None = None,
    progress: Callable[[str], None] = print,
    only: Sequence[str] | None = None,
    *,
    heartbeat: Callable[[str], None] | None = None,
) -> ExperimentResult:
    """Run every stage in order (or those named in ``only``), each result stored in ``res`` and handed to
    ``after_stage`` (for recording), also when it ends the run (a search with no loop, a C_W that could
    not be tracked): that stage's error is raised after its result is recorded. ``progress`` has each stage's
    line; ``heartbeat`` (the console only: not the records) a line every :data:`HEARTBEAT` s of a long stage."""
    stages = [s for s in STAGES if only is None or s.short in only]
    for k, stage in enumerate(stages, 1):
        start = time.perf_counter()
        try:
            with _still_running(heartbeat, f"[{k}/{len(stages)}] {stage.name}"):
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
