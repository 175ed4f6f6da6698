r"""The singular set of a joint plane, and the exact distance to it: the clearance.

A loop moves two joints (θ_p, θ_q), the others held at the start's values; its **plane** is every
configuration of those two joints, a torus of period 2π in each revolute joint (a prismatic joint's
axis spans its limits). The **singular set** Z of the plane is where the singularity margin m
(:mod:`pipeline.model.singularity`) vanishes: det J_G = 0 where J_G is square (curves, across which
det J_G changes sign), σ_min(J_G) = 0 otherwise (isolated points where the rows lose rank, generically
none: for n > 2 a 2 × n J_G loses rank only where all its 2 × 2 minors vanish at once).

**Finding Z.** m on a :data:`GRID` × :data:`GRID` grid of the plane, once per arm, plane and held joints
(cached). Every grid edge across which det J_G changes sign holds a point of Z, found by regula falsi on
the edge; every grid point where |m| is a local minimum without a sign change nearby is refined by
least squares (``scipy.optimize.least_squares``) on m (square J_G) or on Jᵀu with ‖u‖ = 1 (the
rows' loss of rank, σ_min = 0), and kept where the margin found vanishes to rounding
(:data:`ZERO_MARGIN` of the margin's scale): a component of Z smaller than a grid cell, a tangency, an
isolated singular point. The points of Z found go into a k-d tree (``scipy.spatial.cKDTree``, periodic
in the revolute joints).

**The foot point.** The nearest point z of Z to a plane point q: from the tree's nearest points,
Newton's method on

.. math:: m(z) = 0, \qquad (q - z) \times \nabla m(z) = 0

(on the set, and q on its normal there; the Hessian of m by differences), every point on its own until
|m(z)|/‖∇m‖ and the offset from the normal are at rounding; where Newton's step is longer than a grid
cell or a quarter of the distance, the step onto m = 0 along the gradient and along the tangent to the
foot of q instead,

.. math:: z \leftarrow z - \frac{m(z)}{\|\nabla m\|^2}\,\nabla m, \qquad
          z \leftarrow z + \big((q - z)\cdot \hat t\big)\,\hat t \quad (\hat t \perp \nabla m).

Then |q − z| is the distance [rad]. An isolated singular point is its own foot.

**The clearance of a loop** is the smallest distance from the loop's curve to Z: the distances of those
samples that can be the nearest (their distance to the points of Z found, which is at most a grid cell's
diagonal more), then each local minimum among them refined along the curve (regula falsi on the
distance's derivative, the loop's own tangent), so that the same loop gets the same number however it
is sampled. It is never more than the plane's diameter (π√2 on the torus); where the plane holds no
singular configuration there is no distance (:attr:`SingularSet.empty`, with the reason in words). The
first-order |m|/‖∇m‖ of :mod:`pipeline.model.clearance` is only the optimal loop's smooth stand-in for it.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from .singularity import SINGULAR_THRESHOLD, margin_label, singularity_margin

GRID = 256  #: grid points per axis of the plane on which Z is found
FD_STEP = 1e-5  #: rad, central-difference step of ∇m at the foot points
ZERO_MARGIN = 1e-12  #: a refined margin at most this fraction of the margin's scale vanishes (rounding)
FOOT_STEPS = 60  #: the most foot-point iterations
FOOT_TOLERANCE = 1e-13  #: rad: |m|/‖∇m‖ at a converged foot point
SLIDE_TOLERANCE = 1e-9  #: rad: the tangential offset of a converged foot point (the distance moves by its square)
CANDIDATES = 6  #: nearest points of Z refined per query, and a loop's nearest local minima refined along it
LOOP_SAMPLES = 64  #: samples of a loop whose distances are taken exactly before the refinement along it
CURVE_STEPS = 40  #: the most regula falsi steps along a loop's curve


@dataclass(frozen=True)
class Nearest:
    """The nearest singular configurations of plane points."""

    distance: np.ndarray  #: (N,) rad (inf where the plane holds no singular configuration)
    foot: np.ndarray  #: (N, 2) the nearest point of Z (nan where there is none)


class SingularSet:
    """Z of one joint plane of an arm (module doc): :meth:`of` builds or reuses it."""

    def __init__(self, arm: Any, plane: tuple[int, int], held: Sequence[float] | np.ndarray):
        self.arm, self.plane = arm, (int(plane[0]), int(plane[1]))
        self.held = np.asarray(held, float).copy()
        limits = np.asarray(arm.joint_limits, float)[list(self.plane)]
        kinds = [arm.description.arm_joints[j].type for j in self.plane]
        self.periodic = all(kind != "prismatic" for kind in kinds)
        if self.periodic:
            self.low, self.span = np.zeros(2), np.full(2, 2 * math.pi)
        else:  # an axis along a prismatic joint spans its limits; a revolute one its turn
            self.low = np.where(np.isfinite(limits[:, 0]) & (np.array(kinds) == "prismatic"), limits[:, 0], 0.0)
            self.span = np.where(np.array(kinds) == "prismatic", limits[:, 1] - limits[:, 0], 2 * math.pi)
        self.square = arm.jacobian_rows == arm.n
        self.label = margin_label(arm.n, arm.jacobian_rows)
        axes = [self.low[i] + self.span[i] * np.arange(GRID) / (GRID if self.periodic else GRID - 1) for i in (0, 1)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)  # (G, G, 2)
        margins = self.margin(grid.reshape(-1, 2)).reshape(GRID, GRID)
        self.scale = float(np.max(np.abs(margins))) or 1.0
        points = [self._crossings(grid, margins)] if self.square else []
        points.append(self._isolated(grid, margins))
        found = np.concatenate(points) if points else np.zeros((0, 2))
        self.points = self._wrap(found) if self.periodic else found
        self.empty = len(self.points) == 0
        self.smallest = float(np.min(np.abs(margins)))  #: the smallest |m| on the grid
        self.tree = cKDTree(self.points, boxsize=self.span if self.periodic else None) if not self.empty else None
        #: rad: no point of Z is farther than this from a point found (a grid cell's diagonal)
        self.gap = float(np.linalg.norm(self.span / (GRID if self.periodic else GRID - 1)))

    # ------------------------------------------------------------------ construction
    _cache: ClassVar[weakref.WeakKeyDictionary[Any, dict[tuple[Any, ...], SingularSet]]] = weakref.WeakKeyDictionary()

    @classmethod
    def of(cls, arm: Any, plane: Sequence[int], theta: Sequence[float]) -> SingularSet:
        """Z of ``plane`` with the other joints held at ``theta`` (n,)'s values: built once per arm, plane and
        held values, then reused."""
        values = np.asarray(theta, float)
        plane = (int(plane[0]), int(plane[1]))
        others = tuple(float(values[j]) for j in range(len(values)) if j not in plane)
        sets = cls._cache.setdefault(arm, {})
        key = (plane, others)
        if key not in sets:
            sets[key] = cls(arm, plane, values)
        return sets[key]

    @property
    def reason(self) -> str:
        """Why there is no distance, in words (empty when there is one)."""
        if not self.empty:
            return ""
        return (
            f"the plane of joints {self.plane[0] + 1} and {self.plane[1] + 1} holds no singular configuration "
            f"({self.label} ≠ 0 everywhere; |{self.label}| ≥ {self.smallest:.2g} on a {GRID} × {GRID} grid)"
        )

    def configurations(self, points: np.ndarray) -> np.ndarray:
        """Joint angles (..., n) of plane points (..., 2), the other joints held."""
        theta = np.broadcast_to(self.held, points.shape[:-1] + self.held.shape).copy()
        theta[..., self.plane[0]], theta[..., self.plane[1]] = points[..., 0], points[..., 1]
        return theta

    def margin(self, points: np.ndarray) -> np.ndarray:
        """m (...) at plane points (..., 2): det J_G where square, σ_min(J_G) otherwise."""
        return singularity_margin(self.arm.generalized_jacobian(self.configurations(points)))

    def gradient(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """m (N,), ∇m (N, 2) and the Hessian (N, 2, 2) at plane points (N, 2), by differences (central for ∇m,
        step :data:`FD_STEP`), one model call; each point's eight configurations its own four-aligned ones (the
        model's kernels take four at a time, and a batch's remainder goes through others that round differently
        in the last bit), so each point's numbers are the same whatever else is asked with it."""
        h = FD_STEP
        shifts = np.array([[0, 0], [h, 0], [-h, 0], [0, h], [0, -h], [h, h], [0, 0], [0, 0]])
        m = self.margin(points[:, None] + shifts[None]).reshape(len(points), 8)
        xx, yy = (m[:, 1] - 2 * m[:, 0] + m[:, 2]) / h**2, (m[:, 3] - 2 * m[:, 0] + m[:, 4]) / h**2
        xy = (m[:, 5] - m[:, 1] - m[:, 3] + m[:, 0]) / h**2
        hessian = np.stack([np.stack([xx, xy], -1), np.stack([xy, yy], -1)], -2)
        return m[:, 0], np.stack([m[:, 1] - m[:, 2], m[:, 3] - m[:, 4]], -1) / (2 * h), hessian

    def _wrap(self, points: np.ndarray) -> np.ndarray:
        return self.low + np.mod(points - self.low, self.span) if self.periodic else points

    def _crossings(self, grid: np.ndarray, margins: np.ndarray) -> np.ndarray:
        """Points of Z on the grid edges across which m changes sign (regula falsi on each edge)."""
        found = []
        for axis in (0, 1):
            ahead = np.roll(margins, -1, axis) if self.periodic else np.delete(margins, 0, axis)
            here = margins if self.periodic else np.delete(margins, -1, axis)
            cells = grid if self.periodic else np.delete(grid, -1, axis)
            rows = np.nonzero(np.sign(here) * np.sign(ahead) < 0)
            if not len(rows[0]):
                continue
            a, step = cells[rows], np.zeros(2)
            step[axis] = self.span[axis] / (GRID if self.periodic else GRID - 1)
            b = a + step
            ma, mb = here[rows], ahead[rows]
            for _ in range(40):  # Illinois regula falsi, every edge at once
                x = (a * mb[:, None] - b * ma[:, None]) / (mb - ma)[:, None]
                mx = self.margin(x)
                left = np.sign(mx) == np.sign(ma)
                a, ma = np.where(left[:, None], x, a), np.where(left, mx, ma)
                b, mb = np.where(left[:, None], b, x), np.where(left, mb, mx)
                ma, mb = np.where(left, ma, ma / 2), np.where(left, mb / 2, mb)
                if np.max(np.abs(b - a)) < 1e-13:
                    break
            found.append(x)
        return np.concatenate(found) if found else np.zeros((0, 2))

    def _isolated(self, grid: np.ndarray, margins: np.ndarray) -> np.ndarray:
        """Singular points where |m| is a local minimum of the grid and no sign change is beside it, refined
        (module doc) and kept where the margin found vanishes."""
        size = np.abs(margins)
        pad = np.pad(size, 1, mode="wrap" if self.periodic else "edge")
        signs = np.pad(np.sign(margins), 1, mode="wrap" if self.periodic else "edge")
        neighbours = [np.roll(np.roll(pad, i, 0), j, 1)[1:-1, 1:-1] for i in (-1, 0, 1) for j in (-1, 0, 1)]
        minimum = np.all([size <= n for n in neighbours], axis=0)
        if self.square:
            flips = [np.roll(np.roll(signs, i, 0), j, 1)[1:-1, 1:-1] for i in (-1, 0, 1) for j in (-1, 0, 1)]
            minimum &= np.all([f == np.sign(margins) for f in flips], axis=0)
        rows = np.argwhere(minimum)
        order = np.argsort(size[minimum])[:64]  # the deepest minima; a margin that vanishes is among them
        kept = []
        for i, j in rows[order]:
            point = self._refine(grid[i, j])
            if point is not None:
                kept.append(point)
        return np.array(kept).reshape(-1, 2)

    def _refine(self, start: np.ndarray) -> np.ndarray | None:
        """A singular point near ``start`` (2,), or None where the margin does not vanish there."""
        if self.square:
            fit = least_squares(lambda z: [self.margin(z[None])[0] / self.scale], start, method="trf", xtol=1e-15)
            point = fit.x
        else:
            jac = self.arm.generalized_jacobian(self.configurations(start[None]))[0]
            u0 = np.linalg.svd(jac)[0][:, -1]

            def rank_loss(z: np.ndarray) -> np.ndarray:
                j = self.arm.generalized_jacobian(self.configurations(z[None, :2]))[0]
                u = z[2:]
                return np.concatenate([j.T @ u / self.scale, [u @ u - 1.0]])

            fit = least_squares(rank_loss, np.concatenate([start, u0]), method="lm", xtol=1e-15)
            point = fit.x[:2]
        if abs(float(self.margin(point[None])[0])) <= ZERO_MARGIN * self.scale and np.all(np.isfinite(point)):
            return np.asarray(point, float)
        return None

    # ------------------------------------------------------------------ distances
    def _offset(self, q: np.ndarray, z: np.ndarray) -> np.ndarray:
        """q − z (..., 2), the shortest way round the torus."""
        d = q - z
        return d - self.span * np.round(d / self.span) if self.periodic else d

    def _foot(self, q: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The foot points (N, 2) on Z of plane points q (N, 2) from points z (N, 2) near it (module doc): Newton's
        method on m(z) = 0 and (q − z) × ∇m(z) = 0 (the offset along the normal), the Hessian by differences,
        each step kept within a grid cell or a quarter of the distance (the projection and slide of the module doc
        where Newton's is longer);
        each point iterated until it has converged, on its own (the same foot whatever else is asked with it)."""
        if not self.square:
            return z  # an isolated singular point is its own foot
        z = q - self._offset(q, z)  # z in q's sheet of the torus
        cap = float(np.max(self.span)) / GRID  # the longest step
        active = np.arange(len(z))
        for _ in range(FOOT_STEPS):
            if not active.size:
                break
            here, r = z[active], q[active] - z[active]
            m, g, hessian = self.gradient(here)
            size = np.sqrt(np.maximum(np.einsum("ij,ij->i", g, g), 1e-300))
            across = r[:, 0] * g[:, 1] - r[:, 1] * g[:, 0]  # |r| sin: the offset from the normal, times |∇m|
            done = (np.abs(m) / size < FOOT_TOLERANCE) & (np.abs(across) / size < SLIDE_TOLERANCE)
            rows = np.stack(
                [
                    g,
                    np.stack(
                        [
                            -g[:, 1] + r[:, 0] * hessian[:, 0, 1] - r[:, 1] * hessian[:, 0, 0],
                            g[:, 0] + r[:, 0] * hessian[:, 1, 1] - r[:, 1] * hessian[:, 0, 1],
                        ],
                        -1,
                    ),
                ],
                -2,
            )
            with np.errstate(all="ignore"):
                step = np.linalg.solve(rows, -np.stack([m, across], -1)[..., None])[..., 0]
            t = np.stack([-g[:, 1], g[:, 0]], -1) / size[:, None]
            fallback = -(m / size**2)[:, None] * g
            fallback += np.clip(np.einsum("ij,ij->i", r - fallback, t), -cap, cap)[:, None] * t
            reach = np.maximum(cap, 0.25 * np.linalg.norm(r, axis=1))  # a far point's foot may move farther
            newton = np.all(np.isfinite(step), axis=1) & (np.linalg.norm(step, axis=1) <= reach)
            z[active] = here + np.where(newton[:, None], step, fallback)
            active = active[~done]
        m, g, _ = self.gradient(z)
        return z - (m / np.maximum(np.einsum("ij,ij->i", g, g), 1e-300))[:, None] * g

    def nearest(self, q: np.ndarray, candidates: int = CANDIDATES) -> Nearest:
        """The nearest singular configuration of each plane point q (N, 2) (module doc), refined from the
        ``candidates`` nearest points of Z found."""
        q = np.asarray(q, float).reshape(-1, 2)
        if self.empty or self.tree is None:
            return Nearest(np.full(len(q), np.inf), np.full((len(q), 2), np.nan))
        k = min(candidates, len(self.points))
        _, index = self.tree.query(self._wrap(q), k=k)
        index = np.asarray(index).reshape(len(q), k)
        feet = self._foot(np.repeat(q, k, 0), self.points[index.ravel()]).reshape(len(q), k, 2)
        distance = np.linalg.norm(self._offset(q[:, None], feet), axis=-1)
        best = np.argmin(distance, axis=1)
        foot = feet[np.arange(len(q)), best]
        return Nearest(distance[np.arange(len(q)), best], foot)

    def loop_distances(self, loops: Sequence[Any]) -> Nearest:
        """The distance [rad] from each loop's curve (M loops of this plane) to Z and its foot (module doc): the
        exact distances of those of its :data:`LOOP_SAMPLES` samples that can be the nearest
        (their distance to the points of Z found, less :attr:`gap`, not above the least) and their neighbours,
        then at each of the :data:`CANDIDATES` smallest local minima among them the distance along the curve,
        by regula falsi on d′(t) = (γ − z)·γ′ / |γ − z| (the derivative of the distance d(t) to Z, z the foot of
        γ(t)) between the sample's neighbours; every loop at once."""
        count = len(loops)
        if self.empty or self.tree is None or not count:
            return Nearest(np.full(count, np.inf), np.full((count, 2), np.nan))
        samples = LOOP_SAMPLES
        t = np.arange(samples) / samples
        points = np.stack([loop.plane_points(t) for loop in loops])  # (M, S, 2)
        rough = self.tree.query(self._wrap(points))[0]  # ≥ the exact distance, by at most a cell's diagonal
        near = rough - self.gap <= rough.min(axis=1, keepdims=True)  # the samples that can be the nearest
        need = near | np.roll(near, 1, axis=1) | np.roll(near, -1, axis=1)  # and their neighbours
        d, foot = np.full((count, samples), np.inf), np.zeros((count, samples, 2))
        sampled = self.nearest(points[need], candidates=2)
        d[need], foot[need] = sampled.distance, sampled.foot
        local = near & (d <= np.roll(d, 1, axis=1)) & (d <= np.roll(d, -1, axis=1))
        pick = min(CANDIDATES, samples)
        order = np.argsort(np.where(local, d, np.inf), axis=1, kind="stable")[:, :pick]  # (M, C)
        owner = np.repeat(np.arange(count), pick)
        k = order.ravel()
        feet = foot

        def at(rows: np.ndarray, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """γ(t) and γ′(t) (J, 2) of the candidates ``rows`` (J,), each on its own loop at its own t (J,)."""
            gamma, tangent = np.empty((len(rows), 2)), np.empty((len(rows), 2))
            for loop_index in np.unique(owner[rows]):
                mine = np.flatnonzero(owner[rows] == loop_index)
                gamma[mine] = loops[loop_index].plane_points(ts[mine])
                tangent[mine] = loops[loop_index].plane_tangent(ts[mine])
            return gamma, tangent

        def slope(rows: np.ndarray, ts: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """d′(t) (J,) and the feet (J, 2) of γ(t) of the candidates ``rows``, from points ``near`` them."""
            gamma, tangent = at(rows, ts)
            found = self._foot(gamma, near)
            r = self._offset(gamma, found)
            return np.einsum("ij,ij->i", r, tangent) / np.maximum(np.linalg.norm(r, axis=-1), 1e-300), found

        every, valid = np.arange(len(k)), np.flatnonzero(local[owner, k])  # fewer minima than candidates: the rest
        a, b = t[k] - 1.0 / samples, t[k] + 1.0 / samples
        fa, fb = np.zeros(len(k)), np.zeros(len(k))
        za, zb = feet[owner, (k - 1) % samples].copy(), feet[owner, (k + 1) % samples].copy()
        fa[valid], za[valid] = slope(valid, a[valid], za[valid])
        fb[valid], zb[valid] = slope(valid, b[valid], zb[valid])
        x, zx = t[k].copy(), feet[owner, k].copy()
        inside = local[owner, k] & (fa < 0) & (fb > 0)  # d falls, then rises: a minimum between the neighbours
        active, side = np.flatnonzero(inside), np.zeros(len(k), int)  # side: the end replaced last (−1 a, +1 b)
        for _ in range(CURVE_STEPS):  # Illinois regula falsi on d′, each candidate until it has converged
            if not active.size:
                break
            trial = (a[active] * fb[active] - b[active] * fa[active]) / (fb[active] - fa[active])
            nearer = (np.abs(trial - a[active]) < np.abs(trial - b[active]))[:, None]
            ft, zt = slope(active, trial, np.where(nearer, za[active], zb[active]))
            step = np.minimum(np.abs(trial - a[active]), np.abs(trial - b[active]))
            below = ft < 0
            left, right = active[below], active[~below]
            fb[left[side[left] == -1]] /= 2  # the same end kept twice: Illinois halves the other's value
            fa[right[side[right] == 1]] /= 2
            a[left], fa[left], za[left], side[left] = trial[below], ft[below], zt[below], -1
            b[right], fb[right], zb[right], side[right] = trial[~below], ft[~below], zt[~below], 1
            x[active], zx[active] = trial, zt
            active = active[(step >= 1e-15) & (b[active] - a[active] >= 1e-14)]
        distance = np.linalg.norm(self._offset(at(every, x)[0], zx), axis=-1).reshape(count, pick)
        distance = np.where(np.isfinite(np.take_along_axis(np.where(local, d, np.inf), order, 1)), distance, np.inf)
        best = np.argmin(distance, axis=1)
        foot = zx.reshape(count, pick, 2)[np.arange(count), best]
        return Nearest(distance[np.arange(count), best], foot)


def loop_clearances(arm: Any, loops: Sequence[Any], crosses: Sequence[bool] | np.ndarray) -> np.ndarray:
    """The clearances [rad] (M,) of loops of one plane: 0 for a loop that ``crosses`` the singular set (its
    samples' test, :func:`~pipeline.model.singularity.crossings`), else its curve's distance to Z (inf where
    its plane holds no singular configuration); loops with the same held joints share one set."""
    out = np.zeros(len(loops))
    groups: dict[int, tuple[SingularSet, list[int]]] = {}
    for k, (loop, crossed) in enumerate(zip(loops, crosses)):
        if not crossed:
            zset = SingularSet.of(arm, loop.plane, loop.start)
            groups.setdefault(id(zset), (zset, []))[1].append(k)
    for zset, rows in groups.values():
        out[rows] = zset.loop_distances([loops[k] for k in rows]).distance
    return out


def point_clearances(arm: Any, theta: np.ndarray, plane: Sequence[int], margins: np.ndarray) -> np.ndarray:
    """The clearances [rad] (N,) of configurations θ (N, n) in ``plane``: 0 where the margin (N,) is below the
    singular threshold, else the distance to Z of the plane through each (inf where it holds none); those with
    the same held joints from one call."""
    theta = np.asarray(theta, float)
    out = np.zeros(len(theta))
    groups: dict[int, tuple[SingularSet, list[int]]] = {}
    for k in np.flatnonzero(np.abs(np.asarray(margins)) >= SINGULAR_THRESHOLD):
        zset = SingularSet.of(arm, plane, theta[k])
        groups.setdefault(id(zset), (zset, []))[1].append(int(k))
    for zset, rows in groups.values():
        out[rows] = zset.nearest(theta[rows][:, list(plane)]).distance
    return out


__all__ = ["Nearest", "SingularSet", "loop_clearances", "point_clearances"]
