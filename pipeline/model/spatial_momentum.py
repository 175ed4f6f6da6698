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

The exact derivative ∂_i𝒜 is :mod:`pipeline.model.spatial_derivative`'s.
The curvature of the connection (R' = R[𝒜θ']×, ω in base coordinates) is

.. math:: F_{ij} = \partial_i \mathcal A_j - \partial_j \mathcal A_i + \mathcal A_i \times \mathcal A_j
          \quad [\mathrm{1/rad}],

zero exactly where the base's turn is integrable; a small loop of signed area ε² in the (θ_i, θ_j)
plane turns the base by :math:`\varepsilon^2 F_{ij}` (a rotation vector; tested). It needs no second derivative
(:meth:`SpatialMomentum._curvature`).

Layout. Every quantity is computed component-major, the configurations on the last axis (a pose's
rotations (3, 3, N), a column's axes (3, N)): each product is a vector operation over the batch, and the
sums over bodies are subtree sums, one matrix product with the tree's ``moves``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .spatial_derivative import ConnectionDerivative
from .spatial_derivative import cross as _cross
from .spatial_tree import Frames, SpatialTree


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b on the component axis of component-major arrays (..., 3, N), broadcasting the others."""
    shape = np.broadcast_shapes(a.shape, b.shape)
    out = np.empty(shape)
    out[..., 0, :] = a[..., 1, :] * b[..., 2, :] - a[..., 2, :] * b[..., 1, :]
    out[..., 1, :] = a[..., 2, :] * b[..., 0, :] - a[..., 0, :] * b[..., 2, :]
    out[..., 2, :] = a[..., 0, :] * b[..., 1, :] - a[..., 1, :] * b[..., 0, :]
    return out


def _pair_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Σ_p a_ip × b_jp (n, n, 3, N) of component-major a, b (n, P, 3, N)."""
    out = np.empty((a.shape[0], b.shape[0], 3, a.shape[-1]))
    for k, (y, z) in enumerate(((1, 2), (2, 0), (0, 1))):
        out[:, :, k] = np.einsum("ipn,jpn->ijn", a[:, :, y], b[:, :, z]) - np.einsum(
            "ipn,jpn->ijn", a[:, :, z], b[:, :, y]
        )
    return out


def _inverse(matrix: np.ndarray) -> np.ndarray:
    """The inverses (3, 3, N) of 3 × 3 matrices (3, 3, N), by their adjugates (Cramer's rule)."""
    m = matrix
    cof = np.empty_like(m)
    for i in range(3):
        for j in range(3):
            r0, r1 = [k for k in range(3) if k != i]
            c0, c1 = [k for k in range(3) if k != j]
            cof[j, i] = (-1) ** (i + j) * (m[r0, c0] * m[r1, c1] - m[r0, c1] * m[r1, c0])
    det = m[0, 0] * cof[0, 0] + m[0, 1] * cof[1, 0] + m[0, 2] * cof[2, 0]
    return cof / det


@dataclass(frozen=True)
class SpatialBatch:
    """Zero-momentum quantities of N configurations, base at the origin with the identity attitude."""

    connection: np.ndarray  #: 𝒜 (N, 3, n) rad/rad: ω_base = 𝒜 θ̇ in base coordinates
    base_linear: np.ndarray  #: (N, 3, n) m/rad: the base origin's velocity in base coordinates
    locked_inertia: np.ndarray  #: (N, 3, 3) kg·m², about the CoM, base coordinates
    center_of_mass: np.ndarray  #: (N, 3) m, base coordinates
    jacobian: np.ndarray | None = None  #: J_G (N, 6k, n): per end effector ẋ [m/rad] then ω [rad/rad]
    derivative: np.ndarray | None = None  #: ∂_i 𝒜 (N, n_i, 3, n)
    curvature: np.ndarray | None = None  #: F_ij (N, n, n, 3) [1/rad]


def curvature_of(connection: np.ndarray, derivative: np.ndarray) -> np.ndarray:
    """F_ij = ∂_i𝒜_j − ∂_j𝒜_i + 𝒜_i × 𝒜_j (N, n, n, 3) of 𝒜 (N, 3, n) and ∂_i𝒜 (N, n_i, 3, n)."""
    d = derivative.transpose(0, 1, 3, 2)  # (N, i, j, 3) = ∂_i 𝒜_j
    a = connection.transpose(0, 2, 1)  # (N, n, 3)
    return d - d.transpose(0, 2, 1, 3) + _cross(a[:, :, None], a[:, None, :])


@dataclass(frozen=True)
class Columns:
    """The joint columns a batch is evaluated for (all of them, or a loop's), and what each carries."""

    index: np.ndarray  #: (m,) their θ columns
    moves: np.ndarray  #: (m, P) 1.0 where the column's joint moves the pose
    poses: np.ndarray  #: (m,) the pose of each column's joint
    revolute: np.ndarray  #: (m,) 1.0 for a revolute (or continuous) joint, 0.0 for a slide
    axes: np.ndarray  #: (m, 3) unit axes in their joints' frames
    sub_mass: np.ndarray  #: (m,) kg, the mass each joint carries
    pairs: np.ndarray  #: (K, 2) the column pairs i < j, K = m(m − 1)/2
    deeper: np.ndarray  #: (K,) of a pair, the column whose joint carries the bodies both carry
    common: np.ndarray  #: (K,) 1.0 where the pair's joints carry bodies in common, 0.0 (two branches) if not

    @classmethod
    def of(cls, tree: SpatialTree, index: np.ndarray) -> Columns:
        moves, above = tree.moves()[index], tree.above()[np.ix_(index, index)]
        pairs = np.array(np.triu_indices(len(index), 1), dtype=int).T.reshape(-1, 2)
        i, j = pairs[:, 0], pairs[:, 1]
        axes = np.empty((tree.n, 3))
        axes[tree.columns] = tree.axes
        return cls(
            index=index,
            moves=moves,
            poses=tree.column_poses[index],
            revolute=(~tree.column_prismatic[index]).astype(float),
            axes=axes[index],
            sub_mass=moves @ tree.masses,
            pairs=pairs,
            deeper=np.where(above[j, i] > 0, i, j),  # j above i: i is the deeper
            common=((above[i, j] > 0) | (above[j, i] > 0)).astype(float),
        )


class SpatialMomentum:
    """Evaluates :class:`SpatialBatch` for joint values (N, n); see the module doc for the math."""

    def __init__(self, tree: SpatialTree, ends: Frames):
        self.tree, self.ends = tree, ends
        self.mass = float(tree.masses.sum())
        self._exact = ConnectionDerivative(tree)
        self._all = Columns.of(tree, np.arange(tree.n))
        self._subsets: dict[tuple[int, ...], Columns] = {}

    def _columns(self, joints: tuple[int, ...] | None) -> Columns:
        if joints is None:
            return self._all
        key = tuple(int(j) for j in joints)
        if key not in self._subsets:
            self._subsets[key] = Columns.of(self.tree, np.array(key, dtype=int))
        return self._subsets[key]

    @staticmethod
    def _field(cols: Columns, z: np.ndarray, o: np.ndarray, x: np.ndarray) -> np.ndarray:
        """u_c(x) (m, X, 3, N) of every column at points x (X, 3, N), its axes z and origins o (m, 3, N)."""
        rev = cols.revolute[:, None, None, None]
        return rev * _cross_rows(z[:, None], x[None] - o[:, None]) + (1 - rev) * z[:, None]

    def evaluate(
        self,
        theta: np.ndarray,
        *,
        jacobian: bool = False,
        curvature: bool = False,
        derivative: bool = False,
        joints: tuple[int, ...] | None = None,
        curvature_from: int = 0,
    ) -> SpatialBatch:
        """The batch of joint values θ (N, n): 𝒜, G's linear rows, I_lock, the CoM; J_G, F and ∂𝒜 on request
        (F from first derivatives alone, :meth:`_curvature`; with ``derivative`` the exact ∂𝒜 of
        :mod:`~pipeline.model.spatial_derivative` and F from it). ``joints``: only those columns (a loop's),
        in that order: (N, 3, m), (N, m, m, 3), …; ``curvature_from``: F of the configurations from there on
        only."""
        cols = self._columns(joints)
        q = self._walk(theta, cols)
        p_theta, l_theta, inverse, locked = self._sums(q, cols)
        a = -np.einsum("ijn,cjn->cin", inverse, l_theta)  # (n, 3, N)
        linear = _cross_rows(q["c"][None], a) - p_theta / self.mass
        batch: dict[str, Any] = {
            "connection": a.transpose(2, 1, 0),
            "base_linear": linear.transpose(2, 1, 0),
            "locked_inertia": locked.transpose(2, 0, 1),
            "center_of_mass": q["c"].T,
        }
        if jacobian:
            batch["jacobian"] = self._jacobian(q, cols, a=a, p_theta=p_theta)
        if derivative:
            _, exact = self._exact(theta)
            index = cols.index
            batch["derivative"] = exact[:, index][:, :, :, index]
            batch["curvature"] = curvature_of(batch["connection"], batch["derivative"])
        elif curvature:
            part = {k: v[..., curvature_from:] for k, v in q.items()}
            tail = slice(curvature_from, None)
            got = self._curvature(part, cols, a=a[..., tail], p_theta=p_theta[..., tail], inverse=inverse[..., tail])
            batch["curvature"] = got.transpose(3, 0, 1, 2)
        return SpatialBatch(**batch)

    def _walk(self, theta: np.ndarray, cols: Columns) -> dict[str, np.ndarray]:
        """The poses (rot, pos), body CoMs r and inertias iw, column axes z and origins o, the CoM c; all
        component-major."""
        tree = self.tree
        rot, pos = tree.walk_rows(theta)  # (P, 3, 3, N), (P, 3, N)
        r = pos + np.einsum("pikn,pk->pin", rot, tree.levers)
        moments, axes = tree.principal  # I_b = Σ λ_k a_k a_kᵀ, so R I Rᵀ = Σ λ_k (R a_k)(R a_k)ᵀ
        turned = np.ascontiguousarray((rot.transpose(0, 1, 3, 2) @ axes[:, None]).transpose(0, 1, 3, 2))  # R_b a_bk
        iw = np.einsum("pikn,pjkn->pijn", turned * moments[:, None, :, None], turned)
        z = np.einsum("cikn,ck->cin", rot[cols.poses], cols.axes)
        c = np.einsum("p,pin->in", tree.masses, r) / self.mass
        return dict(rot=rot, pos=pos, r=r, iw=iw, z=z, o=pos[cols.poses], c=c)

    def _sums(self, q: dict[str, np.ndarray], cols: Columns) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        r"""P_θ, L_θ (n, 3, N), I_lock⁻¹ and I_lock (3, 3, N) by subtree moments: with M_c, S_c = Σ m r and
        T_c = Σ m r rᵀ over the bodies joint c carries and :math:`Q_c = T_c - S_c o_c^T - o_c S_c^T + M_c o_c o_c^T`
        (their second moment about o_c), a revolute joint's :math:`P_c = z_c \times (S_c - M_c o_c)` and
        :math:`L_c = (\sum I_b + \mathrm{tr}\,Q_c\,\mathbf 1 - Q_c)\,z_c + (o_c - c)\times P_c`; a prismatic one's
        :math:`P_c = M_c z_c`, :math:`L_c = (S_c - M_c c)\times z_c` (the sums of the module doc, gathered; Q_c z_c and
        tr Q_c as vectors, T_c z_c = Σ m r (r·z_c))."""
        m, moves, rev, sub = self.tree.masses, cols.moves, cols.revolute, cols.sub_mass
        r, iw, z, o, c = q["r"], q["iw"], q["z"], q["o"], q["c"]
        mr = m[:, None, None] * r  # (P, 3, N)
        first = np.tensordot(moves, mr, axes=(1, 0))  # (n, 3, N)
        inertia = np.tensordot(moves, iw, axes=(1, 0))  # Σ I_b over what joint c carries
        # Q_c z_c and tr Q_c as vectors (T_c z_c = Σ m r (r·z_c)), without forming Q_c
        along = np.einsum("pin,cin->cpn", r, z) * (moves * m[None])[:, :, None]  # m_b (r_b·z_c) on what c carries
        t_z = np.einsum("cpn,pin->cin", along, r)
        t_trace = np.tensordot(moves, m[:, None] * np.einsum("pin,pin->pn", r, r), axes=(1, 0))  # (n, N)
        oz, sz = np.einsum("cin,cin->cn", o, z), np.einsum("cin,cin->cn", first, z)
        q_z = t_z - first * oz[:, None] - o * sz[:, None] + sub[:, None, None] * o * oz[:, None]
        q_trace = t_trace - 2 * np.einsum("cin,cin->cn", first, o) + sub[:, None] * np.einsum("cin,cin->cn", o, o)
        k_z = np.einsum("cijn,cjn->cin", inertia, z) + q_trace[:, None] * z - q_z  # the subtree's inertia about o_c
        p_rev = _cross_rows(z, first - sub[:, None, None] * o)
        l_rev = k_z + _cross_rows(o - c[None], p_rev)
        p_theta, l_theta = p_rev, l_rev
        if not rev.all():  # the slides' momenta in their columns
            keep = rev[:, None, None]
            p_theta = keep * p_rev + (1 - keep) * sub[:, None, None] * z
            l_theta = keep * l_rev + (1 - keep) * _cross_rows(first - sub[:, None, None] * c[None], z)
        q["first"], q["inertia"], q["mr"] = first, inertia, mr
        locked = self._locked(q)
        return p_theta, l_theta, _inverse(locked), locked

    def _locked(self, q: dict[str, np.ndarray]) -> np.ndarray:
        """I_lock (3, 3, N) [kg·m²]: Σ_b I_b + m_b (|d_b|² 1 − d_b d_bᵀ), d_b = r_b − c."""
        r, c = q["r"], q["c"]
        total = np.einsum("pin,pjn->ijn", self.tree.masses[:, None, None] * r, r) - self.mass * c[:, None] * c[None]
        locked = q["iw"].sum(0) - total
        spread = total[0, 0] + total[1, 1] + total[2, 2]
        for x in range(3):
            locked[x, x] += spread
        return locked

    def turns_and_curvature(self, theta: np.ndarray, rates: np.ndarray, split: int) -> tuple[np.ndarray, np.ndarray]:
        r"""ξ = 𝒜θ̇ (split, 3) [rad/s or rad per unit s] of the first ``split`` configurations (N, n) at their
        ``rates`` (split, n), and F_ij (N − split, n, n, 3) of the others, from one walk: the turns by one pass of
        velocities down the tree (:meth:`_turns`), the curvature by the subtree sums (:meth:`_curvature`)."""
        cols = self._all
        q = self._walk(theta, cols)
        used = ("r", "iw", "z", "o", "c")  # what the sums and the velocity pass read of the walk
        head = {k: np.ascontiguousarray(q[k][..., :split]) for k in used}
        tail = {k: np.ascontiguousarray(q[k][..., split:]) for k in used}
        turns = self._turns(head, cols, rates, _inverse(self._locked(head)))
        if split == len(theta):
            return turns, np.zeros((0, self.tree.n, self.tree.n, 3))
        p_theta, l_theta, inverse, _ = self._sums(tail, cols)
        a = -np.einsum("ijn,cjn->cin", inverse, l_theta)
        curvature = self._curvature(tail, cols, a=a, p_theta=p_theta, inverse=inverse)
        return turns, curvature.transpose(3, 0, 1, 2)

    def _turns(self, q: dict[str, np.ndarray], cols: Columns, rates: np.ndarray, inverse: np.ndarray) -> np.ndarray:
        r"""ξ = −I_lock⁻¹ L (N, 3) of joint rates (N, n): the bodies' motion built down the tree, each body's
        :math:`\omega_b = \omega_{parent} + \dot\theta_k z_k` and the velocity of the point at the origin
        :math:`V_b = V_{parent} - \dot\theta_k\, z_k \times o_k` (a slide: :math:`V_b = V_{parent} + \dot\theta_k z_k`),
        so :math:`v_b = V_b + \omega_b \times r_b` and :math:`L = \sum_b m_b\,d_b \times v_b + I_b\,\omega_b`:
        the momentum of all columns at once, without each column's sums."""
        tree, z, o, r = self.tree, q["z"], q["o"], q["r"]
        spin = np.zeros((tree.poses, 3, r.shape[-1]))
        drift = np.zeros_like(spin)
        for k in range(tree.poses - 1):
            parent, column = tree.parents[k], tree.columns[k]
            rate = rates[:, column]
            if cols.revolute[column]:
                spin[k + 1] = spin[parent] + rate * z[column]
                drift[k + 1] = drift[parent] - rate * _cross_rows(z[column], o[column])
            else:
                spin[k + 1], drift[k + 1] = spin[parent], drift[parent] + rate * z[column]
        velocity = drift + _cross_rows(spin, r)
        moment = np.einsum("p,pin->in", tree.masses, _cross_rows(r - q["c"][None], velocity))
        moment += np.einsum("pijn,pjn->in", q["iw"], spin)
        return -np.einsum("ijn,jn->ni", inverse, moment)

    def _curvature(
        self, q: dict[str, np.ndarray], cols: Columns, *, a: np.ndarray, p_theta: np.ndarray, inverse: np.ndarray
    ) -> np.ndarray:
        r"""F_ij (n, n, 3, N) from first derivatives alone. The second derivatives of the bodies' motion cancel in
        :math:`\Omega_{ij} = \partial_i L_j - \partial_j L_i = \sum_b [2 m_b u_{ib}\times u_{jb} + w_{ib}\times I_b
        w_{jb} - w_{jb}\times I_b w_{ib} - I_b (w_{ib}\times w_{jb})] - 2 P_i\times P_j / M`
        (u_ib, w_ib body b's velocity and turn per unit rate of joint i), so that
        :math:`F_{ij} = -I_{lock}^{-1}(\Omega_{ij} + \partial_i I_{lock}\,\mathcal A_j - \partial_j I_{lock}\,
        \mathcal A_i) + \mathcal A_i \times \mathcal A_j` with :math:`\partial_i I_{lock} = \sum_b [w_{ib}]_\times I_b
        - I_b [w_{ib}]_\times + m_b(2 d_b\cdot\delta_{ib}\,\mathbf 1 - \delta_{ib} d_b^T - d_b \delta_{ib}^T)`,
        :math:`\delta_{ib} = u_{ib} - P_i/M`. The numbers of :func:`curvature_of` of the exact ∂𝒜 (tested).

        The sums over bodies are moments of subtrees: a joint's field is affine, u_i(r) = rev_i z_i × r + b_i
        (b_i = −z_i × o_i, or z_i sliding), two joints of a tree carry in common the bodies below the deeper one
        (or none), and with that subtree's (M, S, T), Σ m u_i × u_j = −rev_i rev_j T (z_j × z_i)
        + rev_i (z_i × S) × b_j + rev_j b_i × (z_j × S) + M b_i × b_j, and Σ I_b w_ib ⊗ w_jb = rev_i rev_j I_common.
        F is antisymmetric, so each pair i < j is computed once."""
        rev, mass, sub = cols.revolute, self.mass, cols.sub_mass
        z, o = q["z"], q["o"]
        first, inertia = q["first"], q["inertia"]
        second = q["second"] = np.tensordot(cols.moves, q["mr"][:, :, None] * q["r"][:, None], axes=(1, 0))  # Σ m r rᵀ
        b = rev[:, None, None] * -_cross_rows(z, o) + (1 - rev)[:, None, None] * z  # (n, 3, N)
        d_locked = self._locked_derivative(q, cols, b=b)
        out = np.zeros((len(rev), len(rev), 3, z.shape[-1]))
        if not len(cols.pairs):
            return out
        i, j, d = cols.pairs[:, 0], cols.pairs[:, 1], cols.deeper  # per pair (K,): its columns, the deeper one
        zi, zj, bi, bj = z[i], z[j], b[i], b[j]
        rev_i, rev_j = rev[i][:, None, None], rev[j][:, None, None]
        e = _cross_rows(zj, zi)
        shared, held = inertia[d], first[d]  # the bodies both carry: their inertia and Σ m r
        points = -rev_i * rev_j * np.einsum("kxyn,kyn->kxn", second[d], e) + rev_i * _cross_rows(
            _cross_rows(zi, held), bj
        )
        points += rev_j * _cross_rows(bi, _cross_rows(zj, held)) + sub[d][:, None, None] * _cross_rows(bi, bj)
        on_j, on_i = np.einsum("kxyn,kyn->kxn", shared, zj), np.einsum("kxyn,kyn->kxn", shared, zi)
        turns = rev_i * rev_j * (_cross_rows(zi, on_j) + _cross_rows(on_i, zj) + np.einsum("kxyn,kyn->kxn", shared, e))
        omega = cols.common[:, None, None] * (2 * points + turns) - 2 * _cross_rows(p_theta[i], p_theta[j]) / mass
        rhs = omega + np.einsum("kxyn,kyn->kxn", d_locked[i], a[j]) - np.einsum("kxyn,kyn->kxn", d_locked[j], a[i])
        pair = -np.einsum("xyn,kyn->kxn", inverse, rhs) + _cross_rows(a[i], a[j])
        out[i, j], out[j, i] = pair, -pair
        return out

    def _locked_derivative(self, q: dict[str, np.ndarray], cols: Columns, *, b: np.ndarray) -> np.ndarray:
        r"""∂_i I_lock (n, 3, 3, N): :math:`[z_i]_\times I_i - I_i [z_i]_\times` (I_i the inertia joint i carries, zero
        for a slide) and the masses' :math:`2\,\mathrm{tr}(E_i)\mathbf 1 - E_i - E_i^T`,
        :math:`E_i = \sum m\,u_i(r)\,(r - c)^T = \mathrm{rev}_i [z_i]_\times (T_i - S_i c^T) + b_i (S_i - M_i c)^T`."""
        z, c, rev = q["z"], q["c"], cols.revolute
        first, second, inertia, sub = q["first"], q["second"], q["inertia"], cols.sub_mass
        turned = np.empty_like(inertia)  # [z_i]× I_i, column by column
        for col in range(3):
            turned[:, :, col] = _cross_rows(z, inertia[:, :, col])
        turned *= rev[:, None, None, None]
        spread = second - first[:, :, None] * c[None, None]  # Σ m r (r − c)ᵀ over what joint i carries
        e = np.empty_like(spread)
        for col in range(3):
            e[:, :, col] = _cross_rows(z, spread[:, :, col])
        e *= rev[:, None, None, None]
        e += b[:, :, None] * (first - sub[:, None, None] * c[None])[:, None]
        d_locked = turned + turned.transpose(0, 2, 1, 3) - e - e.transpose(0, 2, 1, 3)
        trace = 2 * (e[:, 0, 0] + e[:, 1, 1] + e[:, 2, 2])
        for x in range(3):
            d_locked[:, x, x] += trace
        return d_locked

    def _jacobian(self, q: dict[str, np.ndarray], cols: Columns, *, a: np.ndarray, p_theta: np.ndarray) -> np.ndarray:
        """J_G (N, 6k, n) in base coordinates (module doc)."""
        x = self.ends.place_rows(q["rot"], q["pos"])  # (k, 3, N)
        carried = cols.moves[:, self.ends.poses]  # (m, k)
        j_lin = carried[:, :, None, None] * self._field(cols, q["z"], q["o"], x)  # (m, k, 3, N)
        j_ang = (carried * cols.revolute[:, None])[:, :, None, None] * q["z"][:, None]
        lin = -_cross_rows((x - q["c"][None])[None], a[:, None]) - (p_theta / self.mass)[:, None] + j_lin
        ang = a[:, None] + j_ang  # (n, k, 3, N)
        out = np.concatenate([lin, ang], 2)  # (n, k, 6, N)
        return out.transpose(3, 1, 2, 0).reshape(out.shape[-1], -1, len(cols.index))
