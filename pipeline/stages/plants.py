r"""Plants: what runs a loop's cycles and measures them, under one small protocol.

An engine (:data:`pipeline.registry.ENGINES`, by ``simulation.engine`` and ``plant.engine``) is a class
whose :meth:`EngineType.build` makes, for one arm, a :class:`Plant`: a callable that runs a loop's
cycles from a base pose and returns the motion as measured (a
:class:`~pipeline.results.simulation.CycleSimulationResult`). The cycle simulation runs both of a
spec's loops on the model's arm through one; the robustness stage runs the model's loop, and the
correction's loops, on the plant's arm through another (its imperfections, ``[plant]``, included).

- :class:`KinematicEngine`: the joints follow the loop exactly and the base follows from the
  conservation of momentum (:func:`~pipeline.stages.simulation.simulate_cycles`, a spatial arm's
  :func:`~pipeline.stages.spatial_simulation.simulate_spatial_cycles`);
- :class:`~pipeline.stages.dynamics.MujocoEngine`: the arm in MuJoCo under full dynamics, its joints
  driven by torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..model.arm import Arm
from ..model.planar import PlanarArm
from ..model.spatial import SpatialArm
from ..results.simulation import CycleSimulationResult
from ..settings import Conditions, PlantSettings, RobustnessSettings, SimulationSettings
from .simulation import simulate_cycles
from .spatial_simulation import simulate_spatial_cycles


class Plant(Protocol):
    """Cycles of a loop on an arm: the motion as measured."""

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> CycleSimulationResult:
        """``cycles`` cycles of ``loop`` from the base pose ``base0`` ((x0, y0, θ0) planar; position and quaternion x,
        y, z, w spatial), the motion named ``name``."""
        ...


@dataclass(frozen=True)
class Closing:
    r"""How each cycle of continuous operation ends: the joints held at the loop's start for ``time`` [s] under
    computed torque with K_p = ``kp`` [1/s²] and the critical K_d = 2√K_p [1/s].

    The loop's own feedback leaves the joints short of the start where friction sticks: near rest MuJoCo's
    frictionloss acts as a stiff damper, and the loop ends at rest, so the error the loop's gains leave there
    decays over seconds (2e-6 rad, K_p = 400 /s²). The hold's stiffer gains close it to rounding within a second
    (4e4 /s²: 3e-15 rad after 1 s), so the next cycle starts where the loop does, as a real arm's controller
    would have it, without anything being put back."""

    time: float = 1.0
    kp: float = 4e4

    @property
    def kd(self) -> float:
        """The critical 2√K_p [1/s]."""
        return 2.0 * math.sqrt(self.kp)


class Operation(Protocol):
    """A plant run cycle after cycle: each call cycles of a loop (the loop may change from one call to the next)."""

    def __call__(self, loop: PlaneLoop, name: str, cycles: int = 1) -> CycleSimulationResult:
        """``cycles`` cycles of ``loop`` from where the last call left the plant, as measured."""
        ...


class CarriedBase:
    """Cycles each from the loop's start at rest, the base where the last one left it: continuous operation for a
    plant whose only state beyond the joints' path is the base (the kinematic engine's joints follow the loop
    exactly), and the ``reset`` operation for one that has more (a MuJoCo plant's joints put back each cycle)."""

    def __init__(self, plant: Plant, base0: ArrayLike):
        self.plant, self.base = plant, np.asarray(base0, float)

    def __call__(self, loop: PlaneLoop, name: str, cycles: int = 1) -> CycleSimulationResult:
        sim = self.plant(loop, self.base, cycles, name)
        self.base = sim.trajectory.end_pose
        return sim


def operation(plant: Plant, base0: ArrayLike, mode: str = "continuous", closing: Closing | None = None) -> Operation:
    """``plant`` run cycle after cycle from the base pose ``base0``: ``continuous``, from the state each cycle left
    (a plant with state of its own offers ``operate(base0, closing)``, the MuJoCo engine's
    :class:`~pipeline.stages.dynamics.ContinuousOperation`; any other is :class:`CarriedBase`, exact where its
    joints follow the loop); ``reset``, every cycle from the loop's start at rest (:class:`CarriedBase`)."""
    operate = getattr(plant, "operate", None)
    if mode == "continuous" and operate is not None:
        return operate(base0, closing) if closing is not None else operate(base0)
    return CarriedBase(plant, base0)


def robustness_operation(plant: Plant, base0: ArrayLike, settings: RobustnessSettings) -> Operation:
    """:func:`operation` of ``plant`` from ``base0`` as ``settings`` ask: ``robustness.operation``, its cycles
    closed by ``robustness.closing_time`` and ``robustness.closing_kp``."""
    return operation(plant, base0, settings.operation, Closing(settings.closing_time, settings.closing_kp))


def joint_closure(sim: Any, loop: Any) -> float:
    """How far the cycles ``sim`` left the joints from ``loop``'s start: max |θ_end − θ_start| [rad]."""
    return float(np.max(np.abs(sim.trajectory.theta[-1] - loop.at(0.0)[0])))


class EngineType(Protocol):
    """An engine as the registry holds it."""

    def build(
        self,
        arm: Arm,
        *,
        simulation: SimulationSettings,
        conditions: Conditions,
        plant: PlantSettings | None = None,
    ) -> Plant:
        """The plant of ``arm``: cycles of ``simulation.period`` sampled ``simulation.samples_per_cycle`` times
        (and its integrator, timestep, controller), with the momentum of ``conditions``, and the
        imperfections of ``plant`` (None: an ideal arm)."""
        ...


@dataclass(frozen=True)
class KinematicEngine:
    """The joints follow the loop exactly; the base by the arm's own connection and locked inertia."""

    arm: Arm
    settings: SimulationSettings
    conditions: Conditions

    @classmethod
    def build(
        cls,
        arm: Arm,
        *,
        simulation: SimulationSettings,
        conditions: Conditions,
        plant: PlantSettings | None = None,
    ) -> KinematicEngine:
        return cls(arm, simulation, conditions)

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> Any:
        settings = replace(self.settings, cycles=cycles)
        conditions = replace(self.conditions, base=tuple(np.asarray(base0, float).tolist()))
        if isinstance(self.arm, SpatialArm):
            return simulate_spatial_cycles(self.arm, loop, settings, conditions=conditions, name=name)
        assert isinstance(self.arm, PlanarArm)
        return simulate_cycles(self.arm, loop, settings, conditions=conditions, name=name)


__all__ = [
    "CarriedBase",
    "Closing",
    "EngineType",
    "KinematicEngine",
    "Operation",
    "Plant",
    "joint_closure",
    "operation",
    "robustness_operation",
]
