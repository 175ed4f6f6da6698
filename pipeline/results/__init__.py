"""What the stages return: plain dataclasses of numbers, arrays and loops, one module per stage.

These modules import numpy and the loop families only (never scipy, Pinocchio or MuJoCo), so a
record worker reads the stages' own result objects, methods and properties included, as they were
pickled: the figures (:mod:`pipeline.records.figures`) and the recorders take them as they are.
Each result has its ``section`` (its key in results.json) and its ``JSON`` entries, which the one
serializer (:mod:`pipeline.serialize`) writes.
:class:`StageResults` is what a run's figures read: every stage's result as it stands.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..loops.family import PlaneLoop
from .maps import CurvatureMap
from .robustness import RobustnessResult
from .search import SearchStage
from .simulation import SimulationStage
from .tracking import TrackingStage


@dataclass
class StageResults:
    """Every stage's result as it stands (None before the stage has run), without the arm's model."""

    spec: Any  #: the run's :class:`~pipeline.run.spec.Spec` (validated, plain data)
    initial_loop: PlaneLoop
    maps: CurvatureMap | None = None
    search: SearchStage | None = None
    simulation: SimulationStage | None = None
    tracking: TrackingStage | None = None
    robustness: RobustnessResult | None = None


__all__ = ["StageResults"]
