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
from typing import Any, ClassVar

import numpy as np

from ..errors import NoLoopFound, SpecError, StageError
from ..loops.ellipse import EllipseLoop
from ..loops.family import PlaneLoop
from ..loops.zeta import zeta_line, zeta_surface
from ..model.arm import FreeFloatingArm
from ..model.plant import perturb_urdf
from ..records.results import results_dict
from ..stages.curve import ZetaCurve, trace_zeta_curve
from ..stages.maps import CurvatureMap, curvature_map
from ..stages.net_turn import NetTurn, net_zeta
from ..stages.paths import Circle, LoopImage
from ..stages.robustness import RobustnessResult, kinematic_plant, robustness
from ..stages.search import LoopCheck, LoopSearchResult, check_loop, empty_loop_json, loop_json, search_loop
from ..stages.selection import Selection, ellipse_of, select_loop
from ..stages.simulation import CycleSimulationResult, simulate_cycles
from ..stages.tracking import TrackedEndEffectors, TrackingResult, start_on_path, track
from .spec import Spec, check_against_arm


@dataclass(frozen=True)
class ReferenceLoop:
    """A published loop (the note's ellipse II), evaluated on this arm."""

    loop: PlaneLoop
    zeta: float
    check: LoopCheck
    net_turn: float | None = None  #: rad per cycle, ζ + L0 ∫ dt/I with angular momentum (else None)

    def to_json(self) -> dict[str, Any]:
        extra = {} if self.net_turn is None else {"net_turn": self.net_turn}
        return {**loop_json(self.loop, self.zeta), **extra, "check": self.check.to_json()}


@dataclass
class SearchStage:
    """The loop search stage: the method's first root, the other method for comparison, the traced
    ζ = target set, the selected loop, and the reference."""

    section: ClassVar[str] = "loop_search"  #: its key in results.json

    result: LoopSearchResult  #: the method's first root
    alternative: LoopSearchResult | None
    reference: ReferenceLoop | None
    zeta_surface: float | None  #: ζ of the selected loop by the surface integral, rad
    curve: ZetaCurve | None = None
    selection: Selection | None = None

    @property
    def loop(self) -> PlaneLoop:
        """The loop the later stages run: the selected one (the first root before selection)."""
        return self.selection.loop if self.selection is not None else self.result.loop

    @property
    def selected(self) -> PlaneLoop | None:
        """The loop the later stages run, or None where the search found none (``no_root``, ``singular``)."""
        if self.selection is None:
            return self.result.loop if self.result.success else None
        return self.selection.loop if self.selection.runnable else None

    def to_json(self) -> dict[str, Any]:
        first = self.result.to_json()
        out = {k: first[k] for k in ("method", "family", "initial", "tolerance", "area")}
        out["first"] = first
        if self.selection is not None:
            sel = self.selection
            out.update(sel.to_json())
            if sel.runnable:
                out["converged"] = {**loop_json(sel.loop, sel.zeta), "clearance": sel.clearance}
                out["check"] = sel.check.to_json()
            else:  # no loop to run: no numbers, never the initial or last-tried loop's
                out["converged"] = {**empty_loop_json(sel.loop), "clearance": None}
                out["check"] = dict.fromkeys(sel.check.to_json())
        out["zeta_surface"] = self.zeta_surface
        if self.curve is not None:
            out["curve"] = self.curve.to_json()
        if self.alternative is not None:
            out["alternative"] = self.alternative.to_json()
        if self.reference is not None:
            out["reference"] = self.reference.to_json()
        return out


@dataclass
class SimulationStage:
    """Cycles of the initial and of the converged loop."""

    section: ClassVar[str] = "simulation"  #: its key in results.json

    runs: list[CycleSimulationResult]
    cycles: int
    period: float
    engine: str = "kinematic"  #: "kinematic" or "mujoco"

    def to_json(self) -> dict[str, Any]:
        return {
            "cycles": self.cycles,
            "period": self.period,
            "engine": self.engine,
            **{r.name: r.to_json() for r in self.runs},
        }


@dataclass
class TrackingStage:
    """Tracking of C_W (the image of the converged loop) and of the circle; under the repetitive law,
    C_W by the pseudoinverse too, from the same start, for comparison."""

    section: ClassVar[str] = "tracking"  #: its key in results.json

    c_w: TrackingResult
    circle: TrackingResult | None
    pseudoinverse: TrackingResult | None = None
    start: tuple[float, ...] | None = None  #: the tracking start when moved by tracking.start_offset, rad

    @property
    def runs(self) -> list[TrackingResult]:
        return [t for t in (self.c_w, self.pseudoinverse, self.circle) if t is not None]

    def to_json(self) -> dict[str, Any]:
        out = self.c_w.to_json()
        if self.start is not None:
            out["start"] = list(self.start)
        for key, run in (("pseudoinverse", self.pseudoinverse), ("circle", self.circle)):
            if run is not None:
                out[key] = run.to_json()
        return out


@dataclass
class ExperimentResult:
    """Everything the stages produced; fields are filled as stages complete."""

    spec: Spec
    arm: FreeFloatingArm
    initial_loop: PlaneLoop
    maps: CurvatureMap | None = None
    search: SearchStage | None = None
    simulation: SimulationStage | None = None
    tracking: TrackingStage | None = None
    robustness: RobustnessResult | None = None
    plant: FreeFloatingArm | None = None  #: the arm as it really is (``[plant]``), or None
    durations: dict[str, float] = field(default_factory=dict)  #: wall seconds per stage

    def results(self, status: str, error: str | None) -> dict[str, Any]:
        """results.json of a run (or of a sweep task): the stages that ran, and the reference."""
        spec = self.spec
        extra = {} if spec.reference.zeta_initial is None else {"reference_zeta_initial": spec.reference.zeta_initial}
        return results_dict(status, error, spec.name, self.arm, self.stage_results, extra)

    @property
    def stage_results(self) -> list[Any]:
        """The results of the stages that completed, in order."""
        return [r for r in (self.maps, self.search, self.simulation, self.tracking, self.robustness) if r is not None]


def build(spec: Spec, arm: FreeFloatingArm | None = None) -> ExperimentResult:
    """Load the arm (and the plant, if the spec has one) and check the spec against them (no stage
    has run yet). A perturbed plant's URDF is written to a temporary folder; the runner keeps a copy.

    ``arm``: the spec's arm, already loaded from ``spec.urdf`` with ``spec.robot.end_effector`` (a
    sweep's tasks share one)."""
    arm = arm if arm is not None else FreeFloatingArm(spec.urdf, spec.robot.end_effectors)
    check_against_arm(spec, arm.joint_names, arm.joint_limits.tolist())
    plant = None
    if spec.plant_urdf is not None:
        plant = FreeFloatingArm(spec.plant_urdf, spec.robot.end_effectors)
    elif spec.plant.perturbed:
        p = spec.plant
        folder = Path(tempfile.mkdtemp(prefix="pipeline-plant-"))
        plant = FreeFloatingArm(
            perturb_urdf(spec.urdf, folder / "plant.urdf", p.mass, p.izz, p.com, p.seed), spec.robot.end_effectors
        )
    elif spec.plant.engine == "mujoco":
        plant = arm  # the model's own arm, under full dynamics
    if plant is not None and plant.joint_names != arm.joint_names:
        raise SpecError(f"the plant's joints {plant.joint_names} are not the model's {arm.joint_names}")
    return ExperimentResult(spec, arm, spec.initial_loop(), plant=plant)


def stage_maps(res: ExperimentResult) -> str:
    res.maps = curvature_map(res.arm, res.spec.theta, res.spec.plane, res.spec.maps)
    grid = res.spec.maps.grid
    return (
        f"F and the singularity margin on {grid}×{grid}: {len(res.maps.curvature_zero)} lines F = 0, "
        f"{len(res.maps.singular_set)} lines det J_G = 0"
    )


def net_turn(spec: Spec, arm: FreeFloatingArm) -> NetTurn | None:
    """The dynamic part of the base's turn with the spec's angular momentum (None at zero momentum)."""
    return NetTurn(arm, spec.start.momentum, spec.simulation.period) if spec.start.momentum else None


def stage_search(res: ExperimentResult) -> str:
    spec, arm = res.spec, res.arm
    s = spec.search
    turn = net_turn(spec, arm)
    result = search_loop(arm, res.initial_loop, s, turn=turn)
    alternative = None
    if s.compare:
        other = "steepest-descent" if s.method == "newton" else "newton"
        alternative = search_loop(arm, res.initial_loop, replace(s, method=other, max_iterations=None), turn=turn)
    reference = None
    if spec.reference.loop is not None:
        a, b, phi = spec.reference.loop
        loop = EllipseLoop(spec.theta, spec.plane, a, b, phi)
        net = net_zeta(arm, loop, turn) if turn is not None else None
        reference = ReferenceLoop(loop, zeta_line(arm, loop), check_loop(arm, loop), net)
    stage = res.search = SearchStage(result, alternative, reference, None)
    ellipse = ellipse_of(res.initial_loop)
    if ellipse is not None and (s.select == "optimal" or (s.select != "first" and ellipse is res.initial_loop)):
        seeds = [result.loop] if result.success and ellipse is res.initial_loop else []
        stage.curve = trace_zeta_curve(arm, ellipse, s, seeds, turn)
    selection = stage.selection = select_loop(arm, res.initial_loop, result, stage.curve, s, turn)
    if not selection.runnable:
        raise NoLoopFound(selection.outcome, f"loop search: {selection.summary}")
    stage.zeta_surface = zeta_surface(arm, selection.loop)
    named = ", ".join(f"{k} = {v:.5f}" for k, v in selection.loop.describe().items() if isinstance(v, float))
    first = (
        f"{result.method}: ζ {result.initial_zeta:.4e} → {result.zeta:.2e} rad in {result.iterations} "
        f"iterations, {result.zeta_evaluations} ζ evaluations"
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
    return text


def stage_simulation(res: ExperimentResult) -> str:
    spec = res.spec
    assert res.search is not None
    s = spec.simulation
    loops = (("initial", res.initial_loop), ("converged", res.search.loop))
    if s.engine == "mujoco":
        from ..stages.dynamics import Controller, simulate_dynamic_cycles

        controller = Controller(s.controller, s.kp, s.kd)
        runs = [
            simulate_dynamic_cycles(
                res.arm,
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
        runs = [
            simulate_cycles(res.arm, loop, spec.base, s, name, momentum=spec.start.momentum) for name, loop in loops
        ]
    res.simulation = SimulationStage(runs, s.cycles, s.period, s.engine)
    engine = "" if s.engine == "kinematic" else " in MuJoCo"
    return f"{s.cycles} cycles{engine}; " + "; ".join(
        f"{r.name}: Δθ0 {r.theta0_drift_per_cycle:.3e} rad/cycle, x_E {r.ee_drift_per_cycle:.2e} m/cycle"
        + (f", max |θ − θ_d| {r.max_joint_error:.1e} rad" if r.max_joint_error is not None else "")
        for r in runs
    )


def stage_tracking(res: ExperimentResult) -> str:
    spec, arm = res.spec, res.arm
    assert res.search is not None
    if spec.search.target_zeta != 0:
        return (
            f"skipped: the loop turns the base by ζ = {spec.search.target_zeta:g} rad per cycle, so its "
            "end-effector image is not a closed path to track"
        )
    settings = spec.tracking
    momentum = spec.start.momentum
    if momentum and settings.period != spec.simulation.period:
        return (
            f"skipped: with angular momentum the loop closes at the timing it was found for (simulation.period "
            f"= {spec.simulation.period:g} s), and tracking.period is {settings.period:g} s"
        )
    tracked = TrackedEndEffectors.of(arm, settings).tracked
    image = LoopImage(arm, res.search.loop, spec.base, settings.period, momentum=momentum, end_effector=tracked)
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
    res.tracking = TrackingStage(c_w, circle, compare, moved)
    if not c_w.success:
        raise StageError(f"workspace tracking of C_W failed: {c_w.message}")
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


def stage_robustness(res: ExperimentResult) -> str:
    spec = res.spec
    if res.plant is None:
        return "skipped: the spec has no [plant]"
    assert res.search is not None
    if spec.search.target_zeta != 0:
        return "skipped: the correction drives a holonomic loop, and this spec's loop has a target ζ"
    p, sim = spec.plant, spec.simulation
    plant_cycles = None
    if p.engine == "mujoco":
        from ..stages.dynamics import Controller, simulate_dynamic_cycles

        controller = Controller(sim.controller, sim.kp, sim.kd, p.torque_limit)
        plant = res.plant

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
        plant_cycles = kinematic_plant(res.plant, sim.period, 40, spec.start.momentum)
    r = res.robustness = robustness(
        res.arm,
        res.plant,
        res.search.loop,
        spec.theta,
        spec.base,
        spec.robustness,
        sim.period,
        plant_cycles=plant_cycles,
        engine=p.engine,
    )
    if r.holonomic_cycles is None:
        raise StageError(
            f"robustness: the correction did not reach |Δθ0| ≤ {r.tolerance:g} rad per cycle in "
            f"{len(r.cycles)} cycles (last {r.cycles[-1].theta0_change:.3e} rad)"
        )
    tracked = (
        f"C_W on the plant with the model's J_G⁺: {r.tracking.message}"
        if r.tracking.stop is not None
        else f"C_W on the plant: max |Δθ| {np.max(np.abs(r.tracking.joint_drift)) / r.tracking.cycles:.2e} rad/cycle"
    )
    return (
        f"{tracked}; "
        f"open loop on the plant: Δθ0 {r.open_loop.theta0_drift_per_cycle:.3e} rad/cycle; corrected from the "
        f"measured attitude in {r.holonomic_cycles} cycles to {r.theta0_drift_per_cycle:.1e} rad/cycle, "
        f"attitude error {r.final_attitude_error:.1e} rad after {len(r.cycles)} cycles"
    )


#: (short name as in ``[sweep] stages``, name, function) of every stage, in order
STAGES: tuple[tuple[str, str, Callable[[ExperimentResult], str]], ...] = (
    ("maps", "maps", stage_maps),
    ("search", "loop search", stage_search),
    ("simulation", "cycle simulation", stage_simulation),
    ("tracking", "workspace tracking", stage_tracking),
    ("robustness", "robustness", stage_robustness),
)


def run_stages(
    res: ExperimentResult,
    after_stage: Callable[[Any], None] | None = None,
    progress: Callable[[str], None] = print,
    only: Sequence[str] | None = None,
) -> ExperimentResult:
    """Run every stage in order (or those named in ``only``); hand each stage's result to
    ``after_stage`` (for recording), even when the stage failed part-way (what it produced is recorded)."""
    stages = [(name, stage) for short, name, stage in STAGES if only is None or short in only]
    for k, (name, stage) in enumerate(stages, 1):
        before = len(res.stage_results)
        start = time.perf_counter()
        try:
            summary = stage(res)
        finally:
            res.durations[name] = time.perf_counter() - start
            if after_stage is not None and len(res.stage_results) > before:
                after_stage(res.stage_results[-1])
        progress(f"[{k}/{len(stages)}] {name}: {summary} ({res.durations[name]:.2f} s)")
    return res
