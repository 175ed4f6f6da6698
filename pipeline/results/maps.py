"""The maps stage's result: F and the singularity margin on a grid of the loop's joint plane (Fig. 2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..serialize import Entry


@dataclass
class CurvatureMap:
    plane: tuple[int, int]
    axis: np.ndarray  #: (N,) grid values of θ_p and θ_q, rad
    curvature: np.ndarray  #: (N, N) F[i_q, i_p], rad⁻¹
    singularity: np.ndarray  #: (N, N) singularity margin: det J_G [m²/rad²] (σ_min [m/rad] for n > 2)
    curvature_zero: list[np.ndarray]  #: polylines (k, 2) of F = 0 in (θ_p, θ_q)
    singular_set: list[np.ndarray]  #: polylines of det J_G = 0 (n = 2 only; σ_min never crosses 0)
    start: tuple[float, ...]  #: the configuration whose other joints the map holds fixed
    joint_names: tuple[str, ...] = ()  #: the arm's joints, in θ's order (for labels)

    section: ClassVar[str] = "maps"  #: its key in results.json

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("grid", lambda m: len(m.axis)),
        ("plane", lambda m: [i + 1 for i in m.plane]),
        ("curvature_zero_lines", lambda m: len(m.curvature_zero)),
        ("singular_lines", lambda m: len(m.singular_set)),
    )
