"""Which figures a run has, and from which stages' results: a registry without matplotlib.

The runner decides here, cheaply, which figures are ready after each stage; the drawing itself
(:mod:`pipeline.records.figures`, which imports matplotlib) happens in the figure worker.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..results import StageResults


@dataclass(frozen=True)
class FigureKind:
    """One figure of a run: its file, how it is drawn, and from which stages' results."""

    name: str  #: file name in figures/
    draw: str  #: the drawing function's name in :mod:`pipeline.records.figures`
    needs: tuple[str, ...]  #: the StageResults fields it draws from (all final before it is drawn)
    ready: Callable[[StageResults], bool]  #: whether the results allow it


def _has(field: str) -> Callable[[StageResults], bool]:
    return lambda res: getattr(res, field) is not None


def _spatial(res: StageResults) -> bool:
    """Whether the run's arm is in the spatial model."""
    return res.arm is not None and res.arm.model == "spatial"


def _planar_has(field: str) -> Callable[[StageResults], bool]:
    return lambda res: getattr(res, field) is not None and not _spatial(res)


#: every figure, in the order the report lists them
FIGURES: tuple[FigureKind, ...] = (
    FigureKind("fig2_curvature_map.png", "figure_map", ("maps", "search"), _has("maps")),
    FigureKind("fig2_zoom.png", "figure_zoom", ("maps", "search"), _has("maps")),
    FigureKind("search_convergence.png", "figure_search", ("search",), _planar_has("search")),
    FigureKind(
        "search_curve.png",
        "figure_curve",
        ("search",),
        lambda res: res.search is not None and res.search.curve is not None and not _spatial(res),
    ),
    FigureKind(
        "fig3_end_effector.png",
        "figure_end_effector",
        ("simulation",),
        lambda res: res.simulation is not None and len(res.simulation.runs) == 2 and not _spatial(res),
    ),
    FigureKind(
        "spatial_search.png", "figure_rotation_search", ("search",), lambda res: _spatial(res) and _has("search")(res)
    ),
    FigureKind(
        "spatial_cycles.png",
        "figure_spatial_cycles",
        ("simulation",),
        lambda res: _spatial(res) and res.simulation is not None,
    ),
    FigureKind("robustness.png", "figure_robustness", ("robustness",), _planar_has("robustness")),
    FigureKind(
        "spatial_robustness.png",
        "figure_spatial_robustness",
        ("robustness",),
        lambda res: _spatial(res) and _has("robustness")(res),
    ),
    FigureKind("fig4_tracking.png", "figure_c_w", ("tracking",), _planar_has("tracking")),
    FigureKind(
        "spatial_tracking.png",
        "figure_spatial_tracking",
        ("tracking",),
        lambda res: _spatial(res) and _has("tracking")(res),
    ),
    FigureKind(
        "tracking_repetitive.png",
        "figure_repetitive",
        ("tracking",),
        lambda res: (
            res.tracking is not None
            and res.tracking.c_w.correction is not None
            and bool(res.tracking.c_w.correction.cycles)
        ),
    ),
    FigureKind(
        "tracking_circle.png",
        "figure_circle",
        ("tracking",),
        lambda res: (
            res.tracking is not None
            and res.tracking.circle is not None
            and len(res.tracking.circle.trajectory.t) > 1
            and not _spatial(res)
        ),
    ),
)
