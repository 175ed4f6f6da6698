r"""Pinocchio's own path to the numbers of :mod:`pipeline.model.planar`, one configuration at a time: the
reference that the batched model is tested and benchmarked against (no stage uses it).

- :func:`centroidal_by_pinocchio`: ``computeCentroidalMap`` solved for the base rates (g, G's linear
  rows, J_G of every end effector), and F from ``computeCentroidalDynamicsDerivatives``: with
  :math:`w_k = [G_{:,k}; e_k]` the velocity whose momentum is zero for a unit rate of joint k,
  :math:`\partial_i G = -A_b^{-1}\,(\partial_i A)\,[G; I]`, whose column k is the joint-i column of
  :math:`\partial h/\partial q` at :math:`w_k`;
- :func:`kinematics_by_pinocchio`: forward kinematics, the end effectors, the system CoM and the body
  frames.

Joint columns are the arm's (depth-first); Pinocchio's own velocity order may differ in a tree and
is mapped through :attr:`~pipeline.model.planar.PlanarArm.velocity_columns`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .centroidal import CentroidalBatch
from .planar import Kinematics, PlanarArm
from .spatial import SpatialArm
from .spatial_momentum import SpatialBatch, curvature_of

_PLANAR_ROWS = [0, 1, 5]  # linear x, linear y, angular z of the centroidal momentum
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def centroidal_by_pinocchio(arm: PlanarArm, theta: ArrayLike) -> CentroidalBatch:
    r"""g, G's linear rows, J_G(0, θ) (every end effector's rows) and F of joint angles (N, n) from
    Pinocchio, one configuration at a time: ``computeCentroidalMap`` solved for the base rates, and F from
    ``computeCentroidalDynamicsDerivatives`` (module doc). The reference of the batched path."""
    flat, _ = arm._flatten(theta)
    q = arm.configuration(flat)
    model, data = arm.model, arm.data
    a_g, j_e = np.empty((len(q), 6, model.nv)), np.empty((len(q), arm.jacobian_rows, model.nv))
    for k in range(len(q)):
        a_g[k] = pin.computeCentroidalMap(model, data, q[k])
        # computeCentroidalMap leaves the joint Jacobians data.J up to date.
        for e, fid in enumerate(arm._ee_frames):
            pin.updateFramePlacement(model, data, fid)
            j_e[k, 2 * e : 2 * e + 2] = pin.getFrameJacobian(model, data, fid, _LWA)[:2]
    a = a_g[:, _PLANAR_ROWS]
    cols = arm.velocity_columns
    g_local = -np.linalg.solve(a[:, :, :3], a[:, :, cols])
    j_g = j_e[:, :, :3] @ g_local + j_e[:, :, cols]
    count, n, nv = flat.shape[0], arm.n, arm.model.nv
    # w[:, :, k] = [G_{:,k}; e_k]: the velocity whose momentum is zero for a unit rate of joint k
    w = np.zeros((count, nv, n))
    w[:, :3] = g_local
    w[:, cols, np.arange(n)] = 1.0
    zero = np.zeros(nv)
    # m[c, k] = (∂A/∂θ_i) w_k for i = 0..n-1, planar rows: shape (count, n_k, 3, n_i)
    m = np.empty((count, n, 3, n))
    for c in range(count):
        for k in range(n):
            dh_dq = pin.computeCentroidalDynamicsDerivatives(model, data, q[c], w[c, :, k], zero)[0]
            m[c, k] = dh_dq[_PLANAR_ROWS][:, cols]
    # ∂G/∂θ_i [:, k] = -A_b^{-1} m[c, k, :, i]; keep the yaw row: dg[c, k, i] = ∂g_k/∂θ_i
    rhs = m.transpose(0, 2, 1, 3).reshape(count, 3, n * n)
    dg_all = -np.linalg.solve(a[:, :, :3], rhs).reshape(count, 3, n, n)
    dg = dg_all[:, 2]  # (count, k, i)
    # F[i, j] = ∂g_j/∂θ_i − ∂g_i/∂θ_j = dg[j, i] − dg[i, j]
    return CentroidalBatch(g_local[:, 2], g_local[:, :2], j_g, dg.transpose(0, 2, 1) - dg)


def kinematics_by_pinocchio(arm: PlanarArm, theta: ArrayLike, base: ArrayLike) -> Kinematics:
    """:meth:`kinematics` by Pinocchio's forward kinematics, one configuration at a time: the
    reference the batched path is tested and benchmarked against."""
    flat, lead = arm._flatten(theta)
    q = arm.configuration(flat, np.broadcast_to(np.asarray(base, float), lead + (3,))).reshape(-1, arm.model.nq)
    model, data, frames = arm.model, arm.data, arm._body_frames
    ee, com = np.empty((len(q), len(arm._ee_frames), 2)), np.empty((len(q), 2))
    poses = np.empty((len(q), len(frames), 3))
    for k in range(len(q)):
        com[k] = pin.centerOfMass(model, data, q[k])[:2]  # also runs forward kinematics
        pin.updateFramePlacements(model, data)
        for e, fid in enumerate(arm._ee_frames):
            ee[k, e] = data.oMf[fid].translation[:2]
        for b, fid in enumerate(frames):
            placement = data.oMf[fid]
            poses[k, b] = (
                *placement.translation[:2],
                np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0]),
            )
    return Kinematics(
        ee[:, 0].reshape(lead + (2,)),
        com.reshape(lead + (2,)),
        poses.reshape(lead + (len(frames), 3)),
        ee.reshape(lead + (len(arm._ee_frames), 2)),
    )


def spatial_by_pinocchio(
    arm: SpatialArm,
    theta: ArrayLike,
    attitude: ArrayLike | None = None,
    *,
    derivative: bool = True,
    jacobian: bool = True,
    columns: Sequence[int] | None = None,
) -> SpatialBatch:
    r"""𝒜, G's linear rows, I_lock, the CoM, J_G (every end effector's six rows, inertial frame at the base
    ``attitude`` (N, 4), identity when None) and ∂𝒜 of joint values (N, n) from Pinocchio, one configuration
    at a time: the reference of :mod:`pipeline.model.spatial_momentum`.

    ``computeCentroidalMap`` gives :math:`A_G`; :math:`G = -A_b^{-1}A_\theta` its base twist per joint rate
    (the free-flyer's velocity is in base coordinates); J_G is ``LOCAL_WORLD_ALIGNED`` frame Jacobians
    times [G; I]; ∂_i G = −A_b⁻¹(∂_i A)[G; I] from ``computeCentroidalDynamicsDerivatives`` at the velocity
    :math:`w_k = [G_{:,k}; e_k]` (as :func:`centroidal_by_pinocchio`); I_lock is A_G's angular rows of the
    base's angular columns and the CoM ``centerOfMass``, both at the identity attitude. ``derivative`` and
    ``jacobian`` False leave ∂𝒜 and J_G out (None); ``columns``: ∂𝒜's columns only those (the others zero)."""
    flat, _ = arm._flatten(theta)
    count, n = len(flat), arm.n
    base = np.tile(np.array([0, 0, 0, 0, 0, 0, 1.0]), (count, 1))
    if attitude is not None:
        base[:, 3:] = np.broadcast_to(np.asarray(attitude, float), (count, 4))
    model, data, cols = arm.model, arm.data, arm.velocity_columns
    out = {k: np.empty(s) for k, s in _spatial_shapes(count, n, arm.jacobian_rows).items()}
    zero = np.zeros(model.nv)
    for k, (q, q_identity) in enumerate(zip(arm.configuration(flat, base), arm.configuration(flat))):
        a_g = pin.computeCentroidalMap(model, data, q_identity)
        out["locked_inertia"][k] = a_g[3:6, 3:6]
        out["center_of_mass"][k] = pin.centerOfMass(model, data, q_identity)
        g = -np.linalg.solve(a_g[:, :6], a_g[:, cols])
        out["connection"][k], out["base_linear"][k] = g[3:], g[:3]
        if derivative:
            w = np.zeros((model.nv, n))
            w[:6], w[cols, np.arange(n)] = g, 1.0
            out["derivative"][k] = 0.0
            for c in range(n) if columns is None else columns:
                dh_dq = pin.computeCentroidalDynamicsDerivatives(model, data, q_identity, w[:, c], zero)[0]
                out["derivative"][k, :, :, c] = -np.linalg.solve(a_g[:, :6], dh_dq[:, cols])[3:].T
        if jacobian:
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            for e, fid in enumerate(arm._ee_frames):
                jac = pin.getFrameJacobian(model, data, fid, _LWA)
                out["jacobian"][k, 6 * e : 6 * e + 6] = jac[:, :6] @ g + jac[:, cols]
    left = [name for name, wanted in (("derivative", derivative), ("jacobian", jacobian)) if not wanted]
    batch: dict[str, Any] = {name: None if name in left else value for name, value in out.items()}
    batch["curvature"] = curvature_of(out["connection"], out["derivative"]) if derivative else None
    return SpatialBatch(**batch)


def _spatial_shapes(count: int, n: int, rows: int) -> dict[str, tuple[int, ...]]:
    return {
        "connection": (count, 3, n),
        "base_linear": (count, 3, n),
        "locked_inertia": (count, 3, 3),
        "center_of_mass": (count, 3),
        "jacobian": (count, rows, n),
        "derivative": (count, n, 3, n),
    }
