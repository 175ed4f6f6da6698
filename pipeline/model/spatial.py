r"""A free-floating spatial arm: Pinocchio's model of a URDF on a free-flyer root joint.

Configuration. The base's origin :math:`p_0` [m] and attitude :math:`R_0 \in SO(3)` (a unit quaternion
x, y, z, w), and n joints θ (revolute and continuous [rad], prismatic [m]) about any axes. Pinocchio's
free-flyer stores :math:`q = (p_0, q_0, \theta)` (a continuous joint as cos, sin) and
:math:`v = (v_{local}, \omega_{local}, \dot\theta)`, the base twist in base coordinates.

Zero momentum. From the centroidal momentum matrix :math:`A_G = [A_b\; A_\theta]` (6 × (6 + n)),
:math:`A_b v_b + A_\theta\dot\theta = 0` gives the base twist per joint rate,
:math:`G(\theta) = -A_b^{-1}A_\theta` (6 × n, base coordinates, independent of the base's pose), and its
angular rows are the **connection** :math:`\mathcal A(\theta)` (3 × n): :math:`\omega_{base} = \mathcal A
\dot\theta` in base coordinates, :math:`\dot R_0 = R_0[\mathcal A\dot\theta]_\times`. The batched methods
evaluate these rows in closed form (:mod:`pipeline.model.spatial_momentum`, the same numbers as
Pinocchio's path of :mod:`pipeline.model.reference` to rounding), with the exact derivatives, the
curvature :math:`F_{ij} = \partial_i\mathcal A_j - \partial_j\mathcal A_i + \mathcal A_i\times\mathcal
A_j` and the **generalized Jacobian** J_G: six rows per end effector (tool velocity [m/rad], then its
angular velocity [rad/rad]), in the inertial frame for a base attitude.

Margin. The task rows of J_G (``task = "position"``: each end effector's three velocity rows;
``"pose"``: all six) lose rank at a dynamic singularity; the margin is their smallest singular value
σ_min [m/rad].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from ..errors import UrdfError
from .arm import Poses, paths_within
from .loading import body_of, build_model, encode_joints, end_effector_names, joint_slots
from .spatial_momentum import SpatialBatch, SpatialMomentum
from .spatial_tree import Frames, SpatialTree
from .urdf import TASKS, ArmDescription, describe_urdf

IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  #: a base pose at the origin: position, quaternion x, y, z, w


@dataclass(frozen=True)
class SpatialBody:
    """A rigid body of the arm as Pinocchio sees it (fixed links merged in), in its joint's frame."""

    name: str
    mass: float  #: kg
    com: tuple[float, float, float]  #: m
    inertia: np.ndarray  #: (3, 3) kg·m², about the CoM


def attitude_matrices(attitude: ArrayLike) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) (x, y, z, w; scipy's)."""
    q = np.asarray(attitude, float)
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(q.shape[:-1] + (3, 3))


@dataclass(frozen=True)
class LoopModel:
    """A spatial arm with only a loop's joints free (:meth:`SpatialArm.restricted`): their connection and curvature."""

    momentum: SpatialMomentum

    def connection(self, theta: np.ndarray) -> np.ndarray:
        """𝒜 (..., 3, m) of the loop joints' values (..., m) [rad/rad]."""
        flat = np.asarray(theta, float)
        a = self.momentum.evaluate(flat.reshape(-1, flat.shape[-1])).connection
        return a.reshape(flat.shape[:-1] + a.shape[1:])

    def turns(self, theta: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """ξ = 𝒜θ′ (N, 3) of configurations (N, m) at rates (N, m)."""
        return self.momentum.turns_and_curvature(np.asarray(theta, float), np.asarray(rates, float), len(theta))[0]

    def turns_and_curvature(self, theta: np.ndarray, rates: np.ndarray, split: int) -> tuple[np.ndarray, np.ndarray]:
        """ξ = 𝒜θ′ (split, 3) of the first ``split`` configurations of (N, m) at their rates (split, m), and F_ij
        (N − split, m, m, 3) of the others, from one batched walk."""
        return self.momentum.turns_and_curvature(np.asarray(theta, float), np.asarray(rates, float), split)

    def curvature_matrix(self, theta: np.ndarray) -> np.ndarray:
        """F_ij (..., m, m, 3) of the loop joints' values (..., m) [1/rad]."""
        flat = np.asarray(theta, float)
        f = self.momentum.evaluate(flat.reshape(-1, flat.shape[-1]), curvature=True).curvature
        assert f is not None
        return f.reshape(flat.shape[:-1] + f.shape[1:])


class SpatialArm:
    """A tree of arms on a free-floating base in space, loaded from a URDF into Pinocchio: the spatial model
    of :class:`~pipeline.model.arm.Arm` (module doc).

    Args:
        urdf: path of the URDF (validated by :func:`pipeline.model.urdf.describe_urdf`, any axes and origins).
        end_effector: the link (or joint) whose frame is the end effector, or several: J_G stacks their six
            rows each, in that order.
        locked: joints frozen at a value [rad, m] (``robot.locked_joints``).
        task: ``"position"`` or ``"pose"``: the rows of J_G whose σ_min is the margin.
    """

    kind = "spatial"  #: the model (:class:`~pipeline.model.arm.Arm`)
    attitude_rows = 3  #: the connection gives ω

    def __init__(
        self,
        urdf: str | Path,
        end_effector: str | Sequence[str] = "end_effector",
        *,
        locked: Mapping[str, float] | None = None,
        task: str = "position",
    ):
        if task not in TASKS:
            raise UrdfError(f"{urdf}: the task must be one of {', '.join(TASKS)} (got {task!r})")
        self.task = task
        self.description: ArmDescription = describe_urdf(urdf, model="spatial", locked=locked)
        self.urdf_path = Path(urdf).resolve()
        self.model = build_model(self.description, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        names = end_effector_names(self.model, self.description, end_effector)
        self.end_effectors, self.end_effector = names, names[0]
        self._ee_frames = [self.model.getFrameId(name) for name in names]
        joints = self.description.arm_joints
        self.joint_names = tuple(j.name for j in joints)
        #: (n, 2) lower and upper joint limits [rad, m] (±inf for a continuous joint)
        self.joint_limits = np.array([j.bounds for j in joints])
        self.n = len(joints)
        self._q_slots, self.velocity_columns = joint_slots(self.model, self.joint_names)
        self.body_names = (self.description.base_link,) + tuple(j.child for j in joints)
        #: the body each body hangs from (index into body_names; -1 for the base)
        self.body_parents = (-1,) + tuple(body_of(self.description, self.joint_names, j.parent) for j in joints)
        #: the body that carries each end effector (index into body_names)
        self.end_effector_bodies = tuple(body_of(self.description, self.joint_names, name) for name in names)
        self.tree = SpatialTree.of(self.model, self.joint_names)
        self._ends = SpatialTree.frames(self.model, names)
        self._links = SpatialTree.frames(self.model, self.body_names)
        self._momentum = SpatialMomentum(self.tree, self._ends)
        self.bodies = tuple(self._body(name) for name in self.body_names)
        self.total_mass = self._momentum.mass
        self._restricted: dict[tuple[tuple[int, ...], tuple[float, ...]], LoopModel] = {}
        self._check_inertia()

    def restricted(self, joints: Sequence[int], start: ArrayLike) -> LoopModel:
        """The arm as a loop of ``joints`` (0-based) moves it, the other joints held at ``start``'s values: a tree
        of those joints alone (the held ones merged into their bodies, Pinocchio's ``buildReducedModel``), whose
        connection and curvature take the loop joints' values (N, m). The same numbers as :meth:`connection` and
        :meth:`curvature_matrix` of the whole arm at those configurations, for fewer bodies (tested)."""
        start = np.asarray(start, float)
        held = [j for j in range(self.n) if j not in joints]
        key = (tuple(int(j) for j in joints), tuple(float(start[j]) for j in held))
        if key not in self._restricted:
            q = self.configuration(start)
            ids = [self.model.getJointId(self.joint_names[j]) for j in held]
            model = pin.buildReducedModel(self.model, ids, q) if ids else self.model
            names = [self.joint_names[j] for j in joints]
            tree = SpatialTree.of(model, names)
            self._restricted[key] = LoopModel(SpatialMomentum(tree, SpatialTree.frames(model, self.end_effectors)))
        return self._restricted[key]

    @property
    def end_effector_frames(self) -> Frames:
        """The end effectors' frames: the joint pose each sits in and its placement there."""
        return self._ends

    def _body(self, name: str) -> SpatialBody:
        jid = self.model.frames[self.model.getFrameId(name)].parentJoint
        inertia = self.model.inertias[jid]
        lever = inertia.lever
        com = (float(lever[0]), float(lever[1]), float(lever[2]))
        return SpatialBody(name, float(inertia.mass), com, inertia.inertia.copy())

    def _check_inertia(self) -> None:
        """Refuse an arm whose locked inertia is singular (no mass off the base's axes)."""
        theta = np.clip(np.zeros(self.n), self.joint_limits[:, 0], self.joint_limits[:, 1])
        eigen = np.linalg.eigvalsh(self.locked_inertia(theta))
        if eigen[0] <= 1e-12 * max(eigen[-1], 1e-300):
            raise UrdfError(
                f"{self.urdf_path}: the arm's locked inertia about its CoM is singular (principal moments "
                f"{', '.join(f'{e:.3g}' for e in eigen)} kg·m²): give the base a full inertia tensor"
            )

    # ------------------------------------------------------------------ configurations
    def _flatten(self, theta: ArrayLike) -> tuple[np.ndarray, tuple[int, ...]]:
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 0 or theta.shape[-1] != self.n:
            raise ValueError(f"joint values must have shape (..., {self.n}), got {theta.shape}")
        return theta.reshape(-1, self.n), theta.shape[:-1]

    def configuration(self, theta: ArrayLike, base: ArrayLike | None = None) -> np.ndarray:
        """Pinocchio configurations q (..., nq) of joint values (..., n) and base poses (..., 7) (position
        [m], quaternion x, y, z, w; the origin and identity when None)."""
        flat, lead = self._flatten(theta)
        pose = np.broadcast_to(np.asarray(IDENTITY if base is None else base, float), lead + (7,)).reshape(-1, 7)
        q = np.zeros((flat.shape[0], self.model.nq))
        q[:, :7] = pose
        encode_joints(q, flat, self._q_slots)
        return q.reshape(lead + (self.model.nq,))

    def evaluate(
        self,
        theta: ArrayLike,
        *,
        jacobian: bool = False,
        curvature: bool = False,
        derivative: bool = False,
        joints: Sequence[int] | None = None,
    ) -> SpatialBatch:
        """The zero-momentum quantities of a batch (:class:`~pipeline.model.spatial_momentum.SpatialBatch`),
        flattened to (N, ...); ``joints``: only those columns (0-based, a loop's), in that order."""
        flat, _ = self._flatten(theta)
        chosen = None if joints is None else tuple(joints)
        return self._momentum.evaluate(
            flat, jacobian=jacobian, curvature=curvature, derivative=derivative, joints=chosen
        )

    # ------------------------------------------------------------------ the connection and its curvature
    def connection(self, theta: ArrayLike, joints: Sequence[int] | None = None) -> np.ndarray:
        """𝒜(θ) (..., 3, n) [rad/rad]: the base's angular velocity in base coordinates per joint rate (the columns
        of ``joints`` only, (..., 3, m), where given)."""
        _, lead = self._flatten(theta)
        a = self.evaluate(theta, joints=joints).connection
        return a.reshape(lead + a.shape[1:])

    def connection_derivative(self, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """𝒜 (..., 3, n) and ∂_i 𝒜 (..., n_i, 3, n) [rad/rad²]."""
        _, lead = self._flatten(theta)
        batch = self.evaluate(theta, derivative=True)
        assert batch.derivative is not None
        return batch.connection.reshape(lead + (3, self.n)), batch.derivative.reshape(lead + (self.n, 3, self.n))

    def curvature_matrix(self, theta: ArrayLike, joints: Sequence[int] | None = None) -> np.ndarray:
        """F_ij (..., n, n, 3) [1/rad] (:mod:`~pipeline.model.spatial_momentum`); of the pairs of ``joints`` only,
        (..., m, m, 3), where given."""
        _, lead = self._flatten(theta)
        f = self.evaluate(theta, curvature=True, joints=joints).curvature
        assert f is not None
        return f.reshape(lead + f.shape[1:])

    def curvature(self, theta: ArrayLike) -> np.ndarray:
        """The curvature F_ij (..., n, n, 3): each joint pair's rotation vector per unit area."""
        return self.curvature_matrix(theta)

    def base_velocity_map(self, theta: ArrayLike) -> np.ndarray:
        """G(θ) (..., 6, n): the base origin's velocity [m/rad] then its angular velocity [rad/rad], base
        coordinates."""
        _, lead = self._flatten(theta)
        batch = self.evaluate(theta)
        return np.concatenate([batch.base_linear, batch.connection], 1).reshape(lead + (6, self.n))

    def locked_inertia(self, theta: ArrayLike) -> np.ndarray:
        """I_lock (..., 3, 3) [kg·m²]: the system's inertia about its CoM with the joints locked, in base
        coordinates."""
        _, lead = self._flatten(theta)
        return self.evaluate(theta).locked_inertia.reshape(lead + (3, 3))

    def center_of_mass(self, theta: ArrayLike) -> np.ndarray:
        """The system's CoM (..., 3) [m] in base coordinates."""
        _, lead = self._flatten(theta)
        return self.evaluate(theta).center_of_mass.reshape(lead + (3,))

    # ------------------------------------------------------------------ the generalized Jacobian
    @property
    def jacobian_rows(self) -> int:
        """6k: J_G's rows, six per end effector."""
        return 6 * len(self.end_effectors)

    @property
    def task_rows(self) -> np.ndarray:
        """The rows of J_G the task watches (each end effector's velocity rows, or all six)."""
        per = (0, 1, 2) if self.task == "position" else (0, 1, 2, 3, 4, 5)
        return np.array([6 * e + r for e in range(len(self.end_effectors)) for r in per])

    def generalized_jacobian(self, theta: ArrayLike, attitude: ArrayLike | None = None) -> np.ndarray:
        """J_G (..., 6k, n) at base attitudes (..., 4) (quaternions x, y, z, w; the identity when None):
        each end effector's inertial velocity [m/rad] then angular velocity [rad/rad] per joint rate."""
        _, lead = self._flatten(theta)
        j_g = self.evaluate(theta, jacobian=True).jacobian
        assert j_g is not None
        j_g = j_g.reshape(lead + (self.jacobian_rows, self.n))
        if attitude is None:
            return j_g
        matrices = attitude_matrices(np.broadcast_to(np.asarray(attitude, float), lead + (4,)))
        blocks = j_g.reshape(lead + (2 * len(self.end_effectors), 3, self.n))
        return np.einsum("...ij,...bjn->...bin", matrices, blocks).reshape(j_g.shape)

    def task_jacobian(self, theta: ArrayLike) -> np.ndarray:
        """The task rows of J_G (..., rows, n), base coordinates (their singular values do not depend on the
        attitude)."""
        return self.generalized_jacobian(theta)[..., self.task_rows, :]

    def margin(self, theta: ArrayLike) -> np.ndarray:
        """σ_min (...) of the task rows [m/rad]: zero at a dynamic singularity."""
        return np.linalg.svd(self.task_jacobian(theta), compute_uv=False)[..., -1]

    # ------------------------------------------------------------------ poses and momentum
    def poses(self, theta: ArrayLike, base: ArrayLike) -> Poses:
        """The poses of :class:`~pipeline.model.arm.Poses` at joint values (..., n) and base poses (..., 7)."""
        flat, lead = self._flatten(theta)
        base = np.broadcast_to(np.asarray(base, float), lead + (7,)).reshape(-1, 7)
        rot, pos = self.tree.walk(flat)
        link_rot, link_pos = self._links.place(rot, pos)
        end_rot, end_pos = self._ends.place(rot, pos)
        com = self._momentum.evaluate(flat).center_of_mass
        r0 = Rotation.from_quat(base[:, 3:])
        parents = [0 if p < 0 else p for p in self.body_parents]
        carriers = list(self.end_effector_bodies)
        frames_rot = np.concatenate([link_rot[:, parents], link_rot[:, carriers]], 1)
        frames_pos = np.concatenate([link_pos[:, parents], link_pos[:, carriers]], 1)
        child_rot = np.concatenate([link_rot, end_rot], 1)
        child_pos = np.concatenate([link_pos, end_pos], 1)
        rel_rot = np.swapaxes(frames_rot, -1, -2) @ child_rot
        rel_pos = np.einsum("nfji,nfj->nfi", frames_rot, child_pos - frames_pos)
        rel_rot[:, 0], rel_pos[:, 0] = r0.as_matrix() @ link_rot[:, 0], base[:, :3] + r0.apply(link_pos[:, 0])
        count = len(flat)
        quats = Rotation.from_matrix(rel_rot.reshape(-1, 3, 3)).as_quat().reshape(count, -1, 4)

        def world(points: np.ndarray) -> np.ndarray:
            return base[:, None, :3] + np.einsum("nij,nfj->nfi", r0.as_matrix(), points)

        k, frames = len(self.end_effectors), len(self.body_names) + len(self.end_effectors)
        return Poses(
            base[:, :3].reshape(lead + (3,)),
            base[:, 3:].reshape(lead + (4,)),
            world(end_pos).reshape(lead + (k, 3)),
            world(com[:, None])[:, 0].reshape(lead + (3,)),
            np.concatenate([rel_pos, quats], -1).reshape(lead + (frames, 7)),
        )

    def base_for_center_of_mass(self, theta: ArrayLike, attitude: ArrayLike, center_of_mass: ArrayLike) -> np.ndarray:
        """Base poses (..., 7) of attitudes (..., 4) that put the system CoM at ``center_of_mass`` (..., 3) [m]:
        :math:`p_0 = c^* - R_0\\,c(\\theta)`."""
        flat, lead = self._flatten(theta)
        attitude = np.broadcast_to(np.asarray(attitude, float), lead + (4,)).reshape(-1, 4)
        target = np.broadcast_to(np.asarray(center_of_mass, float), lead + (3,)).reshape(-1, 3)
        local = self._momentum.evaluate(flat).center_of_mass
        p0 = target - Rotation.from_quat(attitude).apply(local)
        return np.concatenate([p0, attitude], 1).reshape(lead + (7,))

    def base_twist(self, base: ArrayLike, base_rate: ArrayLike) -> np.ndarray:
        """The base's velocity (..., 6) in space: ``base_rate`` is already (v [m/s], ω [rad/s]), inertial."""
        return np.array(base_rate, float)

    def momentum(self, theta: ArrayLike, base: ArrayLike, base_rate: ArrayLike, theta_rate: ArrayLike) -> np.ndarray:
        """Linear momentum [kg·m/s] and angular momentum about the CoM [kg·m²/s], (..., 6), inertial frame, by
        Pinocchio's ``computeCentroidalMomentum`` from the state alone: base poses (..., 7), the base
        origin's velocity and angular velocity (..., 6) in the inertial frame, joint rates (..., n)."""
        flat, lead = self._flatten(theta)
        base = np.broadcast_to(np.asarray(base, float), lead + (7,)).reshape(-1, 7)
        rate = np.array(np.broadcast_to(np.asarray(base_rate, float), lead + (6,)).reshape(-1, 6))
        rates = np.asarray(theta_rate, float).reshape(-1, self.n)
        q = self.configuration(flat, base).reshape(-1, self.model.nq)
        turn = Rotation.from_quat(base[:, 3:]).inv()
        v = np.zeros((len(q), self.model.nv))
        v[:, :3], v[:, 3:6], v[:, self.velocity_columns] = turn.apply(rate[:, :3]), turn.apply(rate[:, 3:]), rates
        out = np.empty((len(q), 6))
        for k in range(len(q)):
            h = pin.computeCentroidalMomentum(self.model, self.data, q[k], v[k])
            out[k, :3], out[k, 3:] = h.linear, h.angular
        return out.reshape(lead + (6,))

    def within_limits(self, theta: ArrayLike) -> bool:
        """Whether every joint value of configurations (..., n) lies inside its URDF limits."""
        return bool(self.paths_within_limits(np.asarray(theta, float)[None]).all())

    def paths_within_limits(self, theta: ArrayLike) -> np.ndarray:
        """(M,) whether every sample of each of M paths (M, ..., n) lies inside the joint limits."""
        return paths_within(self.joint_limits, theta)
