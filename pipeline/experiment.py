"""The stages of an experiment, run in order on a validated spec, returning plain results.

This module computes; it records nothing. :mod:`pipeline.runner` hands the results to the
recorders. A script can call :func:`run_stages` (or each stage function) directly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .arm import FreeFloatingArm
from .errors import StageError
from .loop import EllipticalLoop
from .maps import CurvatureMap, curvature_map
from .search import LoopCheck, LoopSearchResult, check_loop, search_loop
from .simulation import CycleSimulationResult, simulate_cycles
from .spec import Spec, check_against_arm
from .tracking import Circle, LoopImage, TrackingResult, track
from .zeta import zeta_line, zeta_surface


@dataclass
class ReferenceLoop:
    """A published loop, evaluated on this arm."""

    loop: EllipticalLoop
    zeta: float
    check: LoopCheck


@dataclass
class ExperimentResult:
    """Everything the stages produced; fields are filled as stages complete."""

    spec: Spec
    arm: FreeFloatingArm
    initial_loop: EllipticalLoop
    maps: CurvatureMap | None = None
    search: LoopSearchResult | None = None
    alternative_search: LoopSearchResult | None = None
    zeta_surface: float | None = None  #: ζ of the converged loop by the surface integral
    reference: ReferenceLoop | None = None
    simulation: dict[str, CycleSimulationResult] = field(default_factory=dict)
    tracking: TrackingResult | None = None
    contrast: TrackingResult | None = None
    durations: dict[str, float] = field(default_factory=dict)


def build(spec: Spec) -> ExperimentResult:
    """Load the arm and check the spec against it (no stage has run yet)."""
    arm = FreeFloatingArm(spec.urdf, spec.end_effector)
    check_against_arm(spec, arm.n)
    loop = EllipticalLoop(spec.theta, spec.a, spec.b, spec.phi, spec.plane)
    return ExperimentResult(spec, arm, loop)


def stage_maps(res: ExperimentResult) -> str:
    res.maps = curvature_map(res.arm, res.spec.theta, res.spec.plane, res.spec.map_grid)
    return (f"F and det J_G on {res.spec.map_grid}×{res.spec.map_grid}: {len(res.maps.curvature_zero)} "
            f"lines F = 0, {len(res.maps.singular_set)} lines det J_G = 0")


def stage_search(res: ExperimentResult) -> str:
    s = res.spec.search
    res.search = search_loop(res.arm, res.initial_loop, s.method, s.tolerance, s.max_iterations, s.gain, metric=s.metric)
    other = "steepest-descent" if s.method == "newton" else "newton"
    res.alternative_search = search_loop(res.arm, res.initial_loop, other, s.tolerance, None, s.gain, metric=s.metric)
    if res.spec.reference.converged is not None:
        loop = res.initial_loop.with_params(*res.spec.reference.converged)
        res.reference = ReferenceLoop(loop, zeta_line(res.arm, loop), check_loop(res.arm, loop))
    r = res.search
    if not r.success:
        raise StageError(f"loop search ({r.method}) failed: {r.message}")
    res.zeta_surface = zeta_surface(res.arm, r.loop)
    c = r.converged
    return (f"{r.method}: ζ {r.initial.zeta:.4e} → {c.zeta:.2e} rad in {r.iterations} iterations, "
            f"{r.zeta_evaluations} ζ evaluations; a = {c.a:.5f}, b = {c.b:.5f}, φ = {c.phi:.5f}")


def stage_simulation(res: ExperimentResult) -> str:
    spec = res.spec
    out = []
    for name, loop in (("initial", res.initial_loop), ("converged", res.search.loop)):
        sim = simulate_cycles(res.arm, loop, spec.base, spec.simulation_cycles, spec.period, spec.samples_per_cycle)
        res.simulation[name] = sim
        out.append(f"{name}: Δθ0 {sim.theta0_drift_per_cycle:.3e} rad/cycle, x_E {sim.ee_drift_per_cycle:.2e} m/cycle")
    return f"{spec.simulation_cycles} cycles; " + "; ".join(out)


def stage_tracking(res: ExperimentResult) -> str:
    spec, arm = res.spec, res.arm
    image = LoopImage(arm, res.search.loop, spec.base, spec.period)
    res.tracking = track(arm, image, spec.theta, spec.base, spec.tracking_cycles, spec.tracking_gain,
                         spec.samples_per_cycle)
    if spec.circle_center is not None:
        start = image.position(0.0)
        circle = Circle(start, start + np.asarray(spec.circle_center), spec.period)
        res.contrast = track(arm, circle, spec.theta, spec.base, spec.tracking_cycles, spec.tracking_gain,
                             spec.samples_per_cycle)
    t = res.tracking
    if not t.success:
        raise StageError(f"workspace tracking of C_W failed: {t.message}")
    drift = max(abs(x) for x in t.joint_drift)
    text = f"C_W for {t.cycles} cycles: max |Δθ| {drift:.2e} rad, max error {t.max_tracking_error:.2e} m"
    if res.contrast is not None:
        c = res.contrast
        text += (f"; circle: max |Δθ| {max(abs(x) for x in c.joint_drift):.2e} rad" if c.success
                 else f"; circle: {c.message}")
    return text


STAGES = (("maps", stage_maps), ("loop search", stage_search), ("cycle simulation", stage_simulation),
          ("workspace tracking", stage_tracking))


def run_stages(res: ExperimentResult, after_stage=None, progress=print) -> ExperimentResult:
    """Run every stage in order; call ``after_stage(name, res)`` after each (for recording)."""
    for k, (name, stage) in enumerate(STAGES, 1):
        start = time.perf_counter()
        try:
            summary = stage(res)
        finally:
            res.durations[name] = time.perf_counter() - start
            if after_stage is not None:
                after_stage(name, res)
        progress(f"[{k}/{len(STAGES)}] {name}: {summary} ({res.durations[name]:.2f} s)")
    return res
