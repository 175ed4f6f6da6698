r"""Repeatable motion without exact parameters: the model's loop on the plant, and its correction.

A loop found on the model is holonomic for the model. On the plant (the arm as it is) the same
joint loop turns the base by ζ_plant(loop) per cycle: the **open-loop drift**. Tracking the
model's C_W with the model's J_G⁺ drifts too.

**Cycle-to-cycle correction** (:class:`~pipeline.results.correction.SecantCorrection`, with the step s
as its parameter). Only the base attitude is measured, once per cycle (a star tracker), so only Δθ0
of each cycle is known: ζ_plant of the loop just run. The loop moves along one line of the family's
constant-area chart, x(s) = x₀ + s d, with d the direction of the model's exact ∇ζ at x₀; along it
ζ_plant(s) is a smooth function of one variable, and secant steps (the slope started from the
model's |∇ζ|, then updated from each pair of measured cycles)

.. math:: s_{k+1} = s_k - \frac{\Delta\theta_{0,k} - \zeta^*_k}{\sigma_k}, \qquad
          \sigma_{k+1} = \frac{\Delta\theta_{0,k+1} - \Delta\theta_{0,k}}{s_{k+1} - s_k}

drive it to the target ζ*. First ζ* = 0 until |Δθ0| ≤ ``tolerance``: a holonomic loop of the
plant. The attitude error accumulated meanwhile is then removed by reorientation loops on the
same line, ζ*_k = −(attitude error so far), clamped to ±``max_turn`` per cycle, until the error
is below the tolerance. Every cycle starts and ends at the start configuration at rest, so the
loop may change between cycles.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..loops.zeta import zeta_gradient
from ..model.planar import PlanarArm
from ..motion.trajectory import Trajectory
from ..motion.workspace_paths import LoopImage
from ..results.correction import SecantCorrection
from ..results.robustness import RobustnessResult
from ..settings import RobustnessSettings, SimulationSettings, TrackingSettings
from .simulation import CycleSimulationResult, simulate_cycles
from .tracking import track


class PlantCycles(Protocol):
    """Cycles of a loop on the plant: the measured motion, as a :class:`CycleSimulationResult`."""

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> CycleSimulationResult: ...


def kinematic_plant(plant: PlanarArm, period: float, samples_per_cycle: int, momentum: float = 0.0) -> PlantCycles:
    """The plant whose joints follow the loop exactly; the base by the plant's own connection (and, with
    angular momentum [kg·m²/s], its own locked inertia)."""

    def run(loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> CycleSimulationResult:
        settings = SimulationSettings(cycles=cycles, period=period, samples_per_cycle=samples_per_cycle)
        return simulate_cycles(plant, loop, base0, settings, name, momentum=momentum)

    return run


def correct_cycles(
    model: PlanarArm,
    plant: PlanarArm,
    loop: PlaneLoop,
    base0: ArrayLike,
    settings: RobustnessSettings,
    period: float = 1.0,
    samples_per_cycle: int = 40,
    plant_cycles: PlantCycles | None = None,
) -> tuple[SecantCorrection, list[PlaneLoop], Trajectory | None]:
    """The cycle-to-cycle correction of the module doc: the correction (each cycle as measured, and
    when the loop became holonomic on the plant), the loop of each cycle, and the plant's motion over
    all of them. ``plant_cycles`` runs the plant (default: :func:`kinematic_plant`)."""
    run = plant_cycles or kinematic_plant(plant, period, samples_per_cycle)
    family = loop.make_family()
    chart = family.chart(loop.params, "log")
    grad = zeta_gradient(model, family, loop.params).gradient @ chart.jacobian(chart.x0)
    direction = grad / np.linalg.norm(grad)
    correction = SecantCorrection(settings.tolerance, settings.max_turn)
    correction.start(float(np.linalg.norm(grad)))  # dζ/ds along d, from the model
    s, attitude = 0.0, 0.0
    base = np.asarray(base0, float)
    loops, motions = [], []
    for k in range(1, settings.correction_cycles + 1):
        current = family.loop(chart.params(chart.x0 + s * direction))
        sim = run(current, base, 1, f"correction_{k}")
        change = float(sim.theta0_change_per_cycle[0])  # the star tracker's reading, once per cycle
        attitude += change
        base = sim.trajectory.base[-1]
        loops.append(current)
        motions.append(sim.trajectory)
        s = correction.update(s, change, attitude)  # the secant step onto ζ_plant(s) = the next target
        if correction.done:
            break
    return correction, loops, Trajectory.joined(motions, period) if motions else None


def robustness(
    model: PlanarArm,
    plant: PlanarArm,
    loop: PlaneLoop,
    theta_start: ArrayLike,
    base0: ArrayLike,
    settings: RobustnessSettings = RobustnessSettings(),
    period: float = 1.0,
    samples_per_cycle: int = 40,
    plant_cycles: PlantCycles | None = None,
    engine: str = "kinematic",
) -> RobustnessResult:
    """The model's ``loop`` on the ``plant``: open loop for ``settings.cycles``, C_W tracked with the
    model's J_G⁺, then the cycle-to-cycle correction. ``plant_cycles`` runs the plant's cycles (default:
    :func:`kinematic_plant`; ``engine`` names it); the tracking of C_W stays kinematic, with the plant's
    connection."""
    run = plant_cycles or kinematic_plant(plant, period, samples_per_cycle)
    open_loop = run(loop, base0, settings.cycles, "open_loop")
    tracked = track(
        model,
        LoopImage(model, loop, base0, period),
        theta_start,
        base0,
        TrackingSettings(cycles=settings.cycles, period=period, samples_per_cycle=samples_per_cycle),
        "C_W_on_plant",
        plant=plant,
    )
    correction, loops, motion = correct_cycles(model, plant, loop, base0, settings, period, samples_per_cycle, run)
    return RobustnessResult(open_loop, tracked, correction, loops, motion, engine)


__all__ = ["correct_cycles", "robustness"]
