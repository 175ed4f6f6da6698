"""The robustness stage's result: the model's loop on the plant, open loop and corrected cycle by cycle."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..loops.family import PlaneLoop
from ..serialize import Entry
from .correction import MeasuredCycle, SecantCorrection
from .simulation import CycleSimulationResult
from .tracking import TrackingResult
from .trajectory import Trajectory


@dataclass
class RobustnessResult:
    """The model's loop on the plant, open loop and corrected cycle by cycle."""

    open_loop: CycleSimulationResult  #: the model's loop, run on the plant
    tracking: TrackingResult  #: the model's C_W tracked on the plant with the model's J_G⁺
    correction: SecantCorrection  #: the cycle-to-cycle correction, each cycle as measured
    loops: list[PlaneLoop] = field(default_factory=list)  #: the loop of each corrected cycle
    corrected: Trajectory | None = None  #: every corrected cycle, end to end
    engine: str = "kinematic"  #: how the plant's cycles were run: "kinematic" or "mujoco"
    closures: list[float] = field(default_factory=list)  #: max |θ − θ_start| at each cycle's end, rad
    operation: str = "continuous"  #: "continuous" (each cycle from where the last ended) or "reset"

    section: ClassVar[str] = "robustness"

    @property
    def cycles(self) -> list[MeasuredCycle]:
        return self.correction.cycles

    @property
    def holonomic_cycles(self) -> int | None:
        """Cycles until |Δθ0| ≤ tolerance (None: not reached)."""
        return self.correction.repeat_cycle

    @property
    def tolerance(self) -> float:
        return self.correction.tolerance

    @property
    def hold(self) -> list[MeasuredCycle]:
        """The final loop's cycles run on after the correction."""
        return [c for c in self.cycles if c.phase == "hold"]

    @property
    def hold_drift(self) -> float | None:
        """The largest |Δθ0| of the hold's cycles, rad (None: no hold)."""
        return max(abs(c.theta0_change) for c in self.hold) if self.hold else None

    @property
    def theta0_drift_per_cycle(self) -> float:
        """The last holonomic-phase cycle's |Δθ0|, rad (the corrected loop's drift on the plant)."""
        holonomic = [c for c in self.cycles if c.phase == "holonomic"]
        return holonomic[-1].theta0_change if holonomic else float("nan")

    @property
    def final_attitude_error(self) -> float:
        return self.cycles[-1].attitude_error if self.cycles else 0.0

    @property
    def success(self) -> bool:
        """The loop became holonomic on the plant, the attitude came back, and every held cycle stayed holonomic
        (the attitude error after the hold is what those cycles' turns add up to: reported, not required)."""
        return self.correction.done and (self.hold_drift is None or self.hold_drift <= self.tolerance)

    JSON: ClassVar[tuple[Entry, ...]] = (
        "engine",
        ("open_loop", lambda r: r._open_loop_json()),
        ("corrected", lambda r: r._corrected_json()),
    )

    def _open_loop_json(self) -> dict[str, Any]:
        t = self.tracking
        return {
            "theta0_drift_per_cycle": self.open_loop.theta0_drift_per_cycle,
            "ee_drift_per_cycle": self.open_loop.ee_drift_per_cycle,
            "joint_drift_per_cycle": (t.joint_drift / t.cycles) if t.cycles else None,
            "tracking_cycles": t.cycles,
            "tracking_message": t.message,
            "tracking_stop": t.stop,
            "max_tracking_error": t.max_tracking_error,
        }

    def _corrected_json(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "operation": self.operation,
            "cycles": self.holonomic_cycles,
            "reoriented_cycle": self.correction.reoriented_cycle,
            "total_cycles": len(self.cycles),
            "hold_cycles": len(self.hold),
            "theta0_drift_per_cycle": self.theta0_drift_per_cycle,
            "hold_drift": self.hold_drift,
            "max_joint_closure": max(self.closures) if self.closures else None,
            "final_attitude_error": self.final_attitude_error,
            "loops": [
                {
                    "cycle": c.index,
                    "phase": c.phase,
                    **loop.describe(),
                    "target": c.target,
                    "theta0_change": c.theta0_change,
                    "attitude_error": c.attitude_error,
                    "joint_closure": closure,
                }
                for c, loop, closure in zip(self.cycles, self.loops, self.closures)
            ],
        }
