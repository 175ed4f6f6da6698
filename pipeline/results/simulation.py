"""The cycle simulation's results: the cycles of one loop, and the stage of the initial and converged loops."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..loops.family import PlaneLoop
from .trajectory import Trajectory


@dataclass
class CycleSimulationResult:
    """Cycles of one loop: the base's change per cycle, the end effector's closure, the checks."""

    name: str  #: which loop ("initial", "converged", ...)
    loop: PlaneLoop
    cycles: int
    period: float  #: s per cycle
    trajectory: Trajectory
    theta0_change_per_cycle: np.ndarray  #: (cycles,) rad
    ee_closure_per_cycle: np.ndarray  #: (cycles,) m
    rhs_evaluations: int  #: right-hand sides, quadrature nodes, or MuJoCo steps
    integrator: str
    geometric_per_cycle: float | None = None  #: rad, ζ of the loop (with angular momentum only)
    dynamic_per_cycle: float | None = None  #: rad, L0 ∫ dt/I over a cycle (with angular momentum only)
    max_joint_error: float | None = None  #: rad, max |θ − θ_d| of a plant driven by torques (None: exact)
    peak_torque: tuple[float, ...] | None = None  #: N·m per joint, of a plant driven by torques
    torques: np.ndarray | None = None  #: (T, n) N·m at the samples, of a plant driven by torques

    @property
    def theta0_drift_per_cycle(self) -> float:
        """Mean θ0 change per cycle, rad."""
        return float(np.mean(self.theta0_change_per_cycle))

    @property
    def ee_drift_per_cycle(self) -> float:
        """Mean end-effector closure error per cycle, m."""
        return float(np.mean(self.ee_closure_per_cycle))

    def to_json(self) -> dict[str, Any]:
        return {
            "theta0_drift_per_cycle": self.theta0_drift_per_cycle,
            "ee_drift_per_cycle": self.ee_drift_per_cycle,
            "max_momentum": self.trajectory.max_momentum,
            "max_com_drift": self.trajectory.max_com_drift,
            "theta0_change_per_cycle": self.theta0_change_per_cycle.tolist(),
            "ee_closure_per_cycle": self.ee_closure_per_cycle.tolist(),
            "integrator": self.integrator,
            **(
                {}
                if self.dynamic_per_cycle is None
                else {"geometric_per_cycle": self.geometric_per_cycle, "dynamic_per_cycle": self.dynamic_per_cycle}
            ),
            **(
                {}
                if self.max_joint_error is None
                else {"max_joint_error": self.max_joint_error, "peak_torque": list(self.peak_torque or ())}
            ),
        }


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
