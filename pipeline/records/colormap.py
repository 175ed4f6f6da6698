"""The colours of the curvature map in run.mcap and run.rrd: matplotlib's ``RdBu_r``, without matplotlib.

The figures draw F with matplotlib's ``RdBu_r`` between ±(98th percentile of |F|); the recorders give
each grid cell the same colour. matplotlib's map is ColorBrewer's 11-class RdBu (below, red to blue),
linearly interpolated into a 256-entry table that a value x ∈ [0, 1] indexes at ⌊256·x⌋; this module
builds the same table, so a run's recording needs no matplotlib import (a test checks the colours
against matplotlib's).
"""

from __future__ import annotations

import numpy as np

#: ColorBrewer RdBu, 11 classes, from dark red to dark blue (sRGB in [0, 1])
RDBU = (
    np.array(
        [
            (103, 0, 31),
            (178, 24, 43),
            (214, 96, 77),
            (244, 165, 130),
            (253, 219, 199),
            (247, 247, 247),
            (209, 229, 240),
            (146, 197, 222),
            (67, 147, 195),
            (33, 102, 172),
            (5, 48, 97),
        ]
    )
    / 255.0
)
ENTRIES = 256  #: the table's length, as matplotlib's


def _table() -> np.ndarray:
    """RdBu reversed (blue → white → red), linearly interpolated at ENTRIES points: (ENTRIES, 3)."""
    anchors = RDBU[::-1]
    x = np.linspace(0.0, 1.0, len(anchors))
    at = np.linspace(0.0, 1.0, ENTRIES)
    return np.stack([np.interp(at, x, anchors[:, k]) for k in range(3)], axis=1)


TABLE = _table()


def curvature_limit(curvature: np.ndarray) -> float:
    """Where the colours saturate: the 98th percentile of |F| [1/rad] (1 when F vanishes everywhere)."""
    return float(np.percentile(np.abs(curvature), 98)) or 1.0


def curvature_colors(curvature: np.ndarray) -> np.ndarray:
    """RGB (..., 3) in [0, 1] of F [1/rad]: white at 0, red for F > 0, blue for F < 0, saturated beyond
    ±:func:`curvature_limit`."""
    lim = curvature_limit(curvature)
    return rdbu_r(np.clip(0.5 + 0.5 * np.asarray(curvature, float) / lim, 0.0, 1.0))


def rdbu_r(x: np.ndarray) -> np.ndarray:
    """RGB (..., 3) of values x ∈ [0, 1]: the table's entry ⌊256·x⌋ (the last one for x = 1)."""
    return TABLE[np.minimum((np.asarray(x) * ENTRIES).astype(int), ENTRIES - 1)]


def curvature_rgb8(curvature: np.ndarray) -> np.ndarray:
    """:func:`curvature_colors` as 8-bit RGB (..., 3), rounded."""
    return np.round(255 * curvature_colors(curvature)).astype(np.uint8)
