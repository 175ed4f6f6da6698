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

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..loops.zeta import zeta_gradient
from ..model.planar import PlanarArm
from ..motion.trajectory import Trajectory
from ..motion.workspace_paths import LoopImage
from ..results.correction import SecantCorrection
from ..results.robustness import RobustnessResult
from ..settings import Conditions, RobustnessSettings, TrackingSettings
from .plants import Plant
from .tracking import track


def correct_cycles(
    model: PlanarArm, loop: PlaneLoop, settings: RobustnessSettings, *, plant: Plant, base0: ArrayLike
) -> tuple[SecantCorrection, list[PlaneLoop], Trajectory | None]:
    """The cycle-to-cycle correction of the module doc on ``plant`` (:mod:`pipeline.stages.plants`) from the base
    pose ``base0``: the correction (each cycle as measured, and when the loop became holonomic on the plant),
    the loop of each cycle, and the plant's motion over all of them."""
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
        sim = plant(current, base, 1, f"correction_{k}")
        change = float(sim.theta0_change_per_cycle[0])  # the star tracker's reading, once per cycle
        attitude += change
        base = sim.trajectory.base[-1]
        loops.append(current)
        motions.append(sim.trajectory)
        s = correction.update(s, change, attitude)  # the secant step onto ζ_plant(s) = the next target
        if correction.done:
            break
    return correction, loops, Trajectory.joined(motions, sim.period) if motions else None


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
    open_loop = plant(loop, base0, settings.cycles, "open_loop")
    tracked = track(
        model,
        LoopImage(model, loop, period, conditions=Conditions(base=base0)),
        theta_start,
        TrackingSettings(cycles=settings.cycles, period=period, samples_per_cycle=samples_per_cycle),
        conditions=Conditions(base=base0),
        name="C_W_on_plant",
        plant=plant_arm,
    )
    correction, loops, motion = correct_cycles(model, loop, settings, plant=plant, base0=base0)
    return RobustnessResult(open_loop, tracked, correction, loops, motion, engine)


__all__ = ["correct_cycles", "robustness"]
