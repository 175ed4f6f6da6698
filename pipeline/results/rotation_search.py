"""The spatial loop search's results: the checks of a loop, the search's iterates and root, the traced
set of loops with the target net rotation, the selection and its outcome, and the stage that holds them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..serialize import OMIT, SPREAD, Entry, present, to_json
from .search import OutcomeWords


@dataclass(frozen=True)
class SpatialLoopCheck:
    """How close a loop of a spatial arm comes to a dynamic singularity, and whether it keeps the limits."""

    singularity_margin: float  #: the smallest σ_min of J_G's task rows on the loop [m/rad]
    crosses_singularity: bool  #: σ_min below the singular threshold somewhere on the loop
    clearance: float  #: rad, joint-space distance from the singular set (:mod:`pipeline.model.spatial_clearance`)
    within_limits: bool  #: every joint inside its URDF limits along the loop

    JSON: ClassVar[tuple[Entry, ...]] = ("singularity_margin", "crosses_singularity", "clearance", "within_limits")


def spatial_loop_json(loop: Any, rotation: np.ndarray | None, joint_names: tuple[str, ...]) -> dict[str, Any]:
    """A spatial arm's loop as results.json holds it: its family, the joints it moves (by name), its
    parameters by name and its net rotation (rotation vector [rad] and angle [rad]; null where unknown)."""
    joints = getattr(loop, "joints", None) or loop.plane
    out = {"family": loop.family, "joints": [joint_names[j] for j in joints], **loop.describe()}
    out["net_rotation"] = None if rotation is None else [float(x) for x in rotation]
    out["angle"] = None if rotation is None else float(np.linalg.norm(rotation))
    return out


def empty_spatial_loop_json(loop: Any, joint_names: tuple[str, ...]) -> dict[str, Any]:
    """The keys of :func:`spatial_loop_json` with no numbers: where a search has no loop to give."""
    full = spatial_loop_json(loop, None, joint_names)
    return {k: (full[k] if k in ("family", "joints") else None) for k in full}


@dataclass
class RotationIterates:
    """Every iterate of a spatial search, for the recorders: the residual the search drives to zero is
    |log(R*ᵀ R_net)| [rad] (``zeta`` for the recorders' search plots)."""

    params: list[np.ndarray] = field(default_factory=list)  #: the family parameters p of each iterate
    rotation: list[np.ndarray] = field(default_factory=list)  #: R_net's rotation vector [rad]
    zeta: list[float] = field(default_factory=list)  #: |log(R*ᵀ R_net)| [rad]
    evaluations: list[int] = field(default_factory=list)  #: net rotations computed so far

    def add(self, params: np.ndarray, rotation: np.ndarray, residual: float, evaluations: int) -> None:
        self.params.append(np.array(params, float))
        self.rotation.append(np.array(rotation, float))
        self.zeta.append(float(residual))
        self.evaluations.append(int(evaluations))


@dataclass
class RotationSearchResult:
    """What the spatial search returns (fields in the manner of scipy's OptimizeResult)."""

    method: str
    success: bool
    message: str
    initial_loop: Any
    loop: Any  #: the last iterate (the loop with the target rotation when success)
    target: np.ndarray  #: R*'s rotation vector [rad]
    initial_rotation: np.ndarray  #: R_net of the initial loop, rotation vector [rad]
    rotation: np.ndarray  #: R_net of ``loop`` [rad]
    residual: float  #: |log(R*ᵀ R_net)| of ``loop`` [rad]
    nit: int
    nfev: int  #: net rotations computed (each with its gradient)
    tolerance: float
    equations: int  #: independent components of the net rotation the loop's joints can change (1 to 3)
    parameters: int  #: the family's free parameters at the loop's size
    initial_check: SpatialLoopCheck
    check: SpatialLoopCheck
    iterates: RotationIterates
    parameter_names: tuple[str, ...]
    joint_names: tuple[str, ...]

    JSON: ClassVar[tuple[Entry, ...]] = (
        "method",
        "success",
        "message",
        ("initial", lambda r: spatial_loop_json(r.initial_loop, r.initial_rotation, r.joint_names)),
        (
            "converged",
            lambda r: (
                spatial_loop_json(r.loop, r.rotation, r.joint_names)
                if r.success
                else empty_spatial_loop_json(r.loop, r.joint_names)
            ),
        ),
        ("last_iterate", lambda r: OMIT if r.success else spatial_loop_json(r.loop, r.rotation, r.joint_names)),
        "residual",
        ("iterations", "nit"),
        ("rotation_evaluations", "nfev"),
        "tolerance",
        "equations",
        "parameters",
        "check",
        "initial_check",
    )


@dataclass(frozen=True)
class RotationCurvePoint:
    """A loop of the traced set: its chart point, parameters, net rotation [rad], check and branch."""

    x: np.ndarray
    params: np.ndarray
    rotation: np.ndarray
    check: SpatialLoopCheck
    branch: int

    @property
    def clearance(self) -> float:
        return self.check.clearance


@dataclass
class RotationCurve:
    """The traced set of loops with the target net rotation: a curve in the family's chart where the loop
    has one free parameter more than its net rotation has equations; its branches in order."""

    branches: list[list[RotationCurvePoint]] = field(default_factory=list)
    nfev: int = 0

    @property
    def points(self) -> list[RotationCurvePoint]:
        return [p for branch in self.branches for p in branch]

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("loops", lambda c: len(c.points)),
        ("branches", lambda c: len(c.branches)),
        ("rotation_evaluations", "nfev"),
        ("clearance", lambda c: [p.clearance for p in c.points]),
    )


@dataclass
class RotationSelection(OutcomeWords):
    """The loop the later stages run, and what it is: ``outcome`` one of
    :data:`pipeline.results.search.OUTCOMES` (the planar search's, with the clearance from σ_min of J_G's
    task rows); ``success`` only for ``"safe"``."""

    mode: str  #: "nearest", "safest" or "first"
    outcome: str
    message: str
    loop: Any
    rotation: np.ndarray  #: its net rotation [rad]
    check: SpatialLoopCheck
    start_clearance: float = math.nan  #: rad
    min_clearance: float = 0.0  #: rad, ``search.min_clearance``
    margin_label: str = "σ_min(J_G)"  #: the quantity whose zeros the clearance is from

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("select", "mode"),
        "outcome",
        "summary",
        "success",
        "message",
        "start_clearance",
    )


@dataclass
class RotationSearchStage:
    """The spatial loop search stage: the first root, the traced set (where the loops form a curve), the
    selected loop."""

    section: ClassVar[str] = "loop_search"  #: its key in results.json

    result: RotationSearchResult
    curve: RotationCurve | None = None
    selection: RotationSelection | None = None

    @property
    def loop(self) -> Any:
        """The loop the later stages run: the selected one (the first root before selection)."""
        return self.selection.loop if self.selection is not None else self.result.loop

    @property
    def selected(self) -> Any | None:
        """The loop the later stages run, or None where the search found none."""
        if self.selection is None:
            return self.result.loop if self.result.success else None
        return self.selection.loop if self.selection.runnable else None

    def _converged(self) -> Any:
        sel, names = self.selection, self.result.joint_names
        if sel is None:
            return OMIT
        if sel.runnable:
            return {**spatial_loop_json(sel.loop, sel.rotation, names), "clearance": sel.clearance}
        return {**empty_spatial_loop_json(sel.loop, names), "clearance": None}

    def _net_rotation(self) -> dict[str, Any]:
        sel = self.selection
        converged = None if sel is None or not sel.runnable else [float(x) for x in sel.rotation]
        return {"initial": [float(x) for x in self.result.initial_rotation], "converged": converged}

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("method", lambda st: st.result.method),
        ("family", lambda st: st.result.loop.family),
        (
            "initial",
            lambda st: spatial_loop_json(st.result.initial_loop, st.result.initial_rotation, st.result.joint_names),
        ),
        ("target_rotation", lambda st: [float(x) for x in st.result.target]),
        ("tolerance", lambda st: st.result.tolerance),
        ("net_rotation", lambda st: st._net_rotation()),
        ("first", "result"),
        (SPREAD, present("selection")),
        ("converged", lambda st: st._converged()),
        (
            "check",
            lambda st: (
                OMIT
                if st.selection is None
                else (
                    to_json(st.selection.check) if st.selection.runnable else dict.fromkeys(to_json(st.selection.check))
                )
            ),
        ),
        ("curve", present("curve")),
    )
