r"""Clearance of a spatial arm's loop: how far it stays from the dynamic singular set, in radians.

The singular set is where J_G's task rows lose rank (:class:`~pipeline.model.spatial.SpatialArm`'s
margin σ_min = 0). Distances are measured in the space of the joints the loop moves, the other joints
held. The first-order distance at a sample θ_k is taken on the product of the task rows' singular values,
:math:`w = \prod_i \sigma_i` (|det| for square rows, :math:`\sqrt{\det JJ^T}` or :math:`\sqrt{\det J^TJ}`
otherwise), which vanishes on the same set as σ_min but is smooth where singular values cross:

.. math:: d_k = \frac{w(\theta_k)}{\|\nabla w(\theta_k)\|} \quad [\mathrm{rad}],

∇w by central differences (step :data:`FD_STEP`), every sample and shift in one batched call. For a
planar arm in the 3-D model w is |det J_G| of the plane: the planar model's clearance
(:mod:`pipeline.model.clearance`). The loop's clearance is the smallest d_k, and zero where σ_min falls
below :data:`~pipeline.model.singularity.SINGULAR_THRESHOLD` (the loop meets the singular set); a distance
beyond :data:`MAX_CLEARANCE` (a margin that hardly changes) is reported as that.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .singularity import SINGULAR_THRESHOLD
from .spatial import SpatialArm

FD_STEP = 1e-5  #: rad, central-difference step of ∇w
MAX_CLEARANCE = math.pi  #: rad: a first-order distance beyond half a turn of a joint is reported as π
CLEARANCE_SAMPLES = 256  #: samples of a loop for its clearance and its margin


@dataclass(frozen=True)
class LoopClearances:
    """The margins, clearances and limits of M loops."""

    margin: np.ndarray  #: (M,) the smallest σ_min of the task rows on each loop [m/rad]
    crosses: np.ndarray  #: (M,) bool: σ_min below the singular threshold somewhere
    clearance: np.ndarray  #: (M,) rad
    within_limits: np.ndarray  #: (M,) bool


def loop_clearances(arm: SpatialArm, loops: Sequence[Any], samples: int = CLEARANCE_SAMPLES) -> LoopClearances:
    """The margin, the clearance and the limits of loops (each with ``points`` and ``joints``/``plane``),
    ``samples`` samples each, one batched model call for all of them."""
    t = np.arange(samples) / samples
    theta = np.stack([loop.points(t) for loop in loops])  # (M, S, n)
    joints = [list(getattr(loop, "joints", None) or loop.plane) for loop in loops]
    width = max(len(j) for j in joints)
    shifts = np.zeros((len(loops), 1 + 2 * width, arm.n))
    for k, js in enumerate(joints):
        for i, j in enumerate(js):
            shifts[k, 1 + 2 * i, j], shifts[k, 2 + 2 * i, j] = FD_STEP, -FD_STEP
    sigma = np.linalg.svd(arm.task_jacobian(theta[:, None] + shifts[:, :, None]), compute_uv=False)  # (M, 1+2w, S, r)
    w = np.prod(sigma, axis=-1)
    gradient = (w[:, 1::2] - w[:, 2::2]) / (2 * FD_STEP)  # (M, w, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.where(w[:, 0] > 0, w[:, 0] / np.linalg.norm(gradient, axis=1), 0.0)
    margin = sigma[:, 0, :, -1].min(axis=1)
    crosses = margin < SINGULAR_THRESHOLD
    clearance = np.where(
        crosses, 0.0, np.minimum(np.nan_to_num(distance, nan=0.0, posinf=MAX_CLEARANCE), MAX_CLEARANCE).min(axis=1)
    )
    return LoopClearances(margin, crosses, clearance, arm.paths_within_limits(theta))


def point_clearance(arm: SpatialArm, theta: np.ndarray, joints: Sequence[int]) -> float:
    """The first-order distance [rad] of one configuration θ (n,) from the singular set, in ``joints``."""
    shifts = np.zeros((1 + 2 * len(joints), arm.n))
    for i, j in enumerate(joints):
        shifts[1 + 2 * i, j], shifts[2 + 2 * i, j] = FD_STEP, -FD_STEP
    sigma = np.linalg.svd(arm.task_jacobian(np.asarray(theta, float) + shifts), compute_uv=False)
    w = np.prod(sigma, axis=-1)
    if sigma[0, -1] < SINGULAR_THRESHOLD:
        return 0.0
    with np.errstate(divide="ignore"):
        return float(min(w[0] / np.linalg.norm((w[1::2] - w[2::2]) / (2 * FD_STEP)), MAX_CLEARANCE))
