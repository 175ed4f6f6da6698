"""Workspace tracking of a spatial arm: one tracked 3-D path, and where a dynamic singularity stopped it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..serialize import OMIT, Entry, present
from .trajectory import Trajectory


@dataclass(frozen=True)
class SpatialSingularityStop:
    """Where tracking in 3-D met a dynamic singularity: the state at the stop."""

    t: float  #: s
    theta: tuple[float, ...]  #: rad
    attitude: tuple[float, ...]  #: the base's quaternion (x, y, z, w)
    margin: float  #: σ_min of the task's rows there (= the threshold) [m/rad]
    label: str = "σ_min(J_G)"

    @property
    def message(self) -> str:
        return (
            f"dynamic singularity reached at t = {self.t:.4f} s, θ = ({', '.join(f'{x:.4f}' for x in self.theta)})"
            f" rad ({self.label} of the task's rows fell to {abs(self.margin):g} m/rad)"
        )

    JSON: ClassVar[tuple[Entry, ...]] = ("t", "theta", "attitude", "margin")


@dataclass
class SpatialTrackingResult:
    """Tracking of one closed tool path in space (:mod:`pipeline.stages.spatial_tracking`)."""

    name: str  #: "C_W", "C_W_pseudoinverse" or "circle"
    law: str  #: the tracking law's name
    success: bool
    message: str
    cycles: int  #: whole cycles completed
    period: float  #: s
    gain: float  #: feedback gain K on the tool's position error [1/s]
    task: str  #: "position" (the tool's point) or "pose" (its orientation held too)
    trajectory: Trajectory
    reference: np.ndarray  #: (T, 3) x_d at the samples [m]
    tracking_error: np.ndarray  #: (T,) ‖x_E − x_d‖ [m]
    theta_per_cycle: np.ndarray  #: (cycles + 1, n) the joints at the start of each cycle [rad]
    rotation_per_cycle: np.ndarray  #: (cycles, 3) log(R_kᵀ R_k+1), the base's rotation over each cycle [rad]
    min_singularity_margin: float  #: smallest σ_min of the task's rows at the samples [m/rad]
    stop: SpatialSingularityStop | None  #: where a dynamic singularity stopped the motion
    nfev: int  #: right-hand sides of the motion's ODE
    end_effector: str | None = None  #: the end effector that tracked (None: the arm has one)
    end_effector_index: int = 0  #: its index among the arm's end effectors
    held: tuple[str, ...] = ()  #: the end effectors held still
    correction: None = None  #: a planar law's cycle-to-cycle correction; none in 3-D

    @property
    def joint_drift_per_cycle(self) -> np.ndarray:
        """(cycles,) max |θ_k+1 − θ_k| over the joints, each cycle [rad]: zero where the joints repeat."""
        return np.max(np.abs(np.diff(self.theta_per_cycle, axis=0)), axis=1, initial=0.0)

    @property
    def joint_drift(self) -> np.ndarray:
        """(n,) θ after the last completed cycle less θ at the start [rad]."""
        return self.theta_per_cycle[-1] - self.theta_per_cycle[0]

    @property
    def rotation_drift_per_cycle(self) -> float | None:
        """‖log R_kᵀR_k+1‖ of the last completed cycle [rad] (None: no cycle completed)."""
        return float(np.linalg.norm(self.rotation_per_cycle[-1])) if len(self.rotation_per_cycle) else None

    @property
    def max_tracking_error(self) -> float:
        return float(np.max(self.tracking_error))

    JSON: ClassVar[tuple[Entry, ...]] = (
        "law",
        "success",
        "message",
        "cycles",
        "gain",
        "task",
        "max_tracking_error",
        "min_singularity_margin",
        ("max_momentum", lambda t: t.trajectory.max_momentum),
        "joint_drift",
        "joint_drift_per_cycle",
        "rotation_per_cycle",
        "rotation_drift_per_cycle",
        "theta_per_cycle",
        "stop",
        ("end_effector", present("end_effector")),
        ("held", lambda t: OMIT if t.end_effector is None else t.held),
    )


__all__ = ["SpatialSingularityStop", "SpatialTrackingResult"]
