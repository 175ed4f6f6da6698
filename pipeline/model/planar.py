r"""A free-floating planar arm: Pinocchio's model of a URDF on a planar root joint.

Configuration. The base (spacecraft) moves in the plane: its CoM-frame origin at
:math:`(x_0, y_0)` [m] and its orientation :math:`\theta_0` [rad]. The arm has n revolute
joints :math:`\theta = (\theta_1, \dots, \theta_n)` [rad] about z. Pinocchio's planar root
joint stores :math:`q = (x_0, y_0, \cos\theta_0, \sin\theta_0, \theta)` and
:math:`v = (v_x, v_y, \omega, \dot\theta)` with the base linear velocity in the **base** frame.

Zero momentum. With :math:`A_G(q)` the centroidal momentum matrix (Pinocchio's
``computeCentroidalMap``: rows linear xyz then angular xyz, about the system CoM), the
planar rows :math:`A = A_G[(x, y, \omega_z)]` split into base columns :math:`A_b` (3×3) and
joint columns :math:`A_j` (3×n). Zero linear and angular momentum,
:math:`A_b v_b + A_j \dot\theta = 0`, gives the base velocity as a linear map of the joint
rates

.. math:: v_b = G(\theta)\,\dot\theta, \qquad G = -A_b^{-1} A_j .

G does not depend on the base pose when :math:`v_b` is expressed in the base frame; in the
inertial frame its linear rows are rotated by :math:`R(\theta_0)`. Its yaw row is the
connection of Eq. (3), :math:`d\theta_0 = g(\theta)\cdot d\theta` (dimensionless, rad/rad).

Curvature. :math:`F_{ij} = \partial g_j/\partial\theta_i - \partial g_i/\partial\theta_j`
[rad⁻¹]; for n = 2 the scalar :math:`F = F_{12}` of Eq. (6). Derivatives are analytic:
differentiating :math:`A_b G + A_j = 0` gives
:math:`\partial_i G = -A_b^{-1}\,(\partial_i A)\,[G; I]`, and the column k of
:math:`(\partial_i A)[G; I]` is the joint-i column of :math:`\partial h/\partial q` at the
velocity :math:`w_k = [G_{:,k}; e_k]`, from Pinocchio's ``computeCentroidalDynamicsDerivatives``.

Generalized Jacobian (Eq. 11). With :math:`J_E` the end-effector point Jacobian (xy rows,
world-aligned), :math:`J_G(\theta_0, \theta) = J_{E,b}\,G + J_{E,j}` [m/rad], so that
:math:`\dot x_E = J_G \dot\theta` under zero momentum. It depends on :math:`\theta_0` only
through a rotation: :math:`J_G(\theta_0, \theta) = R(\theta_0) J_G(0, \theta)`.

Two paths, the same numbers (tested to rounding). :func:`pipeline.model.reference.centroidal_by_pinocchio`
calls Pinocchio's ``computeCentroidalMap`` as above, one configuration at a time, with F from the
derivatives: the reference. Every other method evaluates the same planar rows of the centroidal
momentum matrix in closed form from the model's placements and inertias
(:mod:`pipeline.model.centroidal`): batches (shape (..., n) in, the same leading shape out) with no
call per configuration, and single configurations (ODE right-hand sides:
:meth:`PlanarArm.rows_at`) on Python floats.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import UrdfError
from .arm import Poses, paths_within
from .centroidal import PlanarCentroidal
from .loading import body_of, build_model, encode_joints, end_effector_names, joint_slots
from .straight_line import Rows
from .tree import PlanarTree, placed
from .urdf import ArmDescription, describe_urdf


@dataclass(frozen=True)
class Body:
    """A rigid body of the arm as Pinocchio sees it (fixed links merged in)."""

    name: str
    mass: float  #: kg
    com: tuple[float, float]  #: CoM in the body frame, m
    izz: float  #: moment of inertia about z through the CoM, kg·m²


@dataclass(frozen=True)
class Kinematics:
    """Positions of a batch of configurations, in the inertial frame."""

    end_effector: np.ndarray  #: (..., 2) m, the first end effector
    center_of_mass: np.ndarray  #: (..., 2) m, the whole system's CoM
    link_poses: np.ndarray  #: (..., L, 3) x [m], y [m], yaw [rad] of each body frame
    end_effectors: np.ndarray  #: (..., k, 2) m, every end effector in order


def rotation(angle: ArrayLike) -> np.ndarray:
    """Planar rotation matrices R(angle), shape (..., 2, 2)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def rotate(c: Any, s: Any, x: Any, y: Any) -> tuple[Any, Any]:
    """R(θ0) (x, y) with c = cos θ0, s = sin θ0, on arrays that broadcast (a batch turned by its base
    angles)."""
    return c * x - s * y, s * x + c * y


def _planar(placement: pin.SE3) -> tuple[float, float, float]:
    """(x, y, yaw) of a placement in the plane (the URDF check allows only yaw rotations)."""
    r = placement.rotation
    return float(placement.translation[0]), float(placement.translation[1]), float(np.arctan2(r[1, 0], r[0, 0]))


def _floats(theta: ArrayLike) -> list[float]:
    """Joint angles of one configuration as a list of Python floats."""
    return theta if isinstance(theta, list) else np.asarray(theta, float).tolist()


class PlanarArm:
    """A planar tree of arms on a free-floating base, loaded from a URDF into Pinocchio: the planar model
    of :class:`~pipeline.model.arm.Arm`.

    Args:
        urdf: path of the URDF (validated by :func:`pipeline.urdf.describe_urdf`).
        end_effector: name of the link (or joint) whose origin is the end effector, or several names:
            J_G then stacks their rows (2k × n) in that order.
    """

    kind = "planar"  #: the model (:class:`~pipeline.model.arm.Arm`)
    attitude_rows = 1  #: the connection gives θ̇0

    def __init__(
        self,
        urdf: str | Path,
        end_effector: str | Sequence[str] = "end_effector",
        *,
        locked: Mapping[str, float] | None = None,
    ):
        self.description: ArmDescription = describe_urdf(urdf, model="planar", locked=locked)
        self.urdf_path = Path(urdf).resolve()
        self.model = build_model(self.description, pin.JointModelPlanar())
        self.data = self.model.createData()
        names = end_effector_names(self.model, self.description, end_effector)
        #: every end effector's frame name, in the order of J_G's row pairs
        self.end_effectors = names
        self.end_effector = names[0]  #: the first end effector
        self._ee_frames = [self.model.getFrameId(name) for name in names]
        self.joint_names = tuple(j.name for j in self.description.arm_joints)
        #: (n, 2) lower and upper joint limits, rad (±inf for a continuous joint)
        self.joint_limits = np.array([j.bounds for j in self.description.arm_joints])
        self.n = len(self.joint_names)
        model = self.model
        # q layout of each arm joint (start index, 1 for a revolute joint, 2 for a continuous one), and each
        # joint column's index in Pinocchio's velocity (its own depth-first order may differ in a tree)
        self._q_slots, self.velocity_columns = joint_slots(model, self.joint_names)
        self.body_names = (self.description.base_link,) + tuple(j.child for j in self.description.arm_joints)
        #: the body each body hangs from (index into body_names; -1 for the base): a tree's drawing
        self.body_parents = (-1,) + tuple(self._body_of(j.parent) for j in self.description.arm_joints)
        #: the body that carries each end effector (index into body_names)
        self.end_effector_bodies = tuple(self._body_of(name) for name in names)
        self._body_frames = [model.getFrameId(name) for name in self.body_names]
        body_joints = [1] + [model.getJointId(j.name) for j in self.description.arm_joints]
        self.bodies = tuple(
            Body(
                name,
                float(model.inertias[jid].mass),
                (float(model.inertias[jid].lever[0]), float(model.inertias[jid].lever[1])),
                float(model.inertias[jid].inertia[2, 2]),
            )
            for name, jid in zip(self.body_names, body_joints)
        )
        self.total_mass = float(sum(b.mass for b in self.bodies))
        #: the arm as planar transforms (joint placements, bodies, end effectors), for the batched model and MJCF
        self.tree = self._planar_tree()
        self._centroidal = PlanarCentroidal(self.tree)

    def _body_of(self, frame: str) -> int:
        """The index in :attr:`body_names` of the body a link (or a joint's child) belongs to."""
        return body_of(self.description, self.joint_names, frame)

    def _planar_tree(self) -> PlanarTree:
        """The model as planar transforms: per arm joint (parent index in the pose list, placement
        (x, y, yaw), joint-angle column, axis sign); bodies as (pose index, mass, CoM x, y, izz); end
        effectors as (pose index, placement). Pose k is Pinocchio's joint k + 1 (0: the planar root)."""
        model = self.model
        if np.linalg.norm(_planar(model.jointPlacements[1])) > 1e-12:
            raise UrdfError(f"{self.urdf_path}: the root joint has a placement; the base must be the root link")
        signs = {j.name: j.axis_sign for j in self.description.arm_joints}
        chain = []
        for jid in range(2, model.njoints):
            name = model.names[jid]
            chain.append(
                (model.parents[jid] - 1, _planar(model.jointPlacements[jid]), self.joint_names.index(name), signs[name])
            )
        frames = model.frames
        self._frames = [(frames[f].parentJoint - 1, _planar(frames[f].placement)) for f in self._body_frames]
        ends = tuple((model.frames[f].parentJoint - 1, _planar(model.frames[f].placement)) for f in self._ee_frames)
        bodies = tuple(
            (
                jid - 1,
                float(model.inertias[jid].mass),
                float(model.inertias[jid].lever[0]),
                float(model.inertias[jid].lever[1]),
                float(model.inertias[jid].inertia[2, 2]),
            )
            for jid in range(1, model.njoints)
        )
        return PlanarTree(tuple(chain), bodies, ends, self.n)

    # ------------------------------------------------------------------ configurations
    def _flatten(self, theta: ArrayLike) -> tuple[np.ndarray, tuple[int, ...]]:
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 0 or theta.shape[-1] != self.n:
            raise ValueError(f"joint angles must have shape (..., {self.n}), got {theta.shape}")
        return theta.reshape(-1, self.n), theta.shape[:-1]

    def configuration(self, theta: ArrayLike, base: ArrayLike | None = None) -> np.ndarray:
        """Pinocchio configurations q, shape (..., nq), of joint angles and base poses.

        Args:
            theta: joint angles (..., n), rad.
            base: base poses (..., 3) as (x0 [m], y0 [m], θ0 [rad]); identity when None.
        """
        flat, lead = self._flatten(theta)
        q = np.zeros((flat.shape[0], self.model.nq))
        if base is None:
            q[:, 2] = 1.0
        else:
            base = np.broadcast_to(np.asarray(base, dtype=float), lead + (3,)).reshape(-1, 3)
            q[:, 0:2] = base[:, 0:2]
            q[:, 2] = np.cos(base[:, 2])
            q[:, 3] = np.sin(base[:, 2])
        encode_joints(q, flat, self._q_slots)
        return q.reshape(lead + (self.model.nq,))

    # ------------------------------------------------------------------ base velocity map
    def rows_at(self, theta: ArrayLike, theta0: float) -> Rows:
        r"""g, G's two linear rows and J_G's 2k rows at one configuration, as Python floats [rad/rad, m/rad],
        in the inertial frame of a base turned by θ0 [rad]: the numbers of the batched methods without
        numpy's per-call cost, for ODE right-hand sides
        (:meth:`~pipeline.model.centroidal.PlanarCentroidal.rows_at`)."""
        return self._centroidal.rows_at(_floats(theta), theta0)

    def base_velocity_map_and_jacobian_at(self, theta: ArrayLike, theta0: float) -> tuple[np.ndarray, np.ndarray]:
        r"""G(θ0, θ) (3, n) and J_G(θ0, θ) (2k, n) at one configuration: :meth:`rows_at` as arrays."""
        g, gx, gy, jacobian = self._centroidal.rows_at(_floats(theta), theta0)
        return np.array([gx, gy, g]), np.array(jacobian)

    def base_velocity_map(self, theta: ArrayLike, theta0: ArrayLike = 0.0) -> np.ndarray:
        r"""G(θ0, θ), shape (..., 3, n): (ẋ0 [m/s], ẏ0 [m/s], θ̇0 [rad/s]) per joint rate [rad/s].

        The linear rows are in the inertial frame: :math:`R(\theta_0)` times the base-frame map.
        """
        flat, lead = self._flatten(theta)
        batch = self._centroidal.evaluate(flat, base=True)
        assert batch.base_linear is not None
        angle = np.broadcast_to(np.asarray(theta0, dtype=float), lead).reshape(-1, 1)
        out = np.empty((flat.shape[0], 3, self.n))
        out[:, 0], out[:, 1] = rotate(np.cos(angle), np.sin(angle), batch.base_linear[:, 0], batch.base_linear[:, 1])
        out[:, 2] = batch.connection
        return out.reshape(lead + (3, self.n))

    def locked_inertia(self, theta: ArrayLike) -> np.ndarray:
        """I(θ) (...,) [kg·m²]: the system's moment of inertia about its CoM with the joints locked (the
        base-yaw column of the centroidal momentum matrix's angular row). With angular momentum L0 about
        the CoM the base turns by θ̇0 = g·θ̇ + L0 / I(θ)."""
        flat, lead = self._flatten(theta)
        return self._centroidal.locked_inertia(flat).reshape(lead)

    def connection(self, theta: ArrayLike) -> np.ndarray:
        """The connection g(θ) of Eq. (3), shape (..., n): dθ0 = g·dθ (rad per rad)."""
        flat, lead = self._flatten(theta)
        return self._centroidal.evaluate(flat).connection.reshape(lead + (self.n,))

    @property
    def jacobian_rows(self) -> int:
        """2k: the rows of J_G, two per end effector."""
        return 2 * len(self.end_effectors)

    def generalized_jacobian(self, theta: ArrayLike, attitude: ArrayLike = 0.0) -> np.ndarray:
        """J_G(θ0, θ) of Eq. (11) at base angles θ0 = ``attitude`` [rad], shape (..., 2k, n): inertial ẋ_E
        [m/s] per joint rate [rad/s], the rows of each end effector in order."""
        flat, lead = self._flatten(theta)
        j_g = self._centroidal.evaluate(flat, jacobian=True).jacobian
        assert j_g is not None
        angle = np.broadcast_to(np.asarray(attitude, dtype=float), lead).reshape(-1, 1, 1)
        out = np.empty_like(j_g)
        out[:, 0::2], out[:, 1::2] = rotate(np.cos(angle), np.sin(angle), j_g[:, 0::2], j_g[:, 1::2])
        return out.reshape(lead + (self.jacobian_rows, self.n))

    def connection_and_jacobian(self, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """g(θ) (..., n) and J_G(0, θ) (..., 2k, n) from one pass over the configurations."""
        flat, lead = self._flatten(theta)
        batch = self._centroidal.evaluate(flat, jacobian=True)
        assert batch.jacobian is not None
        return batch.connection.reshape(lead + (self.n,)), batch.jacobian.reshape(lead + (self.jacobian_rows, self.n))

    def curvature_matrix(self, theta: ArrayLike) -> np.ndarray:
        r"""F_ij = ∂g_j/∂θ_i − ∂g_i/∂θ_j, shape (..., n, n), rad⁻¹ (:mod:`~pipeline.model.centroidal`)."""
        flat, lead = self._flatten(theta)
        f = self._centroidal.evaluate(flat, curvature=True).curvature
        assert f is not None
        return f.reshape(lead + (self.n, self.n))

    def curvature(self, theta: ArrayLike) -> np.ndarray:
        """F(θ) of Eq. (6), shape (...), for n = 2; the matrix F_ij of shape (..., n, n) for n > 2."""
        f = self.curvature_matrix(theta)
        return f[..., 0, 1] if self.n == 2 else f

    def within_limits(self, theta: ArrayLike) -> bool:
        """Whether every joint angle of configurations (..., n) lies inside its URDF limits."""
        return bool(self.paths_within_limits(np.asarray(theta, float)[None]).all())

    def paths_within_limits(self, theta: ArrayLike) -> np.ndarray:
        """(M,) whether every sample of each of M paths (M, ..., n) lies inside the joint limits."""
        return paths_within(self.joint_limits, theta)

    # ------------------------------------------------------------------ positions
    def kinematics(self, theta: ArrayLike, base: ArrayLike) -> Kinematics:
        r"""End effector, system CoM and body-frame poses at joint angles (..., n) and base poses (..., 3).

        Batched: planar poses (x, y, yaw) compose as :math:`(p, a) \circ (p', a') = (p + R(a) p', a + a')`
        along the chain, from the model's joint placements, joint axes (±z), frame placements and body
        CoMs; no per-configuration call. The same numbers as Pinocchio's forward kinematics (tested).
        """
        flat, lead = self._flatten(theta)
        base = np.broadcast_to(np.asarray(base, float), lead + (3,)).reshape(-1, 3)
        walk = self.tree.walk(flat, base)
        yaw = walk[2]

        def frame(pose: int, offset: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return (*placed(walk, pose, offset[0], offset[1]), yaw[:, pose] + offset[2])

        poses = np.stack([np.stack(frame(j, off), -1) for j, off in self._frames], 1)
        poses[..., 2] = np.arctan2(np.sin(poses[..., 2]), np.cos(poses[..., 2]))
        ends = np.stack([np.stack(placed(walk, j, off[0], off[1]), -1) for j, off in self.tree.end_effectors], 1)
        com = sum(m * np.stack(placed(walk, j, lx, ly), -1) for j, m, lx, ly, _ in self.tree.bodies) / self.total_mass
        k = len(self.end_effectors)
        return Kinematics(
            ends[:, 0].reshape(lead + (2,)),
            np.asarray(com).reshape(lead + (2,)),
            poses.reshape(lead + (len(self._frames), 3)),
            ends.reshape(lead + (k, 2)),
        )

    def end_effector_position(self, theta: ArrayLike, base: ArrayLike) -> np.ndarray:
        """End-effector position (..., 2) [m] in the inertial frame."""
        return self.kinematics(theta, base).end_effector

    def base_for_center_of_mass(self, theta: ArrayLike, theta0: ArrayLike, center_of_mass: ArrayLike) -> np.ndarray:
        """Base poses (..., 3) = (x0, y0, θ0) that put the system CoM at ``center_of_mass`` [m].

        The CoM is :math:`p_0 + R(\\theta_0)\\,c(\\theta)` with :math:`c` the CoM seen from a base
        at the origin; so :math:`p_0 = c^* - R(\\theta_0)\\,c(\\theta)`.
        """
        flat, lead = self._flatten(theta)
        c_local = self.kinematics(flat, np.zeros(3)).center_of_mass
        theta0 = np.broadcast_to(np.asarray(theta0, float), lead).reshape(-1)
        target = np.broadcast_to(np.asarray(center_of_mass, float), lead + (2,)).reshape(-1, 2)
        p0 = target - np.einsum("kij,kj->ki", rotation(theta0), c_local)
        return np.concatenate([p0, theta0[:, None]], axis=1).reshape(lead + (3,))

    def momentum(self, theta: ArrayLike, base: ArrayLike, base_rate: ArrayLike, theta_rate: ArrayLike) -> np.ndarray:
        """Linear momentum (px, py, 0) [kg·m/s] and angular momentum (0, 0, Lz) about the CoM [kg·m²/s],
        (..., 6): the planar rows of the momentum, the others zero in this model.

        Computed by Pinocchio's ``computeCentroidalMomentum`` from the state, independently of the
        base velocity map G: ``base_rate`` is (ẋ0, ẏ0, θ̇0) in the inertial frame, shape (..., 3).
        """
        flat, lead = self._flatten(theta)
        base = np.broadcast_to(np.asarray(base, float), lead + (3,)).reshape(-1, 3)
        base_rate = np.broadcast_to(np.asarray(base_rate, float), lead + (3,)).reshape(-1, 3)
        rates = np.asarray(theta_rate, float).reshape(-1, self.n)
        q = self.configuration(flat, base).reshape(-1, self.model.nq)
        v = np.empty((q.shape[0], self.model.nv))
        local = np.einsum("kji,kj->ki", rotation(base[:, 2]), base_rate[:, :2])  # R^T ẋ
        v[:, :2], v[:, 2], v[:, self.velocity_columns] = local, base_rate[:, 2], rates
        out = np.zeros((q.shape[0], 6))
        for k in range(q.shape[0]):
            h = pin.computeCentroidalMomentum(self.model, self.data, q[k], v[k])
            out[k, [0, 1, 5]] = (h.linear[0], h.linear[1], h.angular[2])
        return out.reshape(lead + (6,))

    def base_twist(self, base: ArrayLike, base_rate: ArrayLike) -> np.ndarray:
        """(ẋ0, ẏ0, 0, 0, 0, θ̇0) (..., 6) of base rates (..., 3): the base's velocity in space."""
        rate = np.asarray(base_rate, float)
        out = np.zeros(rate.shape[:-1] + (6,))
        out[..., 0], out[..., 1], out[..., 5] = rate[..., 0], rate[..., 1], rate[..., 2]
        return out

    def poses(self, theta: ArrayLike, base: ArrayLike) -> Poses:
        """The poses of :class:`~pipeline.model.arm.Poses` at joint angles (..., n) and base poses (..., 3)
        (x0 [m], y0 [m], θ0 [rad]): :meth:`kinematics` in the plane z = 0, every attitude a turn about z."""
        kin = self.kinematics(theta, base)
        lead = kin.end_effector.shape[:-1]
        base = np.broadcast_to(np.asarray(base, float), lead + (3,))
        links = kin.link_poses  # (..., B, 3)
        parents = np.stack(
            [np.zeros_like(links[..., 0, :]) if p < 0 else links[..., p, :] for p in self.body_parents], -2
        )
        carriers = links[..., list(self.end_effector_bodies), :]
        tips = np.concatenate([kin.end_effectors, carriers[..., 2:3]], -1)  # each tip turned as its body
        relative = np.concatenate([_relative(parents, links), _relative(carriers, tips)], -2)  # (..., B + k, 3)
        frames = np.concatenate([in_space(relative[..., :2]), yaw_quaternions(relative[..., 2])], -1)
        return Poses(
            in_space(base[..., :2]),
            yaw_quaternions(base[..., 2]),
            in_space(kin.end_effectors),
            in_space(kin.center_of_mass),
            frames,
        )


def in_space(xy: np.ndarray) -> np.ndarray:
    """Plane points (..., 2) as 3-vectors (..., 3) with z = 0 [m]."""
    return np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], -1)


def _relative(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """The planar poses (..., 3) (x, y, yaw) of ``child`` in the frames of ``parent`` (both inertial poses)."""
    c, s = np.cos(parent[..., 2]), np.sin(parent[..., 2])
    dx, dy = child[..., 0] - parent[..., 0], child[..., 1] - parent[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, child[..., 2] - parent[..., 2]], axis=-1)


def yaw_quaternions(angle: ArrayLike) -> np.ndarray:
    """Unit quaternions (..., 4) (x, y, z, w) of turns by ``angle`` [rad] about z: (0, 0, sin a/2, cos a/2)."""
    half = 0.5 * np.asarray(angle, float)
    out = np.zeros(half.shape + (4,))
    out[..., 2], out[..., 3] = np.sin(half), np.cos(half)
    return out
