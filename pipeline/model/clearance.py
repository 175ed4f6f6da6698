r"""Clearance: how far a closed joint path stays from the dynamic singular set, in radians.

The singular set is where the singularity margin m(θ) vanishes (det J_G for n = 2, σ_min(J_G)
for n > 2; :mod:`pipeline.model.singularity`). Distances are measured in the plane of the two
joints a loop moves, the other joints held. At a sample θ_k of the path the first-order distance
to m = 0 is

.. math:: d_k = \frac{|m(\theta_k)|}{\|\nabla_{pq} m(\theta_k)\|} \quad [\mathrm{rad}],

exact where the singular set is a straight line within d_k of θ_k and accurate while its
curvature radius is large against d_k; ∇m by central differences (step :data:`FD_STEP`), all
samples in one batched Jacobian call. The clearance of the path is the smallest d_k, and zero
when the path meets or crosses the singular set (m changes sign or falls below the threshold).
For n > 2, σ_min is not smooth where it touches zero, so the first-order estimate is an upper
bound there and the sign test does not apply: only the threshold marks a crossing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .planar import PlanarArm
from .singularity import SINGULAR_THRESHOLD, crosses_singularity, crossings, singularity_margin

FD_STEP = 1e-5  #: rad, central-difference step of ∇m

#: G(points (..., 2)) ≥ |∇_pq m| near each plane point
#: (:class:`~pipeline.plane_tables.gradient_bound.MarginGradientBound`)
GradientBound = Callable[[np.ndarray], np.ndarray]


class MarginTable(Protocol):
    """The margin m̃ of a joint plane, tabulated (:class:`~pipeline.plane_tables.table.PlaneTable`): within
    ``bound`` of m at any plane point."""

    bound: float

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """m̃ (...) at plane points (..., 2) [rad]."""
        ...


def margin_and_gradient(arm: PlanarArm, theta: np.ndarray, plane: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """m(θ) (N,) and ∂m/∂(θ_p, θ_q) (N, 2) at joint angles θ (N, n), one batched model call."""
    margins = _shifted_margins(arm, np.asarray(theta, float), plane, centre=True)
    return margins[0], _difference(margins[1:])


def path_clearance(arm: PlanarArm, theta: np.ndarray, plane: tuple[int, int]) -> float:
    """The clearance [rad] of a closed path sampled at θ (N, n): min_k |m_k| / |∇m_k|, or 0."""
    return float(clearances(arm, np.asarray(theta, float)[None], plane)[1][0])


def clearances(
    arm: PlanarArm, theta: np.ndarray, plane: tuple[int, int], bound: GradientBound | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The margins (M, S) and clearances (M,) [rad] of M closed paths sampled at θ (M, S, n).

    The same numbers as :func:`margin_and_gradient` and :func:`clearance_of` path by path, for less:
    a path that meets or crosses the singular set has clearance 0 whatever ∇m is, so the gradient's
    four shifted evaluations are made only for the paths that do not. With ``bound`` (G ≥ |∇m| near
    each point of the paths' plane, :class:`~pipeline.plane_tables.gradient_bound.MarginGradientBound`), only
    at the samples that can hold a path's nearest point (:func:`_pruned`)."""
    theta = np.asarray(theta, float)
    count, samples = theta.shape[:2]
    margins = singularity_margin(arm.generalized_jacobian(theta.reshape(-1, arm.n))).reshape(count, samples)
    out = np.zeros(count)
    clear = np.flatnonzero(~crossings(margins))
    if clear.size and bound is not None:
        out[clear] = _pruned(arm, theta[clear], margins[clear], plane, bound=bound)
    elif clear.size:
        out[clear] = _nearest(margins[clear], _gradients(arm, theta[clear], plane))
    return margins, out


def _shifted_margins(arm: PlanarArm, theta: np.ndarray, plane: tuple[int, int], centre: bool = False) -> np.ndarray:
    """m at θ ± h e_p, θ ± h e_q (4, ...) for joint angles θ (..., n), with m(θ) first (5, ...) when
    ``centre``: one batched model call."""
    shifts = ((plane[0], 1), (plane[0], -1), (plane[1], 1), (plane[1], -1))
    offset = int(centre)
    stack = np.repeat(theta[None], 4 + offset, axis=0)
    for k, (joint, sign) in enumerate(shifts, offset):
        stack[k, ..., joint] += sign * FD_STEP
    jacobian = arm.generalized_jacobian(stack.reshape(-1, arm.n))
    return singularity_margin(jacobian).reshape((4 + offset,) + theta.shape[:-1])


def _difference(shifted: np.ndarray) -> np.ndarray:
    """∂m/∂(θ_p, θ_q) (..., 2) from the four shifted margins (4, ...) of :func:`_shifted_margins`."""
    return np.stack([shifted[0] - shifted[1], shifted[2] - shifted[3]], -1) / (2 * FD_STEP)


def _gradients(arm: PlanarArm, theta: np.ndarray, plane: tuple[int, int]) -> np.ndarray:
    """∂m/∂(θ_p, θ_q) (..., 2) at joint angles θ (..., n): central differences, one model call."""
    return _difference(_shifted_margins(arm, theta, plane))


PRUNE_FIRST = 4  #: samples of smallest |m| / G per path whose gradient is taken first


def _pruned(
    arm: PlanarArm, theta: np.ndarray, margins: np.ndarray, plane: tuple[int, int], *, bound: GradientBound
) -> np.ndarray:
    r""":func:`_nearest` of paths (C, S, n) with margins (C, S), ∇m taken only where it can matter.

    Every sample has :math:`d_k = |m_k|/|\nabla m_k| \ge |m_k| / G_k` (G = ``bound``). The gradient is
    taken first at the :data:`PRUNE_FIRST` samples of smallest |m_k| / G_k, whose smallest d_k bounds the
    clearance from above by U; then at every other sample with |m_k| / G_k ≤ U. The samples left out
    are farther than U whatever their gradient, so the minimum is the one over all samples."""
    return _nearest_within(arm, theta, np.abs(margins) / bound(theta[..., list(plane)]), plane, margins=margins)


def _nearest_within(
    arm: PlanarArm,
    theta: np.ndarray,
    lower: np.ndarray,
    plane: tuple[int, int],
    *,
    margins: np.ndarray | None = None,
) -> np.ndarray:
    """min_k |m_k| / |∇m_k| of paths (C, S, n) from lower bounds (C, S) ≤ |m_k| / |∇m_k|: ∇m (and m, unless
    the ``margins`` (C, S) are known) taken first at the :data:`PRUNE_FIRST` samples of smallest bound,
    then wherever the bound does not exceed the smallest distance found."""
    count, samples = lower.shape
    d = np.full((count, samples), np.inf)
    first = np.argsort(lower, axis=1, kind="stable")[:, : min(PRUNE_FIRST, samples)]

    def take(rows: np.ndarray, cols: np.ndarray) -> None:
        m = _margins_at(arm, theta[rows, cols]) if margins is None else margins[rows, cols]
        d[rows, cols] = _nearest(np.abs(m)[:, None], _gradients(arm, theta[rows, cols], plane)[:, None])

    take(np.repeat(np.arange(count), first.shape[1]), first.ravel())
    upper = d.min(axis=1)
    more = np.nonzero((lower <= upper[:, None]) & np.isinf(d))
    if len(more[0]):
        take(*more)
    return d.min(axis=1)


@dataclass(frozen=True)
class PathMargins:
    """What :func:`path_margins` gives for M closed paths."""

    clearance: np.ndarray  #: (M,) [rad], those of :func:`clearances`
    crosses: np.ndarray  #: (M,) bool: :func:`~pipeline.model.singularity.crossings` of the paths' margins
    least: np.ndarray | None  #: (M,) min_k |m_k| (the singularity margin of each path), when asked for


def path_margins(
    arm: PlanarArm,
    theta: np.ndarray,
    plane: tuple[int, int],
    margin: MarginTable | None = None,
    *,
    bound: GradientBound | None = None,
    least: bool = False,
) -> PathMargins:
    r"""The clearances, crossings and (``least``) smallest |m| of M closed paths sampled at θ (M, S, n):
    from :func:`clearances` (``bound``: G ≥ |∇m| on the paths' plane) without the plane's margin table
    ``margin``; with it (m̃ within β of m, a signed det J_G; ``bound`` then given), the model asked
    only where the table cannot decide:

    - a path with samples where m̃ > β and where m̃ < −β, or where |m̃| + β is below the threshold,
      surely meets or crosses the singular set: clearance 0;
    - a path with |m̃| − β at or above the threshold and one sign of m̃ ∓ β at every sample surely
      crosses nothing: m and ∇m are taken first at the :data:`PRUNE_FIRST` samples of smallest
      lower bound (|m̃_k| − β) / G_k ≤ d_k, then at every other sample whose lower bound is at most
      the smallest d_k found; the others are farther;
    - either way the smallest |m| is the model's at the samples with |m̃_k| − β ≤ min_j |m̃_j| + β,
      among which the smallest lies;
    - any other path gets :func:`clearances` with the gradient bound.

    The same numbers as :func:`clearances` and its margins."""
    theta = np.asarray(theta, float)
    if margin is None:
        margins, out = clearances(arm, theta, plane, bound)
        return PathMargins(out, crossings(margins), np.min(np.abs(margins), axis=1) if least else None)
    assert bound is not None
    plane_points = theta[..., list(plane)]
    tabled, beta = margin(plane_points), margin.bound  # (M, S)
    size = np.abs(tabled)
    crossed = (np.any(tabled > beta, axis=1) & np.any(tabled < -beta, axis=1)) | (
        np.min(size, axis=1) + beta < SINGULAR_THRESHOLD
    )
    clear = (np.min(size, axis=1) - beta >= SINGULAR_THRESHOLD) & (
        np.all(tabled > beta, axis=1) | np.all(tabled < -beta, axis=1)
    )
    out, crosses = np.zeros(len(theta)), crossed.copy()
    smallest = np.zeros(len(theta)) if least else None
    unsure = np.flatnonzero(~crossed & ~clear)
    if unsure.size:
        margins, out[unsure] = clearances(arm, theta[unsure], plane, bound)
        crosses[unsure] = crossings(margins)
        if smallest is not None:
            smallest[unsure] = np.min(np.abs(margins), axis=1)
    rows = np.flatnonzero(clear)
    if rows.size:
        out[rows] = _nearest_within(arm, theta[rows], (size[rows] - beta) / bound(plane_points[rows]), plane)
    decided = np.flatnonzero(crossed | clear)
    if smallest is not None and decided.size:
        near = size[decided] - beta <= np.min(size[decided], axis=1, keepdims=True) + beta
        at, sample = np.nonzero(near)
        exact = np.full(near.shape, np.inf)
        exact[at, sample] = np.abs(_margins_at(arm, theta[decided][at, sample]))
        smallest[decided] = exact.min(axis=1)
    return PathMargins(out, crosses, smallest)


def _margins_at(arm: PlanarArm, theta: np.ndarray) -> np.ndarray:
    """m at configurations (K, n), evaluated in a batch of a multiple of four (the last one repeated):
    the model's products take configurations four at a time, and a remainder, or a batch of one, goes
    through other kernels that round differently in the last bit; the paths' own batches (64 or 256
    samples a path) are multiples of four, so these are their numbers exactly."""
    pad = (-len(theta)) % 4
    padded = np.concatenate([theta, np.repeat(theta[-1:], pad, axis=0)]) if pad else theta
    return singularity_margin(arm.generalized_jacobian(padded))[: len(theta)]


def clearance_of(margin: np.ndarray, grad: np.ndarray) -> float:
    """The clearance [rad] from a path's margins (N,) and their plane gradients (N, 2)."""
    if crosses_singularity(margin, SINGULAR_THRESHOLD):
        return 0.0
    return float(_nearest(margin, grad))


def _nearest(margin: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """min_k |m_k| / |∇m_k| [rad] over the last sample axis of margins (..., S) and gradients (..., S, 2)."""
    return np.min(np.abs(margin) / np.maximum(np.linalg.norm(grad, axis=-1), 1e-300), axis=-1)
