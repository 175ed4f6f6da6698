r"""The first-order distance to the singular set, and the crossing test of sampled paths.

The singular set is where the singularity margin m(θ) vanishes (det J_G for n = 2, σ_min(J_G)
for n > 2; :mod:`pipeline.model.singularity`). A loop meets or crosses it where its samples' margins
change sign or fall below the threshold (:func:`path_margins`, decided by the plane's margin table
where it can be). Near a sample θ_k the first-order distance to m = 0 is

.. math:: d_k = \frac{|m(\theta_k)|}{\|\nabla_{pq} m(\theta_k)\|} \quad [\mathrm{rad}],

exact where the singular set is a straight line and 0.1–0.8 % high along the note's loops, but
unbounded where ∇m vanishes and meaningless far from the set: it is not the clearance (the distance
itself, :mod:`pipeline.model.singular_set`), only the optimal loop's smooth stand-in for it
(:mod:`pipeline.stages.optimal`), with ∇m by central differences (step :data:`FD_STEP`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .planar import PlanarArm
from .singularity import SINGULAR_THRESHOLD, crossings, singularity_margin

FD_STEP = 1e-5  #: rad, central-difference step of ∇m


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


@dataclass(frozen=True)
class PathMargins:
    """What :func:`path_margins` gives for M closed paths."""

    crosses: np.ndarray  #: (M,) bool: :func:`~pipeline.model.singularity.crossings` of the paths' margins
    least: np.ndarray | None  #: (M,) min_k |m_k| (the singularity margin of each path), when asked for


def path_margins(
    arm: PlanarArm,
    theta: np.ndarray,
    plane: tuple[int, int],
    margin: MarginTable | None = None,
    *,
    least: bool = False,
) -> PathMargins:
    r"""The crossings and (``least``) smallest |m| of M closed paths sampled at θ (M, S, n): from the model's
    margins at every sample without the plane's margin table ``margin``; with it (m̃ within β of m, a signed
    det J_G), the model asked only where the table cannot decide:

    - a path with samples where m̃ > β and where m̃ < −β, or where |m̃| + β is below the threshold,
      surely meets or crosses the singular set;
    - a path with |m̃| − β at or above the threshold and one sign of m̃ ∓ β at every sample surely
      crosses nothing;
    - either way the smallest |m| is the model's at the samples with |m̃_k| − β ≤ min_j |m̃_j| + β,
      among which the smallest lies;
    - any other path gets the model's margins at every sample.

    The same numbers as the model's margins at every sample."""
    theta = np.asarray(theta, float)
    if margin is None:
        margins = _path_margins(arm, theta)
        return PathMargins(crossings(margins), np.min(np.abs(margins), axis=1) if least else None)
    tabled, beta = margin(theta[..., list(plane)]), margin.bound  # (M, S)
    size = np.abs(tabled)
    crossed = (np.any(tabled > beta, axis=1) & np.any(tabled < -beta, axis=1)) | (
        np.min(size, axis=1) + beta < SINGULAR_THRESHOLD
    )
    clear = (np.min(size, axis=1) - beta >= SINGULAR_THRESHOLD) & (
        np.all(tabled > beta, axis=1) | np.all(tabled < -beta, axis=1)
    )
    crosses = crossed.copy()
    smallest = np.zeros(len(theta)) if least else None
    unsure = np.flatnonzero(~crossed & ~clear)
    if unsure.size:
        margins = _path_margins(arm, theta[unsure])
        crosses[unsure] = crossings(margins)
        if smallest is not None:
            smallest[unsure] = np.min(np.abs(margins), axis=1)
    decided = np.flatnonzero(crossed | clear)
    if smallest is not None and decided.size:
        near = size[decided] - beta <= np.min(size[decided], axis=1, keepdims=True) + beta
        at, sample = np.nonzero(near)
        exact = np.full(near.shape, np.inf)
        exact[at, sample] = np.abs(_margins_at(arm, theta[decided][at, sample]))
        smallest[decided] = exact.min(axis=1)
    return PathMargins(crosses, smallest)


def _path_margins(arm: PlanarArm, theta: np.ndarray) -> np.ndarray:
    """m (M, S) at every sample of M paths (M, S, n), one model call."""
    count, samples = theta.shape[:2]
    return singularity_margin(arm.generalized_jacobian(theta.reshape(-1, arm.n))).reshape(count, samples)


def _margins_at(arm: PlanarArm, theta: np.ndarray) -> np.ndarray:
    """m at configurations (K, n), evaluated in a batch of a multiple of four (the last one repeated):
    the model's products take configurations four at a time, and a remainder, or a batch of one, goes
    through other kernels that round differently in the last bit; the paths' own batches (64 or 256
    samples a path) are multiples of four, so these are their numbers exactly."""
    pad = (-len(theta)) % 4
    padded = np.concatenate([theta, np.repeat(theta[-1:], pad, axis=0)]) if pad else theta
    return singularity_margin(arm.generalized_jacobian(padded))[: len(theta)]
