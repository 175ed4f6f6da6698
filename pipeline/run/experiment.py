"""The stages of an experiment, run in order on a validated spec, returning plain results.

This module computes; it records nothing. :mod:`pipeline.run.runner` hands each stage's
result to the recorders. A script can call :func:`run_stages` (or each stage function) directly.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import NoLoopFound, PipelineError, SpecError, StageError
from ..loops.ellipse import EllipseLoop
from ..loops.ellipse_set import trace_zeta_curve
from ..loops.family import PlaneLoop
from ..loops.turn import NetTurn, net_zeta
from ..loops.zeta import zeta_line, zeta_surface
from ..model.planar import PlanarArm
from ..model.plant import perturb_urdf
from ..motion.workspace_paths import Circle, LoopImage
from ..records.results_json import results_dict
from ..results import StageResults
from ..results.maps import CurvatureMap
from ..results.robustness import RobustnessResult
from ..results.search import ReferenceLoop, Searched, SearchStage
from ..results.simulation import SimulationStage
from ..results.tracking import TrackingStage
from ..settings import SearchSettings
from ..stages.maps import curvature_map
from ..stages.robustness import kinematic_plant, robustness
from ..stages.search import check_loop, search_loop
from ..stages.selection import ellipse_of, select_loop
from ..stages.simulation import simulate_cycles
from ..stages.tracking import TrackedEndEffectors, start_on_path, track
from .spec import Spec, check_against_arm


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
        return results_dict(status, error, spec.name, self.arm, self.stage_results, extra)

    def snapshot(self) -> StageResults:
        """Every stage's result as it stands, without the arm's model: what the figures read."""
        return StageResults(
            self.spec, self.initial_loop, self.maps, self.search, self.simulation, self.tracking, self.robustness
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
            perturb_urdf(spec.urdf, folder / "plant.urdf", p.mass, p.izz, p.com, p.seed), spec.robot.end_effectors
        )
    elif spec.plant.engine == "mujoco":
        plant = arm  # the model's own arm, under full dynamics
    if plant is not None and plant.joint_names != arm.joint_names:
        raise SpecError(f"the plant's joints {plant.joint_names} are not the model's {arm.joint_names}")
    return ExperimentResult(spec, arm, spec.initial_loop(), plant=plant)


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
        f"F and the singularity margin on {grid}×{grid}: {len(maps.curvature_zero)} lines F = 0, "
        f"{len(maps.singular_set)} lines det J_G = 0",
    )


def net_turn(spec: Spec, arm: PlanarArm) -> NetTurn | None:
    """The dynamic part of the base's turn with the spec's angular momentum (None at zero momentum)."""
    return NetTurn(arm, spec.start.momentum, spec.simulation.period) if spec.start.momentum else None


def traces(s: SearchSettings, initial_loop: PlaneLoop) -> bool:
    """Whether the search stage traces the ζ = target set: for the optimal selection, or for the
    nearest or safest one from an initial ellipse."""
    ellipse = ellipse_of(initial_loop)
    return ellipse is not None and (s.select == "optimal" or (s.select != "first" and ellipse is initial_loop))


def stage_search(
    spec: Spec,
    arm: PlanarArm,
    initial_loop: PlaneLoop,
    searched: Searched | None = None,
) -> StageRun:
    """The first root from ``initial_loop``, the other method for comparison, the traced ζ = target set
    and the selected loop; a search with no loop to run ends the run (``NoLoopFound``) after its record.

    ``searched``: the first root, the traced set and the start's clearance, and maybe the selection and
    its ζ by the surface integral, already computed for this spec (a block of an atlas's starts searched
    together, :mod:`pipeline.sweep.block`); the rest of the stage is the same."""
    s = spec.search
    turn = net_turn(spec, arm)
    result = search_loop(arm, initial_loop, s, turn=turn) if searched is None else searched.first
    alternative = None
    if s.compare:
        other = "steepest-descent" if s.method == "newton" else "newton"
        alternative = search_loop(arm, initial_loop, replace(s, method=other, max_iterations=None), turn=turn)
    reference = None
    if spec.reference.loop is not None:
        a, b, phi = spec.reference.loop
        loop = EllipseLoop(spec.theta, spec.plane, a, b, phi)
        net = net_zeta(arm, loop, turn) if turn is not None else None
        reference = ReferenceLoop(loop, zeta_line(arm, loop), check_loop(arm, loop), net)
    stage = SearchStage(result, alternative, reference, None)
    try:
        ellipse = ellipse_of(initial_loop)
        if searched is not None:
            stage.curve = searched.curve
        elif traces(s, initial_loop):
            assert ellipse is not None
            seeds = [result.loop] if result.success and ellipse is initial_loop else []
            stage.curve = trace_zeta_curve(arm, ellipse, s, seeds, turn)
        start = None if searched is None else searched.start_clearance
        selection = stage.selection = (
            searched.selection
            if searched is not None and searched.selection is not None
            else select_loop(arm, initial_loop, result, stage.curve, s, turn, start)
        )
    except PipelineError as exc:  # the first root is a result even when what follows it fails
        return StageRun(stage, str(exc), exc)
    if not selection.runnable:
        summary = f"loop search: {selection.summary}"
        return StageRun(stage, summary, NoLoopFound(selection.outcome, summary))
    known = None if searched is None else searched.zeta_surface
    stage.zeta_surface = zeta_surface(arm, selection.loop) if known is None else known
    named = ", ".join(f"{k} = {v:.5f}" for k, v in selection.loop.describe().items() if isinstance(v, float))
    first = (
        f"{result.method}: ζ {result.initial_zeta:.4e} → {result.zeta:.2e} rad in {result.nit} "
        f"iterations, {result.nfev} ζ evaluations"
    )
    traced = (
        ""
        if stage.curve is None
        else f"; traced {len(stage.curve.points)} loops on {len(stage.curve.branches)} branches"
    )
    text = (
        f"{first}{traced}; selected ({selection.mode}) {selection.loop.family} "
        + (named if named else f"with area {selection.loop.area:.6f} rad²")
        + f" — {selection.summary}"
    )
    return StageRun(stage, text)


def stage_simulation(spec: Spec, arm: PlanarArm, initial_loop: PlaneLoop, loop: PlaneLoop) -> StageRun:
    """Cycles of the initial loop and of the selected ``loop``, by the spec's engine."""
    s = spec.simulation
    loops = (("initial", initial_loop), ("converged", loop))
    if s.engine == "mujoco":
        from ..stages.dynamics import Controller, simulate_dynamic_cycles

        controller = Controller(s.controller, s.kp, s.kd)
        runs = [
            simulate_dynamic_cycles(
                arm,
                loop,
                spec.base,
                s.cycles,
                s.period,
                s.samples_per_cycle,
                s.timestep,
                controller,
                name,
                momentum=spec.start.momentum,
            )
            for name, loop in loops
        ]
    else:
        runs = [simulate_cycles(arm, loop, spec.base, s, name, momentum=spec.start.momentum) for name, loop in loops]
    engine = "" if s.engine == "kinematic" else " in MuJoCo"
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
    if spec.search.target_zeta != 0:
        return StageRun(
            None,
            f"skipped: the loop turns the base by ζ = {spec.search.target_zeta:g} rad per cycle, so its "
            "end-effector image is not a closed path to track",
        )
    settings = spec.tracking
    momentum = spec.start.momentum
    if momentum and settings.period != spec.simulation.period:
        return StageRun(
            None,
            f"skipped: with angular momentum the loop closes at the timing it was found for (simulation.period "
            f"= {spec.simulation.period:g} s), and tracking.period is {settings.period:g} s",
        )
    tracked = TrackedEndEffectors.of(arm, settings).tracked
    image = LoopImage(arm, loop, spec.base, settings.period, momentum=momentum, end_effector=tracked)
    start = np.asarray(spec.theta, float)
    if settings.start_offset is not None:
        try:
            offset = np.asarray(settings.start_offset)
            start = start_on_path(arm, image, start + offset, spec.base, np.flatnonzero(offset), tracked)
        except ValueError as exc:
            raise StageError(str(exc)) from None
    c_w = track(arm, image, start, spec.base, settings, "C_W", momentum=momentum)
    compare = None
    if settings.law != "pseudoinverse":
        compare = track(
            arm, image, start, spec.base, replace(settings, law="pseudoinverse"), "C_W_pseudoinverse", momentum=momentum
        )
    circle = None
    if settings.circle_center is not None:
        first = image.position(0.0)
        path = Circle(first, first + np.asarray(settings.circle_center), settings.period)
        circle = track(arm, path, start, spec.base, settings, "circle", momentum=momentum)
    moved = None if settings.start_offset is None else tuple(float(x) for x in start)
    stage = TrackingStage(c_w, circle, compare, moved)
    if not c_w.success:
        failure = f"workspace tracking of C_W failed: {c_w.message}"
        return StageRun(stage, failure, StageError(failure))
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
    return StageRun(stage, text)


def stage_robustness(spec: Spec, arm: PlanarArm, plant: PlanarArm | None, loop: PlaneLoop) -> StageRun:
    """The model ``arm``'s ``loop`` on the ``plant``: open loop, C_W tracked, and the correction; a correction
    that does not make the loop holonomic on the plant ends the run after its record."""
    if plant is None:
        return StageRun(None, "skipped: the spec has no [plant]")
    if spec.search.target_zeta != 0:
        return StageRun(None, "skipped: the correction drives a holonomic loop, and this spec's loop has a target ζ")
    p, sim = spec.plant, spec.simulation
    plant_cycles = None
    if p.engine == "mujoco":
        from ..stages.dynamics import Controller, simulate_dynamic_cycles

        controller = Controller(sim.controller, sim.kp, sim.kd, p.torque_limit)

        def plant_cycles(loop: PlaneLoop, base0: Any, cycles: int, name: str) -> Any:
            return simulate_dynamic_cycles(
                plant,
                loop,
                base0,
                cycles,
                sim.period,
                40,
                sim.timestep,
                controller,
                name,
                None,
                p.joint_damping,
                p.friction,
                spec.start.momentum,
            )

    else:
        plant_cycles = kinematic_plant(plant, sim.period, 40, spec.start.momentum)
    r = robustness(
        arm,
        plant,
        loop,
        spec.theta,
        spec.base,
        spec.robustness,
        sim.period,
        plant_cycles=plant_cycles,
        engine=p.engine,
    )
    if r.holonomic_cycles is None:
        failure = (
            f"robustness: the correction did not reach |Δθ0| ≤ {r.tolerance:g} rad per cycle in "
            f"{len(r.cycles)} cycles (last {r.cycles[-1].theta0_change:.3e} rad)"
        )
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
        f"attitude error {r.final_attitude_error:.1e} rad after {len(r.cycles)} cycles",
    )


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
