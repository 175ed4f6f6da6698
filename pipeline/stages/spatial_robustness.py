r"""A spatial arm without exact parameters: the model's loop on the plant, and its correction on SO(3).

A loop found on the model brings the model's base back; on the plant (the arm as it is, ``[plant]``) the
same joint loop turns it by the plant's net rotation every cycle: the **open-loop drift**, a rotation
vector per cycle.

**Correction** (:class:`~pipeline.results.rotation_correction.BroydenCorrection`). The loop is moved in the
e directions that change its net rotation most directly on the model: on the family's chart about the
model's loop x₀ (its size kept), :math:`x(y) = x_0 + D\,y` with :math:`D = J^+` the minimum-norm inverse
of the model's exact Jacobian J = ∂ρ/∂x (e × m) of the net rotation's rotation vector in the equations'
basis (:class:`~pipeline.stages.rotation_search.RotationObjective`), so the model's Jacobian in y is
J D (the identity where J has full rank). The open loop's cycles run first, on the same plant in the same
operation; the last one's rotation vector (at y = 0) gives the first mismatch and the attitude error starts
at the open loop's. Each cycle runs on the plant from where the last one left the base; its rotation vector
is measured, and the secant step on the model and the measured mismatch gives the next y. Once the rotation
per cycle and the attitude error are below the tolerance, the loop solved for no rotation from the measured
cycle of the smallest rotation runs on for ``robustness.hold_cycles`` cycles unchanged, each one measured.
The plant runs by
``robustness.operation``, as the planar stage's (:mod:`pipeline.stages.robustness`): continuously, each cycle
from the state the last one left (a MuJoCo plant's ending by holding the start, its joints closed by its own
controller), or from the start at rest every cycle (``reset``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..model.spatial import SpatialArm
from ..results.rotation_correction import BroydenCorrection
from ..results.simulation import SpatialCycleResult
from ..results.spatial_robustness import SpatialRobustnessResult
from ..results.trajectory import Trajectory
from ..settings import RobustnessSettings, SearchSettings
from .plants import Operation, Plant, joint_closure, robustness_operation
from .rotation_search import RANK_TOLERANCE, problem


class CorrectionChart:
    """Loops of the model's loop's family at y (e,): x(y) = x₀ + D y on its chart (module doc)."""

    def __init__(self, model: SpatialArm, loop: Any, search: SearchSettings):
        prob = problem(model, loop, search, target=(0.0, 0.0, 0.0))
        z = prob.objective
        self.objective, self.family, self.chart, self.basis = z, z.family, z.chart, z.basis
        _, jacobian, _ = z.evaluate(z.chart.x0, record=False)
        self.directions = np.linalg.pinv(jacobian, rcond=RANK_TOLERANCE)  # (m, e)

    def loop(self, y: np.ndarray) -> Any:
        return self.family.loop(self.chart.params(self.chart.x0 + self.directions @ np.asarray(y, float)))

    def model(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The model's ρ(y) = Bᵀ log R_net (e,) [rad] of the loop at y and its exact Jacobian ∂ρ/∂y (e, e)."""
        x = self.chart.x0 + self.directions @ np.asarray(y, float)
        _, jacobian, rotation = self.objective.evaluate(x, record=False)
        return self.basis.T @ rotation, jacobian @ self.directions


def _attitude_error(start: np.ndarray, base: np.ndarray) -> np.ndarray:
    """log(R0ᵀR) (3,) [rad] of base poses (7,) (position, quaternion x, y, z, w)."""
    return (Rotation.from_quat(start[3:]).inv() * Rotation.from_quat(base[3:])).as_rotvec()


def correct_rotation_cycles(
    chart: CorrectionChart,
    settings: RobustnessSettings,
    *,
    run: Operation,
    base0: np.ndarray,
    opened: SpatialCycleResult | None = None,
) -> tuple[BroydenCorrection, list[Any], list[float], Trajectory | None]:
    """The correction of the module doc, each cycle one of ``run`` (the plant run by ``settings.operation``,
    :func:`~pipeline.stages.plants.operation`, from the base pose ``base0`` (7,)), primed by ``opened`` (the
    model's loop's cycles just run on it: the correction starts from the last one's measured rotation): the
    correction (each cycle as measured, the hold's too), the loop of each cycle, how far each cycle left the joints
    from the loop's start [rad], and the plant's motion over all of them."""
    correction = BroydenCorrection(settings.tolerance, settings.max_turn, chart.basis, chart.model)
    y, base0 = np.zeros(chart.basis.shape[1]), np.asarray(base0, float)
    if opened is not None:
        y = correction.prime(y, opened.rotation_per_cycle[-1], _attitude_error(base0, opened.trajectory.end_pose))
    loops: list[Any] = []
    closures: list[float] = []
    motions: list[Trajectory] = []
    period = 0.0

    def cycle(name: str) -> tuple[np.ndarray, np.ndarray]:
        nonlocal period
        current = chart.loop(y)
        sim = run(current, name)
        assert isinstance(sim, SpatialCycleResult)
        loops.append(current)
        closures.append(joint_closure(sim, current))
        motions.append(sim.trajectory)
        period = sim.period
        return np.asarray(sim.rotation_per_cycle[0], float), _attitude_error(base0, sim.trajectory.end_pose)

    for k in range(1, settings.correction_cycles + 1):
        rotation, error = cycle(f"correction_{k}")
        y = correction.update(y, rotation, error)
        if correction.done:
            break
    if correction.done:
        y = correction.holding()
        for k in range(1, settings.hold_cycles + 1):
            rotation, error = cycle(f"hold_{k}")
            correction.record(y, rotation, error, "hold")
    return correction, loops, closures, Trajectory.joined(motions, period) if motions else None


def spatial_robustness(
    model: SpatialArm,
    loop: Any,
    *,
    settings: RobustnessSettings,
    search: SearchSettings,
    plant: Plant,
    base0: np.ndarray,
    engine: str = "kinematic",
) -> SpatialRobustnessResult:
    """The model's ``loop`` on ``plant``: open loop for ``settings.cycles``, then the correction on SO(3) and its
    hold, from the base pose ``base0`` (7,)."""
    run = robustness_operation(plant, base0, settings)
    open_loop = run(loop, "open_loop", settings.cycles)
    assert isinstance(open_loop, SpatialCycleResult)
    chart = CorrectionChart(model, loop, search)
    correction, loops, closures, motion = correct_rotation_cycles(
        chart, settings, run=run, base0=base0, opened=open_loop
    )
    return SpatialRobustnessResult(open_loop, correction, loops, motion, engine, closures, settings.operation)


__all__ = ["CorrectionChart", "correct_rotation_cycles", "spatial_robustness"]
