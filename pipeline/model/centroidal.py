r"""The planar rows of the centroidal momentum matrix in closed form, for batches of configurations.

For a planar tree the zero-momentum conditions have a closed form in the bodies' CoM positions,
so a batch needs no per-configuration call. With the base at the origin (θ0 = 0), body b's CoM
:math:`p_b(\theta)` [m] (mass :math:`m_b` [kg], :math:`I_b` = izz about its CoM [kg·m²]), the
system CoM :math:`c = \sum m_b p_b / M` and :math:`\rho_b = p_b - c`:

- zero linear momentum fixes c in the inertial frame;
- zero angular momentum about c, :math:`D\,\dot\theta_0 + N\cdot\dot\theta = 0`, with

  .. math:: D = \sum_b m_b |\rho_b|^2 + \sum_b I_b, \qquad
            N_k = \sum_b m_b\, \rho_b \times \partial_k p_b + \sum_b I_b\, s_{kb},

  where :math:`s_{kb} = \pm 1` when joint k (axis ±z) moves body b and 0 otherwise, and
  :math:`\partial_k p_b = s_{kb}\,(p_b - o_k)^\perp` for joint k's origin :math:`o_k`
  (:math:`v^\perp = (-v_y, v_x)`). So the connection is :math:`g = -N/D`.

Curvature, from first derivatives only (the second derivatives cancel in the antisymmetric
part): with :math:`\partial_l D = 2\sum_b m_b\,\rho_b\cdot\partial_l p_b` and
:math:`C_{lk} = \sum_b m_b\,\partial_l\rho_b\times\partial_k\rho_b`,

.. math:: F_{lk} = \partial_l g_k - \partial_k g_l
          = -\frac{2 C_{lk}}{D} + \frac{N_k\,\partial_l D - N_l\,\partial_k D}{D^2}.

Base and end effectors. The base origin is :math:`c^* - R(\theta_0)\,c`, so its velocity in the
base frame is :math:`-(c^\perp g^T + \partial c)\,\dot\theta`: the linear rows of G. An end
effector :math:`x_E = c^* + R(\theta_0)(e - c)` gives
:math:`J_G(0, \theta) = (e - c)^\perp g^T + \partial e - \partial c` [m/rad]; with several end
effectors their rows are stacked in order (2k × n).

These are the numbers of Pinocchio's ``computeCentroidalMap`` (solved for the base rates) and of
its centroidal derivatives; :func:`~pipeline.model.reference.centroidal_by_pinocchio`
keeps that path as the reference both forms here (:meth:`PlanarCentroidal.evaluate` for batches,
:meth:`PlanarCentroidal.rows_at` for one configuration on Python floats) are tested against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .straight_line import Rows, straight_line_rows
from .tree import PlanarTree


@dataclass(frozen=True)
class CentroidalBatch:
    """Zero-momentum quantities of a batch of N configurations (base at the origin, θ0 = 0)."""

    connection: np.ndarray  #: g (N, n), rad/rad
    base_linear: np.ndarray | None  #: linear rows of G (N, 2, n), base-frame m/rad
    jacobian: np.ndarray | None  #: J_G(0, θ) (N, 2k, n), m/rad: two rows per end effector
    curvature: np.ndarray | None  #: F (N, n, n), 1/rad


class PlanarCentroidal:
    """Evaluates :class:`CentroidalBatch` for joint angles (N, n); see the module doc for the math."""

    def __init__(self, tree: PlanarTree):
        self.tree = tree
        s = tree.moves()
        self._column_pose = np.empty(tree.n, int)
        for k, (_, _, column, _) in enumerate(tree.chain):
            self._column_pose[column] = k + 1
        self._body_pose = np.array([b[0] for b in tree.bodies])
        self._mass = np.array([b[1] for b in tree.bodies])
        self._lever = np.array([[b[2], b[3]] for b in tree.bodies])
        self._izz_moves = s[:, self._body_pose] @ np.array([b[4] for b in tree.bodies])  # Σ_b I_b s_kb
        self._izz = float(sum(b[4] for b in tree.bodies))
        self._body_moves = s[:, self._body_pose]  # (n, B)
        self._mass_moves = (self._body_moves * self._mass).T.copy()  # (B, n)
        self._moved_mass = self._mass_moves.sum(axis=0)
        self._ee_moves = [s[:, pose] for pose, _ in tree.end_effectors]  # (n,) per end effector
        self._total_mass = float(self._mass.sum())
        self._rows = straight_line_rows(tree)  # one configuration on Python floats (:meth:`rows_at`)

    def rows_at(self, theta: Sequence[float], theta0: float = 0.0) -> Rows:
        """One configuration on Python floats: g, G's two linear rows and J_G's two rows, each n numbers
        [rad/rad, m/rad], in the inertial frame of a base turned by θ0 [rad]; the formulas of
        :meth:`evaluate`, which hold in any frame, walked from the base pose (0, 0, θ0), without numpy's
        per-call cost (for ODE right-hand sides): straight-line code written for this tree
        (:mod:`pipeline.model.straight_line`)."""
        return self._rows(theta, theta0)

    def _about_the_com(self, theta: np.ndarray) -> tuple[Any, ...]:
        """Joint poses (:meth:`~pipeline.model.tree.PlanarTree.walk_rows`, pose-major), the bodies' CoMs
        p_b (px, py), the system CoM c (cx, cy), ρ_b = p_b − c (rx, ry) and the locked inertia D, for
        joint angles (N, n); bodies along the first axis (B, N), configurations along the last."""
        poses = self.tree.walk_rows(theta)
        x, y, _, c, s = poses
        m, M, pose = self._mass, self._total_mass, self._body_pose
        lx, ly = self._lever[:, 0:1], self._lever[:, 1:2]
        px, py = x[pose] + c[pose] * lx - s[pose] * ly, y[pose] + s[pose] * lx + c[pose] * ly  # (B, N)
        cx, cy = m @ px / M, m @ py / M
        rx, ry = px - cx, py - cy
        d = m @ (rx * rx + ry * ry) + self._izz
        return poses, px, py, cx, cy, rx, ry, d

    def locked_inertia(self, theta: np.ndarray) -> np.ndarray:
        """D (N,) [kg·m²]: the whole system's moment of inertia about its CoM with the joints locked,
        the base-yaw entry of the angular row of the centroidal momentum matrix."""
        return self._about_the_com(theta)[-1]

    def evaluate(
        self, theta: np.ndarray, base: bool = False, jacobian: bool = False, curvature: bool = False
    ) -> CentroidalBatch:
        """g; G's linear rows, J_G(0, θ) and F when asked. ``theta`` is (N, n), rad.

        Computed joint-major ((n, N), (n, B, N): each row a contiguous run over the configurations)
        and returned configuration-major, C-contiguous (a caller's products see the layout they always
        had, and so round the same)."""
        poses, px, py, cx, cy, rx, ry, d = self._about_the_com(theta)
        x, y, _, c, s = poses
        m, M = self._mass, self._total_mass
        ox, oy = x[self._column_pose], y[self._column_pose]  # joint origins (n, N)
        ms = self._mass_moves.T  # (n, B): m_b s_kb
        # ρ_b × ∂_k p_b = s_kb ρ_b·(p_b − o_k); summed with m_b as products with the (n, B) matrix
        num = ms @ (rx * px + ry * py) - ox * (ms @ rx) - oy * (ms @ ry) + self._izz_moves[:, None]
        g = -num / d
        base_linear = j_g = f = None
        if not (base or jacobian or curvature):
            return CentroidalBatch(np.ascontiguousarray(g.T), None, None, None)
        # ∂c/∂θ_k = Σ_b m_b s_kb (p_b − o_k)⊥ / M
        moved = self._moved_mass[:, None]  # (n, 1) Σ_b m_b s_kb
        dcx, dcy = -(ms @ py - oy * moved) / M, (ms @ px - ox * moved) / M
        if base:
            base_linear = np.ascontiguousarray(np.stack([cy * g - dcx, -cx * g - dcy]).transpose(2, 0, 1))
        if jacobian:  # two rows per end effector, in their order
            rows = []
            for (ee_pose, (ex_off, ey_off, _)), ee_moves in zip(self.tree.end_effectors, self._ee_moves):
                ex = x[ee_pose] + c[ee_pose] * ex_off - s[ee_pose] * ey_off
                ey = y[ee_pose] + s[ee_pose] * ex_off + c[ee_pose] * ey_off
                moves = ee_moves[:, None]
                rows += [-(ey - cy) * g - moves * (ey - oy) - dcx, (ex - cx) * g + moves * (ex - ox) - dcy]
            j_g = np.ascontiguousarray(np.stack(rows).transpose(2, 0, 1))
        if curvature:
            moves = self._body_moves[:, :, None]  # (n, B, 1)
            dpx = -moves * (py[None] - oy[:, None])  # ∂p_b/∂θ_k (n, B, N)
            dpy = moves * (px[None] - ox[:, None])
            drx, dry = dpx - dcx[:, None], dpy - dcy[:, None]
            # the sums over bodies as per-configuration matrix products (N, n, B) @ (N, B, ·), numpy's
            # (its summation order: the same numbers for every batch)
            cross = np.matmul((drx * m[:, None]).transpose(2, 0, 1), dry.transpose(2, 1, 0))  # (N, n, n)
            cross = cross - cross.transpose(0, 2, 1)  # Σ m (∂_lρ × ∂_kρ)
            dd = np.matmul(dpx.transpose(2, 0, 1), (rx * m[:, None]).T[:, :, None])
            dd = 2 * (dd + np.matmul(dpy.transpose(2, 0, 1), (ry * m[:, None]).T[:, :, None]))[..., 0]  # (N, n)
            outer = num.T[:, None, :] * dd[:, :, None]  # N_k ∂_l D at [l, k]
            f = -2 * cross / d[:, None, None] + (outer - outer.transpose(0, 2, 1)) / (d * d)[:, None, None]
        return CentroidalBatch(np.ascontiguousarray(g.T), base_linear, j_g, f)
