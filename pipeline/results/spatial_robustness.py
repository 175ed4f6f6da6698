"""The robustness stage's result for a spatial arm: the model's loop on the plant, and its correction on SO(3)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..serialize import Entry
from .rotation_correction import BroydenCorrection
from .simulation import SpatialCycleResult
from .trajectory import Trajectory


@dataclass
class SpatialRobustnessResult:
    """The model's loop on the plant, open loop, corrected cycle by cycle and held."""

    open_loop: SpatialCycleResult  #: the model's loop, run on the plant
    correction: BroydenCorrection  #: each cycle as measured, the hold's included
    loops: list[Any] = field(default_factory=list)  #: the loop of each cycle
    corrected: Trajectory | None = None  #: every corrected and held cycle, end to end
    engine: str = "kinematic"  #: how the plant's cycles were run
    closures: list[float] = field(default_factory=list)  #: max |θ − θ_start| at each cycle's end, rad
    operation: str = "continuous"  #: "continuous" (each cycle from where the last ended) or "reset"

    section: ClassVar[str] = "robustness"

    @property
    def holonomic_cycles(self) -> int | None:
        """Cycles until ‖r‖ ≤ tolerance (None: not reached)."""
        return self.correction.repeat_cycle

    @property
    def tolerance(self) -> float:
        return self.correction.tolerance

    @property
    def hold(self) -> list[Any]:
        return [c for c in self.correction.cycles if c.phase == "hold"]

    @property
    def final_rotation(self) -> float | None:
        """‖r‖ of the last cycle [rad] (None: no cycle)."""
        cycles = self.correction.cycles
        return float(np.linalg.norm(cycles[-1].rotation)) if cycles else None

    @property
    def final_attitude_error(self) -> float | None:
        cycles = self.correction.cycles
        return float(np.linalg.norm(cycles[-1].attitude_error)) if cycles else None

    @property
    def success(self) -> bool:
        """The motion repeats, the attitude came back, and every held cycle stays within the tolerance."""
        return self.correction.done and all(np.linalg.norm(c.rotation) <= self.tolerance for c in self.hold)

    JSON: ClassVar[tuple[Entry, ...]] = (
        "engine",
        ("open_loop", lambda r: r._open_loop_json()),
        ("corrected", lambda r: r._corrected_json()),
    )

    def _open_loop_json(self) -> dict[str, Any]:
        o = self.open_loop
        return {
            "rotation_drift_per_cycle": o.rotation_drift_per_cycle,
            "ee_drift_per_cycle": o.ee_drift_per_cycle,
            "rotation_per_cycle": o.rotation_per_cycle.tolist(),
        }

    def _corrected_json(self) -> dict[str, Any]:
        c = self.correction
        return {
            "success": self.success,
            "operation": self.operation,
            "cycles": self.holonomic_cycles,
            "reoriented_cycle": c.reoriented_cycle,
            "total_cycles": len(c.cycles),
            "hold_cycles": len(self.hold),
            "final_rotation": self.final_rotation,
            "final_attitude_error": self.final_attitude_error,
            "max_joint_closure": max(self.closures) if self.closures else None,
            "joint_closure": self.closures,
            "rotation_per_cycle": c.rotation_per_cycle,
            "correction": c,
        }
