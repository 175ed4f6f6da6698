"""The cycle simulation's results: the cycles of one loop, and the stage of the initial and converged loops."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..loops.family import PlaneLoop
from ..serialize import OMIT, SPREAD, Entry, present
from .trajectory import Trajectory

#: what a plant driven by torques adds to a loop's cycles (omitted for the kinematic engine)
PLANT_ENTRIES: tuple[Entry, ...] = (
    ("max_joint_error", present("max_joint_error")),
    ("peak_torque", lambda r: OMIT if r.max_joint_error is None else list(r.peak_torque or ())),
)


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
    nfev: int  #: right-hand sides, quadrature nodes, or MuJoCo steps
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

    JSON: ClassVar[tuple[Entry, ...]] = (
        "theta0_drift_per_cycle",
        "ee_drift_per_cycle",
        ("max_momentum", lambda r: r.trajectory.max_momentum),
        ("max_com_drift", lambda r: r.trajectory.max_com_drift),
        "theta0_change_per_cycle",
        "ee_closure_per_cycle",
        "integrator",
        # with angular momentum only
        ("geometric_per_cycle", lambda r: OMIT if r.dynamic_per_cycle is None else r.geometric_per_cycle),
        ("dynamic_per_cycle", present("dynamic_per_cycle")),
        *PLANT_ENTRIES,
    )


@dataclass
class SimulationStage:
    """Cycles of the initial and of the converged loop."""

    section: ClassVar[str] = "simulation"  #: its key in results.json

    runs: list[Any]  #: :class:`CycleSimulationResult` (planar) or :class:`SpatialCycleResult` (spatial)
    cycles: int
    period: float
    engine: str = "kinematic"  #: "kinematic" or "mujoco"

    JSON: ClassVar[tuple[Entry, ...]] = (
        "cycles",
        "period",
        "engine",
        (SPREAD, lambda st: {r.name: r for r in st.runs}),
    )


@dataclass
class SpatialCycleResult:
    """Cycles of one loop of a spatial arm: the base's rotation over each cycle, the tool's drift, the checks."""

    name: str  #: which loop ("initial", "converged", ...)
    loop: Any
    cycles: int
    period: float  #: s per cycle
    trajectory: Trajectory
    rotation_per_cycle: np.ndarray  #: (cycles, 3) rad: log(R(kT)ᵀ R((k+1)T)), base coordinates at the cycle's start
    angle_per_cycle: np.ndarray  #: (cycles,) rad, each cycle's rotation angle (atan2)
    ee_closure_per_cycle: np.ndarray  #: (cycles,) m, ‖x_E((k+1)T) − x_E(kT)‖ (3-D)
    nfev: int  #: connection evaluations, or MuJoCo steps
    integrator: str
    max_joint_error: float | None = None  #: rad, max |θ − θ_d| of a plant driven by torques (None: exact)
    peak_torque: tuple[float, ...] | None = None  #: N·m per joint, of a plant driven by torques
    torques: np.ndarray | None = None  #: (T, n) N·m at the samples, of a plant driven by torques

    @property
    def rotation_drift_per_cycle(self) -> float:
        """Mean rotation angle per cycle, rad."""
        return float(np.mean(self.angle_per_cycle))

    @property
    def ee_drift_per_cycle(self) -> float:
        """Mean end-effector closure error per cycle, m."""
        return float(np.mean(self.ee_closure_per_cycle))

    JSON: ClassVar[tuple[Entry, ...]] = (
        "rotation_drift_per_cycle",
        "ee_drift_per_cycle",
        ("max_momentum", lambda r: r.trajectory.max_momentum),
        ("max_com_drift", lambda r: r.trajectory.max_com_drift),
        "rotation_per_cycle",
        "angle_per_cycle",
        "ee_closure_per_cycle",
        "integrator",
        *PLANT_ENTRIES,
    )
