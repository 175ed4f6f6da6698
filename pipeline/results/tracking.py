"""Workspace tracking's results: one tracked path, where a singularity stopped it, and the stage."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..serialize import OMIT, SPREAD, Entry, present
from .correction import SecantCorrection
from .spatial_tracking import SpatialTrackingResult
from .trajectory import Trajectory


@dataclass(frozen=True)
class SingularityStop:
    """Where tracking met a dynamic singularity: the state at the stop."""

    t: float  #: s
    theta0: float  #: rad
    theta: tuple[float, ...]  #: rad
    margin: float  #: the margin there (= the threshold), m²/rad² or m/rad
    label: str  #: "det J_G" or "σ_min(J_G)"

    @property
    def message(self) -> str:
        return (
            f"dynamic singularity reached at t = {self.t:.4f} s, θ = ({', '.join(f'{x:.4f}' for x in self.theta)})"
            f" rad, θ0 = {self.theta0:.4f} rad (|{self.label}| fell to {abs(self.margin):g})"
        )

    JSON: ClassVar[tuple[Entry, ...]] = ("t", "theta0", "theta", "margin")


@dataclass
class TrackingResult:
    """Tracking of one closed workspace path."""

    name: str  #: "C_W" or "circle"
    law: str  #: the tracking law's name
    success: bool
    message: str
    cycles: int  #: whole cycles completed
    period: float
    gain: float  #: feedback gain K, 1/s
    trajectory: Trajectory
    reference: np.ndarray  #: (T, 2) x_d at the samples, m
    tracking_error: np.ndarray  #: (T,) ‖x_E − x_d‖, m
    state_per_cycle: np.ndarray  #: (cycles + 1, n + 1) θ0, θ at the start of each cycle
    min_singularity_margin: float  #: smallest |margin| at the samples (m²/rad² or m/rad)
    stop: SingularityStop | None  #: where a dynamic singularity stopped the motion
    nfev: int  #: right-hand sides of the motion's ODE
    correction: SecantCorrection | None = None  #: the repetitive law's cycle-to-cycle correction
    end_effector: str | None = None  #: the end effector that tracked the path (None: the arm has one)
    end_effector_index: int = 0  #: its index among the arm's end effectors (the trajectory's end_effectors)
    held: tuple[str, ...] = ()  #: the end effectors held still
    margin_quantity: str = "det J_G"  #: what min_singularity_margin is, of the task's rows
    margin_unit: str = "m²/rad²"

    @property
    def theta0_change_per_cycle(self) -> np.ndarray:
        """(cycles,) Δθ0 over each completed cycle, rad."""
        return np.diff(self.state_per_cycle[:, 0])

    @property
    def joint_drift(self) -> np.ndarray:
        """(n + 1,) Δθ0, Δθ1, ..., Δθn after the last completed cycle, rad."""
        return self.state_per_cycle[-1] - self.state_per_cycle[0]

    @property
    def max_tracking_error(self) -> float:
        return float(np.max(self.tracking_error))

    JSON: ClassVar[tuple[Entry, ...]] = (
        "law",
        "success",
        "message",
        "cycles",
        "gain",
        "joint_drift",
        "max_tracking_error",
        "min_singularity_margin",
        ("max_momentum", lambda t: t.trajectory.max_momentum),
        "state_per_cycle",
        "stop",
        "theta0_change_per_cycle",
        "correction",
        # a multi-frame arm: which end effector tracked, which were held, and what
        # min_singularity_margin measures (the task's rows of J_G, not the whole stack)
        ("end_effector", present("end_effector")),
        ("held", lambda t: OMIT if t.end_effector is None else t.held),
        (
            "singularity_margin",
            lambda t: OMIT if t.end_effector is None else {"quantity": t.margin_quantity, "unit": t.margin_unit},
        ),
    )


@dataclass
class TrackingStage:
    """Tracking of C_W (the image of the converged loop) and of the circle; under the repetitive law,
    C_W by the pseudoinverse too, from the same start, for comparison (a planar arm's
    :class:`TrackingResult` each, or a spatial arm's
    :class:`~pipeline.results.spatial_tracking.SpatialTrackingResult`)."""

    section: ClassVar[str] = "tracking"  #: its key in results.json

    c_w: TrackingResult | SpatialTrackingResult
    circle: TrackingResult | SpatialTrackingResult | None
    pseudoinverse: TrackingResult | SpatialTrackingResult | None = None
    start: tuple[float, ...] | None = None  #: the tracking start when moved by tracking.start_offset, rad

    @property
    def runs(self) -> list[TrackingResult | SpatialTrackingResult]:
        return [t for t in (self.c_w, self.pseudoinverse, self.circle) if t is not None]

    JSON: ClassVar[tuple[Entry, ...]] = (
        (SPREAD, "c_w"),
        ("start", present("start")),
        ("pseudoinverse", present("pseudoinverse")),
        ("circle", present("circle")),
    )
