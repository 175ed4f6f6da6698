"""What the stages return: plain dataclasses of numbers, arrays and loops, one module per stage.

These modules import numpy and the loop families only (never scipy, Pinocchio or MuJoCo), so a
record worker reads the stages' own result objects, methods and properties included, as they were
pickled: the figures (:mod:`pipeline.records.figures`) and the recorders take them as they are.
Each result has its ``section`` (its key in results.json) and its ``JSON`` entries, which the one
serializer (:mod:`pipeline.serialize`) writes.
:class:`StageResults` is what a run's figures and report read: every stage's result as it stands, and
the arm's summary (:class:`ArmSummary`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ..model.arm import Arm
from ..model.singularity import margin_label, margin_unit
from ..serialize import OMIT, Entry
from .maps import CurvatureMap
from .robustness import RobustnessResult
from .simulation import SimulationStage
from .spatial_robustness import SpatialRobustnessResult
from .tracking import TrackingStage


@dataclass(frozen=True)
class ArmSummary:
    """What a run's records say of its arm: plain data, without the model (results.json's ``robot``)."""

    urdf: str
    end_effectors: tuple[str, ...]
    joints: tuple[str, ...]
    bodies: tuple[tuple[str, float, float], ...]  #: (name, mass [kg], izz [kg·m²]) of each body
    total_mass: float  #: kg
    margin_quantity: str  #: what the singularity margin is ("det J_G", "σ_min(J_G)")
    margin_unit: str
    model: str = "planar"  #: "planar" or "spatial"
    inertias: tuple[list[list[float]], ...] = ()  #: a spatial arm's bodies' inertia tensors about their CoMs [kg·m²]
    locked: tuple[tuple[str, float], ...] = ()  #: the locked joints and their values [rad, m]

    @classmethod
    def of(cls, arm: Arm) -> ArmSummary:
        bodies = getattr(arm, "bodies", ())
        if arm.kind == "spatial":
            task = getattr(arm, "task", "position")
            quantity, unit = f"σ_min(J_G {task} rows)", "m/rad" if task == "position" else "m/rad and rad/rad"
            moments = tuple((b.name, b.mass, float(b.inertia[2, 2])) for b in bodies)
            spatial = ("spatial", tuple(b.inertia.tolist() for b in bodies), tuple(arm.description.locked.items()))
        else:
            quantity, unit = margin_label(arm.n, arm.jacobian_rows), margin_unit(arm.n, arm.jacobian_rows)
            moments = tuple((b.name, b.mass, b.izz) for b in bodies)
            spatial = ("planar", (), ())
        return cls(
            str(arm.urdf_path), arm.end_effectors, arm.joint_names, moments, arm.total_mass, quantity, unit, *spatial
        )

    def _bodies(self) -> list[dict[str, Any]]:
        if self.model == "planar":
            return [{"name": n, "mass": m, "izz": i} for n, m, i in self.bodies]
        return [{"name": n, "mass": m, "inertia": t} for (n, m, _), t in zip(self.bodies, self.inertias)]

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("model", lambda a: OMIT if a.model == "planar" else a.model),
        "urdf",
        ("end_effector", lambda a: a.end_effectors[0] if len(a.end_effectors) == 1 else list(a.end_effectors)),
        ("joints", lambda a: list(a.joints)),
        ("locked_joints", lambda a: dict(a.locked) if a.locked else OMIT),
        ("bodies", lambda a: a._bodies()),
        "total_mass",
        ("singularity_margin", lambda a: {"quantity": a.margin_quantity, "unit": a.margin_unit}),
    )


@dataclass
class StageResults:
    """Every stage's result as it stands (None before the stage has run), without the arm's model."""

    spec: Any  #: the run's :class:`~pipeline.run.spec.Spec` (validated, plain data)
    initial_loop: Any  #: a :class:`~pipeline.loops.family.PlaneLoop`, or a spatial arm's loop in any joints
    maps: CurvatureMap | None = None
    search: Any = None  #: :class:`~pipeline.results.search.SearchStage` or a spatial arm's ``RotationSearchStage``
    simulation: SimulationStage | None = None
    tracking: TrackingStage | None = None
    robustness: RobustnessResult | SpatialRobustnessResult | None = None
    arm: ArmSummary | None = None  #: the arm the stages ran on


__all__ = ["ArmSummary", "StageResults"]
