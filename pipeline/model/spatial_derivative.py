r"""The connection's exact derivative ∂_i𝒜 of a spatial tree, configuration-major: the second path to the
connection (and, by :func:`~pipeline.model.spatial_momentum.curvature_of`, to the curvature), written body by
body as in :mod:`pipeline.model.spatial_momentum`'s doc.

A unit change of joint i moves what it carries rigidly: :math:`\partial_i r_b = u_i(r_b)`,
:math:`\partial_i I_b = [w_i]_\times I_b - I_b [w_i]_\times`, :math:`\partial_i c = P_{\theta,i}/M`, and for a joint
c below i, :math:`\partial_i z_c = w_i \times z_c`, :math:`\partial_i o_c = u_i(o_c)`; so

.. math:: \partial_i \mathcal A = -I_{lock}^{-1}\,(\partial_i L_\theta + \partial_i I_{lock}\,\mathcal A),

exact (no difference quotient), equal to Pinocchio's ``computeCentroidalDynamicsDerivatives`` to rounding
(tested). ``robot --json``, the reference path and the tests use it; the stages take the curvature from first
derivatives alone (:meth:`~pipeline.model.spatial_momentum.SpatialMomentum.evaluate`), which is cheaper.
"""

from __future__ import annotations

import numpy as np

from .spatial_tree import SpatialTree


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b on the last axis, broadcasting the others."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


class ConnectionDerivative:
    """∂_i𝒜 (N, n_i, 3, n) and 𝒜 (N, 3, n) of joint values (N, n) (module doc)."""

    def __init__(self, tree: SpatialTree):
        self.tree = tree
        self.moves, self.above, self.poses = tree.moves(), tree.above(), tree.column_poses
        self.revolute = (~tree.column_prismatic).astype(float)
        self.axes = np.empty((tree.n, 3))
        self.axes[tree.columns] = tree.axes
        self.mass = float(tree.masses.sum())

    def _field(self, z: np.ndarray, o: np.ndarray, x: np.ndarray) -> np.ndarray:
        """u_c(x) (N, n, X, 3) of every column at points x (N, X, 3), its axes z and origins o (N, n, 3)."""
        rev = self.revolute[None, :, None, None]
        return rev * cross(z[:, :, None], x[:, None] - o[:, :, None]) + (1 - rev) * z[:, :, None]

    def __call__(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tree, m = self.tree, self.tree.masses
        rot, pos = tree.walk(theta)
        r = pos + np.einsum("npij,pj->npi", rot, tree.levers)
        iw = rot @ tree.inertias @ rot.transpose(0, 1, 3, 2)
        z = np.einsum("ncij,cj->nci", rot[:, self.poses], self.axes)
        o = pos[:, self.poses]
        u = self.moves[None, :, :, None] * self._field(z, o, r)  # (N, n, P, 3)
        w = (self.moves * self.revolute[:, None])[None, :, :, None] * z[:, :, None]
        c = np.einsum("p,npi->ni", m, r) / self.mass
        d = r - c[:, None]
        p_theta = np.einsum("p,ncpi->nic", m, u)
        l_theta = np.einsum("p,ncpi->nic", m, cross(d[:, None], u)) + np.einsum("npij,ncpj->nic", iw, w)
        locked = iw.sum(1) + np.einsum("p,npi,npi->n", m, d, d)[:, None, None] * np.eye(3)
        locked -= np.einsum("p,npi,npj->nij", m, d, d)
        a = -np.linalg.solve(locked, l_theta)
        parts = dict(r=r, iw=iw, z=z, o=o, u=u, w=w, d=d, p_theta=p_theta)
        return a, self._derivative(parts, locked=locked, a=a)

    def _derivative(self, q: dict[str, np.ndarray], *, locked: np.ndarray, a: np.ndarray) -> np.ndarray:
        m, moves, rev = self.tree.masses, self.moves, self.revolute
        r, iw, z, o, u, w, d = (q[k] for k in ("r", "iw", "z", "o", "u", "w", "d"))
        x = cross(w[..., None, :], iw.transpose(0, 1, 3, 2)[:, None]).transpose(0, 1, 2, 4, 3)  # [w_i]× I_b
        d_iw = x + x.transpose(0, 1, 2, 4, 3)  # (N, i, P, 3, 3)
        dd = u - (q["p_theta"].transpose(0, 2, 1) / self.mass)[:, :, None]  # ∂_i d_b (N, i, P, 3)
        above = self.above[None, :, :, None]  # (1, i, c, 1)
        dz = above * rev[None, :, None, None] * cross(z[:, :, None], z[:, None, :])  # (N, i, c, 3)
        do = above * self._field(z, o, o)  # u_i(o_c): (N, i, c, 3)
        lever = r[:, None] - o[:, :, None]  # r_b − o_c (N, c, P, 3)
        du = (
            rev[None, None, :, None, None]
            * (cross(dz[:, :, :, None], lever[:, None]) + cross(z[:, None, :, None], u[:, :, None] - do[:, :, :, None]))
            + (1 - rev)[None, None, :, None, None] * dz[:, :, :, None]
        )
        du *= moves[None, None, :, :, None]  # (N, i, c, P, 3)
        dw = (moves * rev[:, None])[None, None, :, :, None] * dz[:, :, :, None]
        d_l = np.einsum("p,nicpx->nixc", m, cross(dd[:, :, None], u[:, None]) + cross(d[:, None, None], du))
        d_l += np.einsum("nipxy,ncpy->nixc", d_iw, w) + np.einsum("npxy,nicpy->nixc", iw, dw)
        d_locked = d_iw.sum(2) + 2 * np.einsum("p,npx,nipx->ni", m, d, dd)[..., None, None] * np.eye(3)
        outer = np.einsum("p,nipx,npy->nixy", m, dd, d)
        d_locked -= outer + outer.transpose(0, 1, 3, 2)
        return -np.linalg.solve(locked[:, None], d_l + d_locked @ a[:, None])
