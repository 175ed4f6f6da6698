"""The loop atlas: over a grid of start configurations, where a usable holonomic loop exists.

For a sweep of ``start.theta`` alone over a grid in the loop's plane (a vector ``range`` whose two
plane elements have more than one value, the other joints held), each cell is one task's loop
search at the spec's fixed area. A cell is

- :data:`NO_LOOP`: no loop of the family reaches ζ = target at this area (the traced set is empty);
- :data:`UNSAFE`: loops reach it, but every one meets the dynamic singular set or leaves the joint limits;
- :data:`BELOW`: the best loop keeps a clearance > 0 but below ``search.min_clearance``;
- :data:`SAFE`: the selected loop keeps at least ``search.min_clearance`` [rad];
- :data:`FAILED`: the task ended in an error (its row's ``error`` says which);
- :data:`PENDING`: no row yet.

The kind is the row's ``loop_search.outcome`` (:mod:`pipeline.stages.selection`).

Clearances are in rad (:mod:`pipeline.model.clearance`); the grid's orientation is the note's
(θ_p to the right, θ_q up).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model.planar import PlanarArm
from ..run.sweep_plan import SweepPlan, Vary
from ..stages.maps import curvature_map

if TYPE_CHECKING:
    from ..run.spec import Spec

PENDING, NO_LOOP, UNSAFE, BELOW, SAFE, FAILED = 0, 1, 2, 3, 4, 5
LABELS = {
    NO_LOOP: "no loop reaches ζ = target",
    UNSAFE: "every loop meets a singularity or a limit",
    BELOW: "best loop below the minimum clearance",
    SAFE: "a loop keeps the minimum clearance",
    FAILED: "the task failed (an error, not an answer)",
}
#: the cell kind of each ``loop_search.outcome``
OUTCOME_KINDS = {"safe": SAFE, "below_margin": BELOW, "no_root": NO_LOOP, "singular": UNSAFE}


@dataclass
class Atlas:
    """The atlas grid: cell [j, i] is θ_p = ``axis_p[i]``, θ_q = ``axis_q[j]``."""

    plane: tuple[int, int]  #: 0-based joints of the grid's axes
    axis_p: np.ndarray  #: (P,) rad
    axis_q: np.ndarray  #: (Q,) rad
    area: float | None = None  #: rad², the loops' area
    kind: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), int))  #: (Q, P) of PENDING … SAFE
    clearance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  #: (Q, P) rad; NaN without a loop
    curvature_zero: list[np.ndarray] = field(default_factory=list)  #: F = 0 polylines (k, 2) in (θ_p, θ_q)
    singular_set: list[np.ndarray] = field(default_factory=list)  #: det J_G = 0 polylines
    layer: float | None = None  #: rad², the swept ``loop.area`` of this atlas (None: the sweep's one atlas)

    @property
    def label(self) -> str:
        """The layer in words (empty for a sweep's one atlas)."""
        return "" if self.layer is None else f"area {self.layer:.4g} rad²"

    @property
    def slug(self) -> str:
        """The layer as an entity-path part: ``area_0.5`` (``""`` for one atlas)."""
        return "" if self.layer is None else f"area_{self.layer:.4g}"

    def __post_init__(self) -> None:
        shape = (len(self.axis_q), len(self.axis_p))
        self.kind = np.full(shape, PENDING)
        self.clearance = np.full(shape, np.nan)

    def cell(self, theta: tuple[float, ...]) -> tuple[int, int]:
        i = int(np.argmin(np.abs(self.axis_p - theta[self.plane[0]])))
        j = int(np.argmin(np.abs(self.axis_q - theta[self.plane[1]])))
        return j, i

    def add(self, theta: tuple[float, ...], row: dict[str, Any], min_clearance: float) -> None:
        """Classify one task's row into its cell."""
        j, i = self.cell(theta)
        self.kind[j, i], self.clearance[j, i] = classify(row, min_clearance)
        if self.area is None and row.get("loop_search.area") is not None:
            self.area = float(row["loop_search.area"])

    def counts(self) -> dict[str, int]:
        return {LABELS[k]: int(np.sum(self.kind == k)) for k in LABELS}


def classify(row: dict[str, Any], min_clearance: float) -> tuple[int, float]:
    """(kind, clearance [rad] or NaN) of one task's row: its ``loop_search.outcome``, or
    :data:`FAILED` for a task that ended in an error."""
    outcome = row.get("loop_search.outcome")
    if row.get("status") != "complete" or outcome not in OUTCOME_KINDS:
        return FAILED, float("nan")
    kind = OUTCOME_KINDS[outcome]
    clearance = row.get("loop_search.converged.clearance")
    return kind, float(clearance) if kind in (SAFE, BELOW) and clearance is not None else float("nan")


#: keys that may vary beside the grid: one atlas (a layer) per value
LAYER_KEY = "loop.area"


def atlas_vary(plan: SweepPlan, plane: tuple[int, int]) -> tuple[int, Vary] | None:
    """The vary table that makes the sweep an atlas (``start.theta`` on a grid of the plane), or None.
    Beside it only ``loop.area`` may vary (one atlas per area)."""
    if "search" not in plan.stages:  # one loop per cell: nothing else may vary
        return None
    grid = None
    for k, vary in enumerate(plan.varies):
        if vary.keys == ("start.theta",) and vary.axes is not None and max(plane) < len(vary.axes) and grid is None:
            moving = [e for e, axis in enumerate(vary.axes) if len(axis) > 1]
            if sorted(moving) == sorted(plane):
                grid = (k, vary)
                continue
        if vary.keys != (LAYER_KEY,):
            return None
    return grid if sum(v.keys == (LAYER_KEY,) for v in plan.varies) <= 1 else None


def layers(plan: SweepPlan) -> list[float | None]:
    """The areas of an atlas sweep's layers [rad²] (``loop.area``'s values), or [None] for one atlas."""
    for vary in plan.varies:
        if vary.keys == (LAYER_KEY,):
            return [float(v) for v in vary.values]
    return [None]


def build_atlases(
    plan: SweepPlan, plane: tuple[int, int], rows: Iterable[dict[str, Any]], min_clearance: float
) -> list[Atlas]:
    """The atlases of the rows so far, one per layer (none if the sweep is not an atlas)."""
    found = atlas_vary(plan, plane)
    if found is None:
        return []
    _, vary = found
    assert vary.axes is not None
    areas = layers(plan)
    atlases = [
        Atlas(plane, np.asarray(vary.axes[plane[0]]), np.asarray(vary.axes[plane[1]]), layer=area) for area in areas
    ]
    add_rows(atlases, rows, len(vary.axes), min_clearance)
    return atlases


def add_rows(atlases: list[Atlas], rows: Iterable[dict[str, Any]], joints: int, min_clearance: float) -> None:
    """Classify rows into their cells, each in the atlas of its ``loop.area`` (the one atlas without
    layers); ``joints``: the length of ``start.theta``."""
    areas = [atlas.layer for atlas in atlases]
    for row in rows:
        theta = tuple(row[f"start.theta.{e}"] for e in range(joints))
        layer = 0 if areas == [None] else areas.index(float(row[LAYER_KEY]))
        atlases[layer].add(theta, row, min_clearance)


def atlases_with_lines(spec: Spec, rows: list[dict[str, Any]]) -> list[Atlas]:
    """The atlases of the rows, with the F = 0 and det J_G = 0 lines of the base spec's arm (one set:
    the lines do not depend on the loops' area); none where the loop is not in a joint plane (a spatial arm's
    loop in three joints or more)."""
    assert spec.sweep is not None
    if len(spec.loop_joints) != 2:
        return []
    atlases = build_atlases(spec.sweep, spec.plane, rows, spec.search.min_clearance)
    if not atlases:
        return []

    maps = curvature_map(PlanarArm(spec.urdf, spec.robot.end_effectors), spec.theta, spec.plane, spec.maps)
    for atlas in atlases:
        atlas.curvature_zero, atlas.singular_set = maps.curvature_zero, maps.singular_set
    return atlases
