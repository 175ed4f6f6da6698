r"""Zero momentum of a spatial tree in closed form, for batches of configurations: the connection 𝒜(θ),
its derivatives, the locked inertia and the generalized Jacobian.

With the base at the origin and the identity attitude (every vector below in base coordinates), a
unit rate of joint c moves a point x of the bodies it carries with the velocity
:math:`u_c(x) = z_c \times (x - o_c)` (revolute, axis :math:`z_c` through :math:`o_c`) or
:math:`u_c = z_c` (prismatic), and turns them at :math:`w_c = z_c` (revolute) or 0. Body b has mass
:math:`m_b`, CoM :math:`r_b` and inertia :math:`I_b` about its CoM; c is the system's CoM, M its mass,
:math:`d_b = r_b - c`. The base moving with (v, ω) and the joints at θ̇ carry the momentum

.. math:: P = M v + M\,\omega \times c + P_\theta\,\dot\theta, \qquad
          L = I_{lock}\,\omega + L_\theta\,\dot\theta \quad (\text{about } c),

with :math:`P_{\theta,c} = \sum_b m_b u_c(r_b)`, :math:`L_{\theta,c} = \sum_b m_b\,d_b \times u_c(r_b)
+ I_b w_c` (sums over the bodies joint c carries) and the locked inertia
:math:`I_{lock} = \sum_b I_b + m_b(|d_b|^2 \mathbf 1 - d_b d_b^T)` [kg·m²]. These are the rows of
Pinocchio's centroidal momentum matrix A_G at the identity base (tested). Zero momentum gives

.. math:: \omega = \mathcal A(\theta)\,\dot\theta, \quad \mathcal A = -I_{lock}^{-1} L_\theta
          \ [\mathrm{rad/rad}], \qquad v = (c \times \mathcal A - P_\theta / M)\,\dot\theta,

G = [v-rows; 𝒜] = −A_b⁻¹A_θ, the base twist in base coordinates per joint rate. An end effector at
:math:`x_e` then moves at :math:`\dot x_e = (-(x_e - c)\times\mathcal A - P_\theta/M + J_e)\,\dot\theta`
and turns at :math:`(\mathcal A + J_{e,\omega})\,\dot\theta`: J_G's six rows (base coordinates; in the
inertial frame both blocks turn with the base's attitude).

Derivatives. A unit change of joint i moves what it carries rigidly: :math:`\partial_i r_b = u_i(r_b)`,
:math:`\partial_i I_b = [w_i]_\times I_b - I_b [w_i]_\times`, :math:`\partial_i c = P_{\theta,i}/M`, and
for a joint c below i, :math:`\partial_i z_c = w_i \times z_c`, :math:`\partial_i o_c = u_i(o_c)`. So
:math:`\partial_i L_\theta` and :math:`\partial_i I_{lock}` are sums of first derivatives, and

.. math:: \partial_i \mathcal A = -I_{lock}^{-1}\,(\partial_i L_\theta + \partial_i I_{lock}\,\mathcal A),

exact (no difference quotient), equal to Pinocchio's ``computeCentroidalDynamicsDerivatives`` to rounding.
The curvature of the connection (R' = R[𝒜θ']×, ω in base coordinates) is

.. math:: F_{ij} = \partial_i \mathcal A_j - \partial_j \mathcal A_i + \mathcal A_i \times \mathcal A_j
          \quad [\mathrm{1/rad}],

zero exactly where the base's turn is integrable; a small loop of signed area ε² in the (θ_i, θ_j)
plane turns the base by :math:`\varepsilon^2 F_{ij}` (a rotation vector; tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spatial_tree import Frames, SpatialTree


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b on the last axis, broadcasting the others."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


@dataclass(frozen=True)
class SpatialBatch:
    """Zero-momentum quantities of N configurations, base at the origin with the identity attitude."""

    connection: np.ndarray  #: 𝒜 (N, 3, n) rad/rad: ω_base = 𝒜 θ̇ in base coordinates
    base_linear: np.ndarray  #: (N, 3, n) m/rad: the base origin's velocity in base coordinates
    locked_inertia: np.ndarray  #: (N, 3, 3) kg·m², about the CoM, base coordinates
    center_of_mass: np.ndarray  #: (N, 3) m, base coordinates
    jacobian: np.ndarray | None = None  #: J_G (N, 6k, n): per end effector ẋ [m/rad] then ω [rad/rad]
    derivative: np.ndarray | None = None  #: ∂_i 𝒜 (N, n_i, 3, n)

    @property
    def curvature(self) -> np.ndarray:
        """F_ij (N, n, n, 3) [1/rad] (module doc)."""
        assert self.derivative is not None
        d = self.derivative.transpose(0, 1, 3, 2)  # (N, i, j, 3) = ∂_i 𝒜_j
        a = self.connection.transpose(0, 2, 1)  # (N, n, 3)
        return d - d.transpose(0, 2, 1, 3) + _cross(a[:, :, None], a[:, None, :])


class SpatialMomentum:
    """Evaluates :class:`SpatialBatch` for joint values (N, n); see the module doc for the math."""

    def __init__(self, tree: SpatialTree, ends: Frames):
        self.tree, self.ends = tree, ends
        self._moves = tree.moves()  # (n, P)
        self._above = tree.above()  # (n, n)
        self._poses = tree.column_poses
        self._revolute = (~tree.column_prismatic).astype(float)
        self._axes = np.empty((tree.n, 3))
        self._axes[tree.columns] = tree.axes
        self.mass = float(tree.masses.sum())

    def _field(self, z: np.ndarray, o: np.ndarray, x: np.ndarray) -> np.ndarray:
        """u_c(x) (N, n, X, 3) of every column at points x (N, X, 3), its axes z and origins o (N, n, 3)."""
        rev = self._revolute[None, :, None, None]
        return rev * _cross(z[:, :, None], x[:, None] - o[:, :, None]) + (1 - rev) * z[:, :, None]

    def evaluate(self, theta: np.ndarray, *, jacobian: bool = False, derivative: bool = False) -> SpatialBatch:
        """The batch of joint values θ (N, n): 𝒜, G's linear rows, I_lock, the CoM; J_G and ∂𝒜 on request."""
        tree, m = self.tree, self.tree.masses
        rot, pos = tree.walk(theta)
        r = pos + np.einsum("npij,pj->npi", rot, tree.levers)  # body CoMs
        iw = rot @ tree.inertias @ rot.transpose(0, 1, 3, 2)
        z = np.einsum("ncij,cj->nci", rot[:, self._poses], self._axes)
        o = pos[:, self._poses]
        u = self._moves[None, :, :, None] * self._field(z, o, r)  # (N, n, P, 3)
        w = (self._moves * self._revolute[:, None])[None, :, :, None] * z[:, :, None]
        c = np.einsum("p,npi->ni", m, r) / self.mass
        d = r - c[:, None]
        p_theta = np.einsum("p,ncpi->nic", m, u)
        l_theta = np.einsum("p,ncpi->nic", m, _cross(d[:, None], u)) + np.einsum("npij,ncpj->nic", iw, w)
        dd = np.einsum("npi,npi->np", d, d)
        locked = iw.sum(1) + np.einsum("p,np->n", m, dd)[:, None, None] * np.eye(3)
        locked -= np.einsum("p,npi,npj->nij", m, d, d)
        a = -np.linalg.solve(locked, l_theta)
        linear = _cross(c[:, None], a.transpose(0, 2, 1)).transpose(0, 2, 1) - p_theta / self.mass
        batch = dict(connection=a, base_linear=linear, locked_inertia=locked, center_of_mass=c)
        if jacobian:
            batch["jacobian"] = self._jacobian(rot, pos, z=z, o=o, c=c, a=a, p_theta=p_theta)
        if derivative:
            parts = dict(r=r, iw=iw, z=z, o=o, u=u, w=w, d=d, p_theta=p_theta)
            batch["derivative"] = self._derivative(parts, locked=locked, a=a)
        return SpatialBatch(**batch)

    def _jacobian(self, rot: np.ndarray, pos: np.ndarray, **q: np.ndarray) -> np.ndarray:
        """J_G (N, 6k, n) in base coordinates (module doc)."""
        _, x = self.ends.place(rot, pos)  # (N, k, 3)
        carried = self._moves[:, self.ends.poses]  # (n, k)
        j_lin = carried[None, :, :, None] * self._field(q["z"], q["o"], x)  # (N, n, k, 3)
        j_ang = (carried * self._revolute[:, None])[None, :, :, None] * q["z"][:, :, None]
        a = q["a"].transpose(0, 2, 1)  # (N, n, 3)
        rel = x - q["c"][:, None]  # (N, k, 3)
        lin = -_cross(rel[:, None], a[:, :, None]) - (q["p_theta"].transpose(0, 2, 1) / self.mass)[:, :, None] + j_lin
        ang = a[:, :, None] + j_ang  # (N, n, k, 3)
        out = np.concatenate([lin, ang], -1)  # (N, n, k, 6)
        return out.transpose(0, 2, 3, 1).reshape(len(x), -1, self.tree.n)

    def _derivative(self, q: dict[str, np.ndarray], *, locked: np.ndarray, a: np.ndarray) -> np.ndarray:
        """∂_i 𝒜 (N, n_i, 3, n) (module doc); ``q`` holds the walk's quantities of :meth:`evaluate`."""
        m, moves, rev = self.tree.masses, self._moves, self._revolute
        r, iw, z, o, u, w, d = (q[k] for k in ("r", "iw", "z", "o", "u", "w", "d"))
        x = _cross(w[..., None, :], iw.transpose(0, 1, 3, 2)[:, None]).transpose(0, 1, 2, 4, 3)  # [w_i]× I_b
        d_iw = x + x.transpose(0, 1, 2, 4, 3)  # (N, i, P, 3, 3)
        dd = u - (q["p_theta"].transpose(0, 2, 1) / self.mass)[:, :, None]  # ∂_i d_b (N, i, P, 3)
        above = self._above[None, :, :, None]  # (1, i, c, 1)
        dz = above * rev[None, :, None, None] * _cross(z[:, :, None], z[:, None, :])  # (N, i, c, 3)
        do = above * self._field(z, o, o)  # u_i(o_c): (N, i, c, 3)
        lever = r[:, None] - o[:, :, None]  # r_b − o_c (N, c, P, 3)
        du = (
            rev[None, None, :, None, None]
            * (
                _cross(dz[:, :, :, None], lever[:, None])
                + _cross(z[:, None, :, None], u[:, :, None] - do[:, :, :, None])
            )
            + (1 - rev)[None, None, :, None, None] * dz[:, :, :, None]
        )
        du *= moves[None, None, :, :, None]  # (N, i, c, P, 3)
        dw = (moves * rev[:, None])[None, None, :, :, None] * dz[:, :, :, None]
        d_l = np.einsum("p,nicpx->nixc", m, _cross(dd[:, :, None], u[:, None]) + _cross(d[:, None, None], du))
        d_l += np.einsum("nipxy,ncpy->nixc", d_iw, w) + np.einsum("npxy,nicpy->nixc", iw, dw)
        d_locked = d_iw.sum(2) + 2 * np.einsum("p,npx,nipx->ni", m, d, dd)[..., None, None] * np.eye(3)
        outer = np.einsum("p,nipx,npy->nixy", m, dd, d)
        d_locked -= outer + outer.transpose(0, 1, 3, 2)
        return -np.linalg.solve(locked[:, None], d_l + d_locked @ a[:, None])
