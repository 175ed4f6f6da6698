r"""Loop families: the seam between the loop search and the shape of its loops.

A **loop** is a closed path θ(t), t ∈ [0, 1], in the plane of two joints ``plane = (p, q)``
through the start configuration (θ(0) = θ(1) = start); the other joints keep their start
values. A **family** is a map p ↦ loop(p) from k named real parameters, with the derivatives
∂θ/∂p that make the gradient of ζ exact (:mod:`pipeline.loops.zeta`):

.. math:: \frac{\partial\zeta}{\partial p_i} = \oint F\,\Big(\frac{\partial\theta}{\partial p_i}
          \times\theta'\Big)\,dt .

The search moves on the loops of one **signed area** A [rad²] (ζ = 0 is trivial at A = 0):
an :class:`AreaChart` gives coordinates x on that set and dp/dx; the search takes its steps in
x, so the chart is also the step metric.

:class:`PlaneLoop` implements everything a loop needs from three family-specific methods
(``plane_points``, ``plane_tangent``, ``plane_at``): embedding in the n joints, a single-sample
fast path for ODE right-hand sides, a surface rule for ∫_D F dA that holds for any closed
curve (no star shape assumed) and interior points for the Proposition's sign test of F.

To add a family, write one module with a loop class (a :class:`PlaneLoop`), a family class
(:class:`LoopFamily`) and its spec table (a frozen dataclass of :func:`pipeline.schema.key`
fields), and add the family class to :data:`pipeline.loops.FAMILIES`.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..model.configurations import plane_configurations

TWO_PI = 2.0 * math.pi
SURFACE_NODES = (24, 96)  #: (Gauss–Legendre along each strip, trapezoid nodes on the boundary)
BOUNDARY_SAMPLES = 256  #: samples of the boundary for the interior test and the singularity check


@functools.lru_cache(maxsize=8)
def _gauss_legendre(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [−1, 1] (numpy's ``leggauss``, computed once per count)."""
    g, w = np.polynomial.legendre.leggauss(nodes)
    g.flags.writeable = w.flags.writeable = False
    return g, w


def _winding_numbers(polygon: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Winding number of the closed polygon (V, 2) around each point (M, 2) (batched)."""
    d = polygon[None, :, :] - points[:, None, :]
    nxt = np.roll(d, -1, axis=1)
    cross = d[..., 0] * nxt[..., 1] - d[..., 1] * nxt[..., 0]
    dot = np.sum(d * nxt, axis=-1)
    return np.rint(np.sum(np.arctan2(cross, dot), axis=1) / TWO_PI).astype(int)


def self_crossings(polygon: np.ndarray) -> int:
    """How many pairs of non-adjacent edges of the closed polygon (V, 2) cross (0: a simple loop).

    Edges i and j cross where the ends of each lie strictly on opposite sides of the other
    (orientation signs of the 2-D cross products); all pairs at once."""
    a = np.asarray(polygon, float)
    b = np.roll(a, -1, axis=0)
    d = b - a  # (V, 2) edge vectors

    def side(k: np.ndarray, pts: np.ndarray) -> np.ndarray:  # cross(d_k, pts - a_k) for every k and point
        rel = pts[None, :, :] - a[:, None, :]
        return d[:, None, 0] * rel[..., 1] - d[:, None, 1] * rel[..., 0]

    idx = np.arange(len(a))
    s_a, s_b = side(idx, a), side(idx, b)  # (edge k, edge j's start / end)
    straddle = s_a * s_b < 0  # edge j's ends on opposite sides of edge k's line
    cross = straddle & straddle.T
    v = len(a)
    i, j = np.triu_indices(v, 2)
    keep = ~((i == 0) & (j == v - 1))  # the last edge meets the first at the start
    return int(np.count_nonzero(cross[i[keep], j[keep]]))


@dataclass(frozen=True)
class PlaneLoop(ABC):
    """A closed path in the (θ_p, θ_q) plane through ``start``, embedded in the n joints."""

    start: tuple[float, ...]  #: joint angles at t = 0 (all n joints), rad
    plane: tuple[int, int]  #: 0-based indices of the two joints the loop moves

    family: ClassVar[str]

    # ---------------------------------------------------------------- the family's part
    @abstractmethod
    def plane_points(self, t: ArrayLike) -> np.ndarray:
        """Points (..., 2) of the loop in its plane at t (...), rad."""

    @abstractmethod
    def plane_tangent(self, t: ArrayLike) -> np.ndarray:
        """θ′(t) = dθ/dt (..., 2) in the plane, rad per unit t."""

    @abstractmethod
    def plane_at(self, t: float) -> tuple[float, float, float, float]:
        """(θ_p, θ_q, θ_p′, θ_q′) at one t, on Python floats (the ODE fast path)."""

    @property
    @abstractmethod
    def area(self) -> float:
        """Signed enclosed area ½∮(θ_p dθ_q − θ_q dθ_p), rad² (> 0 counter-clockwise)."""

    @property
    @abstractmethod
    def params(self) -> np.ndarray:
        """The family parameters p of this loop (k,)."""

    @property
    @abstractmethod
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the entries of :attr:`params`."""

    @abstractmethod
    def make_family(self) -> Any:
        """The family this loop belongs to (same start, plane and structure): a :class:`LoopFamily`."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The parameters by name, as plain JSON values (``a``, ``b``, ``phi``; ``cos``, ``sin``)."""

    # ---------------------------------------------------------------- shared
    @property
    def simple(self) -> bool:
        """Whether the loop does not cross itself (:data:`BOUNDARY_SAMPLES` samples). Only then is
        :attr:`area` the area it encloses; a crossing loop's signed area weights each region by
        its winding number."""
        return self_crossings(self.plane_points(np.arange(BOUNDARY_SAMPLES) / BOUNDARY_SAMPLES)) == 0

    @property
    def start_in_plane(self) -> np.ndarray:
        return np.array([self.start[self.plane[0]], self.start[self.plane[1]]])

    def embed(self, plane_points: np.ndarray) -> np.ndarray:
        """Joint angles (..., n): the start configuration with the plane's two joints replaced."""
        return plane_configurations(np.asarray(self.start, float), self.plane, np.asarray(plane_points, float))

    def points(self, t: ArrayLike) -> np.ndarray:
        """Joint angles θ(t) (..., n)."""
        return self.embed(self.plane_points(t))

    def tangent(self, t: ArrayLike) -> np.ndarray:
        """θ′(t) (..., n): zero for the joints outside the plane."""
        tan = self.plane_tangent(t)
        out = np.zeros(tan.shape[:-1] + (len(self.start),))
        p, q = self.plane
        out[..., p], out[..., q] = tan[..., 0], tan[..., 1]
        return out

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """θ(t) and θ′(t), each (n,), at one t (the same numbers as :meth:`points`, :meth:`tangent`)."""
        x, y, dx, dy = self.plane_at(t)
        theta = np.array(self.start, float)
        rate = np.zeros(len(self.start))
        p, q = self.plane
        theta[p], theta[q], rate[p], rate[q] = x, y, dx, dy
        return theta, rate

    def surface_quadrature(self, nodes: tuple[int, int] = SURFACE_NODES) -> tuple[np.ndarray, np.ndarray]:
        r"""Points (N, M, n) and weights (N, M) with :math:`\sum w\,f \approx \int_D f\,dA` for smooth f.

        Strips: with :math:`\Phi(x, y) = \int_c^x f(s, y)\,ds` from a fixed line x = c, Green's
        theorem gives :math:`\int_D f\,dA = \oint \Phi\,dy`; the trapezoid rule on the boundary
        (N nodes) and Gauss–Legendre along each strip (M nodes) make it exact to rounding for
        smooth f, for any closed curve (the winding number weights a self-crossing one). Strip
        points may lie outside D: f must be smooth there too, as F is on the whole torus.
        """
        along, boundary = nodes
        t = np.arange(boundary) / boundary
        xy, tangent = self.plane_points(t), self.plane_tangent(t)
        c = float(np.mean(xy[:, 0]))
        g, w = _gauss_legendre(along)
        sigma, w = 0.5 * (g + 1.0), 0.5 * w
        span = xy[:, 0] - c
        strip = np.empty((boundary, along, 2))
        strip[..., 0] = c + span[:, None] * sigma[None, :]
        strip[..., 1] = xy[:, 1][:, None]
        weights = (span * tangent[:, 1] / boundary)[:, None] * w[None, :]
        return self.embed(strip), weights

    def interior_points(self, grid: int = 14, boundary_samples: int = 64) -> np.ndarray:
        """Joint angles (M, n) of a grid × grid lattice over the loop's bounding box, kept where
        the loop (as a polygon of ``boundary_samples`` vertices) winds around them, and those
        boundary samples themselves (:func:`interior_points_of`)."""
        return interior_points_of([self], grid, boundary_samples)[0]


def plane_points_of(loops: Sequence[PlaneLoop], t: np.ndarray) -> np.ndarray:
    """The plane points (R, N, 2) of R loops at t (N,): one pass where their family has one
    (``plane_points_many``), else loop by loop; the same numbers either way."""
    many = getattr(type(loops[0]), "plane_points_many", None)
    if many is not None and all(type(loop) is type(loops[0]) for loop in loops):
        return np.asarray(many(loops, t))
    return np.stack([loop.plane_points(t) for loop in loops])


def plane_tangents_of(loops: Sequence[PlaneLoop], t: np.ndarray) -> np.ndarray:
    """The plane tangents (R, N, 2) of R loops at t (N,), as :func:`plane_points_of`."""
    many = getattr(type(loops[0]), "plane_tangent_many", None)
    if many is not None and all(type(loop) is type(loops[0]) for loop in loops):
        return np.asarray(many(loops, t))
    return np.stack([loop.plane_tangent(t) for loop in loops])


def points_of(loops: Sequence[PlaneLoop], t: np.ndarray) -> np.ndarray:
    """Joint angles (R, N, n) of R loops in one plane at t (N,): :meth:`PlaneLoop.points` of each."""
    return embed_many(loops, plane_points_of(loops, t))


def embed_many(loops: Sequence[PlaneLoop], plane_points: np.ndarray) -> np.ndarray:
    """:meth:`PlaneLoop.embed` of each loop's plane points (R, ..., 2), its own start for the other joints."""
    starts = np.array([loop.start for loop in loops], float)
    starts = starts.reshape((len(loops),) + (1,) * (plane_points.ndim - 2) + (-1,))  # against (R, ..., 2)
    return plane_configurations(starts, loops[0].plane, plane_points)


def interior_points_of(loops: Sequence[PlaneLoop], grid: int = 14, boundary_samples: int = 64) -> list[np.ndarray]:
    """The interior points of R loops in one plane (:meth:`PlaneLoop.interior_points`), the lattices
    and inside tests of all of them in one pass. Inside: for a convex boundary polygon (an ellipse's
    samples) the points on the inner side of every edge (:func:`_convex_inside`), else a non-zero
    winding number (the same set, but for points on an edge)."""
    boundary = plane_points_of(loops, np.arange(boundary_samples) / boundary_samples)  # (R, V, 2)
    lo, hi = boundary.min(axis=1), boundary.max(axis=1)
    axes = [lo[:, i, None] + (hi - lo)[:, i, None] * (np.arange(grid) + 0.5)[None] / grid for i in range(2)]
    lattice = np.stack(np.broadcast_arrays(axes[0][:, None, :], axes[1][:, :, None]), -1).reshape(len(loops), -1, 2)
    edge = np.roll(boundary, -1, axis=1) - boundary
    turn = edge[..., 0] * np.roll(edge[..., 1], -1, axis=1) - edge[..., 1] * np.roll(edge[..., 0], -1, axis=1)
    left, right = np.all(turn > 0, axis=1), np.all(turn < 0, axis=1)
    convex = np.flatnonzero(left | right)
    inside = np.zeros(lattice.shape[:2], bool)
    if len(convex):
        inside[convex] = _convex_inside(
            boundary[convex], edge[convex], lattice[convex], rows=axes[1][convex], left=left[convex]
        )
    for k in np.flatnonzero(~(left | right)):
        inside[k] = _winding_numbers(boundary[k], lattice[k]) != 0
    return [loop.embed(np.vstack([lattice[k][inside[k]], boundary[k]])) for k, loop in enumerate(loops)]


def _convex_inside(
    boundary: np.ndarray, edge: np.ndarray, lattice: np.ndarray, rows: np.ndarray, *, left: np.ndarray
) -> np.ndarray:
    """Which lattice points (R, G·G, 2) (row by row at heights ``rows`` (R, G)) lie strictly on the
    inner side of every edge of convex polygons (R, V, 2) turning left (or right) (R,).

    A row meets a convex polygon in one interval; points farther than a rounding margin inside or
    outside it are decided by it, and the few within the margin, or on a row within the margin of a
    vertex, by the side of every edge
    (e × (x − b) > 0 turning left, < 0 turning right), as if every point were."""
    count, grid = rows.shape
    y0, y1 = boundary[:, None, :, 1], boundary[:, None, :, 1] + edge[:, None, :, 1]  # (R, 1, V)
    y = rows[:, :, None]  # (R, G, 1)
    meets = (np.minimum(y0, y1) <= y) & (y <= np.maximum(y0, y1)) & (edge[:, None, :, 1] != 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = boundary[:, None, :, 0] + (y - y0) / edge[:, None, :, 1] * edge[:, None, :, 0]  # (R, G, V)
    start = np.where(meets, at, np.inf).min(axis=-1)  # (R, G)
    end = np.where(meets, at, -np.inf).max(axis=-1)
    scale = np.abs(boundary).max(axis=(1, 2)) + 1.0  # the coordinates' size [rad]
    margin = 1e-9 * scale[:, None, None]
    x = lattice[..., 0].reshape(count, grid, grid)
    clearly_in = (x > start[..., None] + margin) & (x < end[..., None] - margin)
    clearly_out = (x < start[..., None] - margin) | (x > end[..., None] + margin)
    # a row through a vertex (or along an edge) may have points on an edge inside its interval
    at_vertex = np.any(np.abs(y - y0) <= margin, axis=-1)  # (R, G)
    clearly_in &= ~at_vertex[..., None]
    clearly_out &= ~at_vertex[..., None]
    inside = clearly_in.reshape(count, -1)
    near_r, near_m = np.nonzero(~(clearly_in | clearly_out).reshape(count, -1))
    if len(near_r):
        rel = lattice[near_r, near_m][:, None, :] - boundary[near_r]  # (K, V, 2)
        side = edge[near_r, :, 0] * rel[..., 1] - edge[near_r, :, 1] * rel[..., 0]
        inside[near_r, near_m] = np.where(left[near_r], np.all(side > 0, axis=1), np.all(side < 0, axis=1))
    return inside


class AreaChart(Protocol):
    """Coordinates x (m,) on the loops of a family with one signed area; the search's metric."""

    @property
    def x0(self) -> np.ndarray:
        """The coordinates of the loop the chart was made at."""
        ...

    def params(self, x: np.ndarray) -> np.ndarray:
        """p(x) (k,), a loop of the chart's area."""
        ...

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """dp/dx (k, m)."""
        ...

    def valid(self, x: np.ndarray) -> bool:
        """False where the loop collapses (a zero axis, a non-finite value)."""
        ...


class FamilyType(Protocol):
    """A family class as the spec sees it: its name, its ``[loop]`` table, and a constructor."""

    @property
    def name(self) -> str: ...

    @property
    def Table(self) -> type: ...

    def from_table(self, table: Any, start: Sequence[float], plane: tuple[int, int]) -> tuple[LoopFamily, np.ndarray]:
        """The family through ``start`` in ``plane`` and the parameters of the table's loop."""
        ...


class LoopFamily(Protocol):
    """A family of loops through one start configuration in one joint plane."""

    name: ClassVar[str]

    def loop(self, p: np.ndarray) -> PlaneLoop:
        """The loop of parameters p (k,)."""
        ...

    def parameter_derivatives(self, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        """∂θ/∂p_i (k, ..., 2) in the plane at t (...)."""
        ...

    def chart(self, p: np.ndarray, metric: str) -> AreaChart:
        """Coordinates on the loops with the area of loop(p), measured in ``metric``."""
        ...
