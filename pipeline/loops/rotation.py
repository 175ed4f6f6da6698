r"""The net rotation of a loop for a spatial arm: the path-ordered product of the base's turns.

Along a loop θ(s), s ∈ [0, 1], the base's attitude obeys :math:`R' = R\,[\xi]_\times` with
:math:`\xi(s) = \mathcal A(\theta(s))\,\theta'(s)` (base coordinates, :mod:`pipeline.model.spatial`).
Rotations do not commute, so the net rotation :math:`R_{net} = R(1)` (from R(0) = 1) is an ordered
product, not an integral. It is integrated by the fourth-order Magnus method on N equal steps
h = 1/N with the two Gauss points :math:`s_{k,1,2} = s_k + h(\tfrac12 \mp \tfrac{\sqrt3}6)`:

.. math:: R_{k+1} = R_k \exp\!\big[\tfrac h2(\xi_1 + \xi_2) + \tfrac{\sqrt3}{12}h^2\,\xi_1\times\xi_2\big]_\times ,

which stays on SO(3) exactly (scipy's rotation vectors) and converges as h⁴ (a test halves h). When
the connection keeps one axis (a planar arm in the 3-D model) the bracket vanishes and the product
is :math:`R_z(\zeta)` with ζ by the composite Gauss rule: the planar ζ to rounding.

The angle is measured by :math:`\operatorname{atan2}(|\mathrm{vee}(R - R^T)|/2, (\operatorname{tr}R - 1)/2)`,
exact near zero where arccos is not; the rotation vector by Pinocchio's ``log3``.

Gradient. For a family θ(s; p) through a fixed start (δθ(0) = δθ(1) = 0), the first variation of
the holonomy, written :math:`\delta R_{net} = R_{net}[\eta]_\times`, is the transported flux of the
curvature through the variation (:mod:`pipeline.model.spatial_momentum` for F):

.. math:: \eta = \int_0^1 R_{net}^T R(s)\; \sum_{ij} F_{ij}(\theta(s))\,\delta\theta_i(s)\,\theta'_j(s)\;ds ,

the spatial form of the planar :math:`\partial\zeta/\partial p = \oint F\,(\partial_p\theta\times\theta')\,dt`
(with commuting rotations R(s) drops out). It is evaluated with Simpson's rule on the Magnus nodes
s_k, where :math:`R_k` is known: fourth order like the product (tested against finite differences).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

ROTATION_NODES = 512  #: Magnus steps of a net rotation (3e-11 relative on the twin rotor's closed form)
GAUSS = np.array([0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6])  #: a Magnus step's two Gauss points, in [0, 1]
_BRACKET = math.sqrt(3) / 12


def rotation_angle(matrix: np.ndarray) -> np.ndarray:
    """The angle [rad] of rotation matrices (..., 3, 3), by atan2 (exact near 0 and π)."""
    m = np.asarray(matrix, float)
    vee = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(vee, axis=-1), 0.5 * (np.trace(m, axis1=-2, axis2=-1) - 1.0))


def rotation_vector(matrix: np.ndarray) -> np.ndarray:
    """log(R) (3,) [rad] of a rotation matrix (Pinocchio's ``log3``)."""
    return np.asarray(pin.log3(np.asarray(matrix, float)), float).copy()


@dataclass(frozen=True)
class NetRotation:
    """A loop's net rotation R_net (in the base's coordinates at the start), as a matrix, a rotation vector
    [rad] and an angle [rad]; ``gradient`` (3, k): δR_net = R_net [gradient · δp]× (None where not asked)."""

    matrix: np.ndarray
    vector: np.ndarray
    angle: float
    gradient: np.ndarray | None = None

    @classmethod
    def of(cls, matrix: np.ndarray, gradient: np.ndarray | None = None) -> NetRotation:
        return cls(matrix, rotation_vector(matrix), float(rotation_angle(matrix)), gradient)


def loop_joints(loop: Any) -> tuple[int, ...]:
    """The joints (0-based) a loop or family moves: its ``joints``, or a plane loop's ``plane``."""
    joints = getattr(loop, "joints", None)
    return tuple(joints) if joints is not None else tuple(loop.plane)


def _moved(loop: Any, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The values (..., m) and rates (..., m) of the joints a loop moves, at t (...): a plane loop's two, or a
    loop's in any joints."""
    if hasattr(loop, "plane_points"):
        return loop.plane_points(t), loop.plane_tangent(t)
    return loop.joint_values(t)


def _gauss_times(nodes: int) -> np.ndarray:
    """The Magnus steps' Gauss points s (N, 2) on N equal steps of [0, 1]."""
    return (np.arange(nodes)[:, None] + GAUSS[None, :]) / nodes


def magnus_exponents(xi: np.ndarray, h: float | np.ndarray) -> np.ndarray:
    r"""Ω (N, 3) [rad] of fourth-order Magnus steps of lengths h (a number, or (N, 1)) from the angular
    velocity ξ at each step's Gauss points (N, 2, 3): :math:`\Omega = \tfrac h2(\xi_1 + \xi_2) +
    \tfrac{\sqrt3}{12}h^2\,\xi_1\times\xi_2`."""
    return 0.5 * h * (xi[:, 0] + xi[:, 1]) + _BRACKET * h * h * np.cross(xi[:, 0], xi[:, 1])


def _exponents(xi: np.ndarray, nodes: int) -> np.ndarray:
    """Ω_k (N, 3) of ξ at the Gauss points (N, 2, 3)."""
    return magnus_exponents(xi, 1.0 / nodes)


def magnus_steps(arm: Any, loop: Any, nodes: int = ROTATION_NODES) -> np.ndarray:
    """The Magnus exponents Ω_k (N, 3) [rad] of ``loop`` on ``arm`` (module doc), one batched model call (of the
    arm with only the loop's joints free: θ′ is zero in the others)."""
    values, rates = _moved(loop, _gauss_times(nodes).ravel())
    model = arm.restricted(list(loop_joints(loop)), loop.start)
    return _exponents(model.turns(values, rates).reshape(nodes, 2, 3), nodes)


def ordered_product(matrices: np.ndarray) -> np.ndarray:
    """M_1 M_2 ⋯ M_N of matrices (N, 3, 3), in order (pairwise: log N batched products)."""
    m = np.asarray(matrices, float)
    while len(m) > 1:
        if len(m) % 2:
            m = np.concatenate([m[:-2], (m[-2] @ m[-1])[None]])
        m = m[0::2] @ m[1::2]
    return m[0]


def prefix_products(steps: Rotation) -> np.ndarray:
    """R_0 = 1, R_k = E_1 ⋯ E_k (N + 1, 3, 3) of N rotations, in order: a parallel prefix (log₂ N vectorized
    products, each prefix extended by the one 2^s before it), component-major (3, 3, N + 1)."""
    rows = np.concatenate([np.eye(3)[:, :, None], steps.as_matrix().transpose(1, 2, 0)], axis=2)
    shift = 1
    while shift < rows.shape[2]:
        earlier, later = np.ascontiguousarray(rows[:, :, :-shift]), np.ascontiguousarray(rows[:, :, shift:])
        rows[:, :, shift:] = np.einsum("ijn,jkn->ikn", earlier, later)
        shift *= 2
    return rows.transpose(2, 0, 1)


def net_rotation(arm: Any, loop: Any, nodes: int = ROTATION_NODES) -> NetRotation:
    """R_net of ``loop`` on the spatial ``arm`` by the Magnus product on ``nodes`` steps."""
    steps = Rotation.from_rotvec(magnus_steps(arm, loop, nodes)).as_matrix()
    return NetRotation.of(ordered_product(steps))


def net_rotation_gradient(arm: Any, family: Any, p: np.ndarray, nodes: int = ROTATION_NODES) -> NetRotation:
    """R_net of ``family.loop(p)`` and its gradient (3, k) in the family's parameters (module doc): the
    product's nodes R_k and the curvature flux at them, Simpson's rule (``nodes`` even); the connection at the
    Gauss points and the curvature at the nodes from one batched model call."""
    loop = family.loop(p)
    s = np.arange(nodes + 1) / nodes
    values, rates = _moved(loop, np.concatenate([_gauss_times(nodes).ravel(), s]))  # Gauss points, then nodes
    model = arm.restricted(list(loop_joints(loop)), loop.start)
    turns, curvature = model.turns_and_curvature(values, rates[: 2 * nodes], 2 * nodes)
    xi = turns.reshape(nodes, 2, 3)
    rotations = prefix_products(Rotation.from_rotvec(_exponents(xi, nodes)))
    variation = np.asarray(family.parameter_derivatives(p, s))  # (k, S, m) in the loop's joints
    along = np.einsum("sijx,sj->six", curvature, rates[2 * nodes :])  # F(·, θ′) at each node (S, m, 3)
    flux = (variation.transpose(1, 0, 2) @ along).transpose(1, 0, 2)  # (k, S, 3)
    weights = np.full(nodes + 1, 2.0)
    weights[1::2], weights[0], weights[-1] = 4.0, 1.0, 1.0
    carry = (rotations * (weights / (3 * nodes))[:, None, None]).transpose(0, 2, 1).reshape(-1, 3)  # w_s R_sᵀ
    net = rotations[-1]
    return NetRotation.of(net, net.T @ (flux.reshape(len(flux), -1) @ carry).T)
