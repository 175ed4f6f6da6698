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
is below the tolerance. The loop a secant step gives for ζ* = 0 from the measured cycle of the
smallest |Δθ0| then runs on for ``hold_cycles`` cycles, unchanged and measured. Every loop of the
line starts and ends at the start configuration at rest, so the loop may change between cycles.
The open loop's cycles run first, on the same plant in the same
operation, and the correction starts from the last one's measured Δθ0 (its first step is already
one from a measurement at s = 0, its first secant through it); the attitude error starts at the
open loop's turn, which the reorientation undoes too.

**Continuous operation** (``robustness.operation``, :func:`~pipeline.stages.plants.operation`): the
plant runs cycle after cycle from the state the last one left, as a real arm does; nothing is put
back. A MuJoCo plant's controller brings its joints back to the start itself: each cycle ends by
holding the start under stiffer gains for ``closing_time`` s
(:class:`~pipeline.stages.plants.Closing`), so the measured cycle is the loop and that hold. With
``operation = "reset"`` every cycle starts from the start at rest instead (the joints put back),
for comparison.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..loops.zeta import zeta_gradient
from ..model.planar import PlanarArm
from ..motion.trajectory import Trajectory
from ..motion.workspace_paths import LoopImage
from ..results.correction import SecantCorrection
from ..results.robustness import RobustnessResult
from ..results.simulation import CycleSimulationResult
from ..settings import Conditions, RobustnessSettings, TrackingSettings
from .plants import Operation, Plant, joint_closure, robustness_operation
from .tracking import track


def correct_cycles(
    model: PlanarArm,
    loop: PlaneLoop,
    settings: RobustnessSettings,
    *,
    run: Operation,
    opened: CycleSimulationResult | None = None,
) -> tuple[SecantCorrection, list[PlaneLoop], list[float], Trajectory | None]:
    """The cycle-to-cycle correction of the module doc and its hold, each cycle one of ``run`` (the plant run by
    ``settings.operation``, :func:`~pipeline.stages.plants.operation`), primed by ``opened`` (the model's loop's
    cycles just run on it: the correction starts from its last measured turn, the attitude from their sum): the
    correction (each cycle as measured, and when the loop became holonomic on the plant), the loop of each
    cycle, how far each cycle left the joints from the loop's start [rad], and the plant's motion over all of
    them."""
    family = loop.make_family()
    chart = family.chart(loop.params, "log")
    grad = zeta_gradient(model, family, loop.params).gradient @ chart.jacobian(chart.x0)
    direction = grad / np.linalg.norm(grad)
    correction = SecantCorrection(settings.tolerance, settings.max_turn)
    correction.start(float(np.linalg.norm(grad)))  # dζ/ds along d, from the model
    s, attitude = 0.0, 0.0
    if opened is not None:
        turns = opened.theta0_change_per_cycle
        attitude = float(np.sum(turns))
        s = correction.prime(0.0, float(turns[-1]), attitude)
    loops: list[PlaneLoop] = []
    closures: list[float] = []
    motions: list[Trajectory] = []
    period = 0.0

    def cycle(name: str) -> float:
        """One cycle at s on the plant: its Δθ0, the star tracker's reading."""
        nonlocal attitude, period
        current = family.loop(chart.params(chart.x0 + s * direction))
        sim = run(current, name)
        attitude += float(sim.theta0_change_per_cycle[0])
        loops.append(current)
        closures.append(joint_closure(sim, current))
        motions.append(sim.trajectory)
        period = sim.period
        return float(sim.theta0_change_per_cycle[0])

    for k in range(1, settings.correction_cycles + 1):
        change = cycle(f"correction_{k}")
        s = correction.update(s, change, attitude)  # the secant step onto ζ_plant(s) = the next target
        if correction.done:
            break
    if correction.done:
        s = correction.holding()
        for k in range(1, settings.hold_cycles + 1):
            correction.record(s, cycle(f"hold_{k}"), attitude)
    return correction, loops, closures, Trajectory.joined(motions, period) if motions else None


def robustness(
    model: PlanarArm,
    plant_arm: PlanarArm,
    loop: PlaneLoop,
    theta_start: ArrayLike,
    *,
    settings: RobustnessSettings = RobustnessSettings(),
    plant: Plant,
    conditions: Conditions = Conditions(),
    samples_per_cycle: int = 40,
    engine: str = "kinematic",
) -> RobustnessResult:
    """The model's ``loop`` on the plant: open loop for ``settings.cycles`` (run by ``plant``, the engine
    ``engine`` on ``plant_arm``), C_W tracked with the model's J_G⁺ (kinematically, with the plant's
    connection), then the cycle-to-cycle correction; cycles of ``conditions.period`` from its base pose."""
    base0, period = conditions.base, conditions.period
    run = robustness_operation(plant, base0, settings)
    open_loop = run(loop, "open_loop", settings.cycles)
    tracked = track(
        model,
        LoopImage(model, loop, period, conditions=Conditions(base=base0)),
        theta_start,
        TrackingSettings(cycles=settings.cycles, period=period, samples_per_cycle=samples_per_cycle),
        conditions=Conditions(base=base0),
        name="C_W_on_plant",
        plant=plant_arm,
    )
    correction, loops, closures, motion = correct_cycles(model, loop, settings, run=run, opened=open_loop)
    return RobustnessResult(open_loop, tracked, correction, loops, motion, engine, closures, settings.operation)


__all__ = ["correct_cycles", "robustness"]
