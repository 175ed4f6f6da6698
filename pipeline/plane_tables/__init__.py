"""What a block of starts on one joint plane computes once: the plane's connection as a trigonometric
polynomial, and its curvature and singularity margin tabulated.

An atlas's starts differ only in the two joints of the loop plane, so every loop of every start lies
in one plane through the same held joints. The connection's polynomial
(:class:`~pipeline.plane_tables.spectrum.PlaneSpectrum`) gives the scan's signs; the curvature table
(:class:`~pipeline.plane_tables.table.PlaneTable`) the signs of F inside the loops (whether a loop
encloses F = 0); the margin table (det J_G, for an arm whose J_G is square) which traced loops surely
cross the singular set or surely keep clear of it, and where their smallest margin can be. All are
built once per worker and plane (cached), and none changes a number (the clearances are distances to the
plane's singular set, :mod:`pipeline.model.singular_set`, itself found once per plane).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

from ..model.planar import PlanarArm
from .spectrum import PlaneSpectrum
from .table import PlaneTable


@dataclass(frozen=True)
class PlaneTables:
    spectrum: PlaneSpectrum  #: (g_p, g_q) on the torus of the plane, as a trigonometric polynomial
    curvature: PlaneTable  #: F_pq on it, bilinear
    margin: PlaneTable | None  #: det J_G on it, bilinear; None where J_G is not square (σ_min is not smooth)


@functools.lru_cache(maxsize=4)
def _tables(arm: PlanarArm, start: tuple[float, ...], plane: tuple[int, int]) -> PlaneTables:
    return PlaneTables(
        PlaneSpectrum(arm, start, plane),
        PlaneTable(arm, start, plane, "curvature"),
        PlaneTable(arm, start, plane, "margin") if arm.jacobian_rows == arm.n else None,
    )


def shared_tables(arm: PlanarArm, starts: Sequence[Sequence[float]], plane: tuple[int, int]) -> PlaneTables | None:
    """The tables of the plane ``plane`` through starts (configurations that differ only in the plane's
    joints, an atlas's), or None where their other joints differ."""
    held = {tuple(v for k, v in enumerate(start) if k not in plane) for start in starts}
    if len(held) != 1:
        return None
    start = [float(v) for v in starts[0]]
    for joint in plane:
        start[joint] = 0.0
    return _tables(arm, tuple(start), plane)
