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

import numpy as np

from .arm import FreeFloatingArm
from .singularity import SINGULAR_THRESHOLD, crosses_singularity, crossings, singularity_margin

FD_STEP = 1e-5  #: rad, central-difference step of ∇m


def margin_and_gradient(
    arm: FreeFloatingArm, theta: np.ndarray, plane: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """m(θ) (N,) and ∂m/∂(θ_p, θ_q) (N, 2) at joint angles θ (N, n), one batched model call."""
    theta = np.asarray(theta, float)
    count = len(theta)
    stack = np.repeat(theta[None], 5, axis=0)  # θ, θ ± h e_p, θ ± h e_q
    for k, (joint, sign) in enumerate(((plane[0], 1), (plane[0], -1), (plane[1], 1), (plane[1], -1)), 1):
        stack[k, :, joint] += sign * FD_STEP
    margins = singularity_margin(arm.generalized_jacobian(stack.reshape(-1, arm.n))).reshape(5, count)
    grad = np.stack([margins[1] - margins[2], margins[3] - margins[4]], -1) / (2 * FD_STEP)
    return margins[0], grad


def path_clearance(arm: FreeFloatingArm, theta: np.ndarray, plane: tuple[int, int]) -> float:
    """The clearance [rad] of a closed path sampled at θ (N, n): min_k |m_k| / |∇m_k|, or 0."""
    return float(clearances(arm, np.asarray(theta, float)[None], plane)[1][0])


def clearances(arm: FreeFloatingArm, theta: np.ndarray, plane: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The margins (M, S) and clearances (M,) [rad] of M closed paths sampled at θ (M, S, n).

    The same numbers as :func:`margin_and_gradient` and :func:`clearance_of` path by path, for less:
    a path that meets or crosses the singular set has clearance 0 whatever ∇m is, so the gradient's
    four shifted evaluations are made only for the paths that do not (two model calls in all)."""
    theta = np.asarray(theta, float)
    count, samples = theta.shape[:2]
    margins = singularity_margin(arm.generalized_jacobian(theta.reshape(-1, arm.n))).reshape(count, samples)
    out = np.zeros(count)
    clear = np.flatnonzero(~crossings(margins))
    if clear.size:
        stack = np.repeat(theta[clear][None], 4, axis=0)  # θ ± h e_p, θ ± h e_q
        for k, (joint, sign) in enumerate(((plane[0], 1), (plane[0], -1), (plane[1], 1), (plane[1], -1))):
            stack[k, ..., joint] += sign * FD_STEP
        shifted = singularity_margin(arm.generalized_jacobian(stack.reshape(-1, arm.n))).reshape(4, clear.size, samples)
        grad = np.stack([shifted[0] - shifted[1], shifted[2] - shifted[3]], -1) / (2 * FD_STEP)
        out[clear] = _nearest(margins[clear], grad)
    return margins, out


def clearance_of(margin: np.ndarray, grad: np.ndarray) -> float:
    """The clearance [rad] from a path's margins (N,) and their plane gradients (N, 2)."""
    if crosses_singularity(margin, SINGULAR_THRESHOLD):
        return 0.0
    return float(_nearest(margin, grad))


def _nearest(margin: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """min_k |m_k| / |∇m_k| [rad] over the last sample axis of margins (..., S) and gradients (..., S, 2)."""
    return np.min(np.abs(margin) / np.maximum(np.linalg.norm(grad, axis=-1), 1e-300), axis=-1)
