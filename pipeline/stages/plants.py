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

from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..loops.family import PlaneLoop
from ..model.arm import Arm
from ..model.planar import PlanarArm
from ..model.spatial import SpatialArm
from ..results.simulation import CycleSimulationResult
from ..settings import Conditions, PlantSettings, SimulationSettings
from .simulation import simulate_cycles
from .spatial_simulation import simulate_spatial_cycles


class Plant(Protocol):
    """Cycles of a loop on an arm: the motion as measured."""

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> CycleSimulationResult:
        """``cycles`` cycles of ``loop`` from the base pose ``base0`` ((x0, y0, θ0) planar; position and quaternion x,
        y, z, w spatial), the motion named ``name``."""
        ...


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


__all__ = ["EngineType", "KinematicEngine", "Plant"]
