r"""The arm as a spatial tree: joint placements, axes, bodies and frames, read off Pinocchio's model, and
the batched walk of a batch of configurations.

Joint poses. Pose 0 is the base frame; pose k + 1 is the frame of the model's joint k + 2 (Pinocchio's
joint 1 is the free-flyer root), whose parent pose ``parents[k]`` comes before it. A joint's frame is
its parent's frame, then its constant placement :math:`(R_k, t_k)`, then its motion: a revolute joint
turns by θ about its unit axis :math:`a_k`, :math:`\exp(\theta\,[a_k]_\times)` (scipy's rotation vectors);
a prismatic one slides by θ along it. With the base at the origin (identity attitude) every pose is in
base coordinates:

.. math:: R_{k+1} = R_{\mathrm{parent}}\,R_k\,\exp(\theta [a_k]_\times), \qquad
          p_{k+1} = p_{\mathrm{parent}} + R_{\mathrm{parent}}\,t_k\;(+\,R_{\mathrm{parent}} R_k\,a_k\,\theta).

Each pose carries one body (Pinocchio's inertia of that joint: the links it moves with fixed links
merged in): mass [kg], CoM in the pose's frame [m], inertia about the CoM in the pose's frame [kg·m²].
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Frames:
    """Frames fixed in joint poses (end effectors, link frames): the pose each sits in and its placement."""

    poses: np.ndarray  #: (F,) int, pose index
    rotations: np.ndarray  #: (F, 3, 3)
    translations: np.ndarray  #: (F, 3) m

    def place_rows(self, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """The frames' origins (F, 3, N) of a component-major walk's poses (P, 3, 3, N), (P, 3, N)."""
        return positions[self.poses] + np.einsum("fikn,fk->fin", rotations[self.poses], self.translations)

    def place(self, rotations: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The frames' rotations (N, F, 3, 3) and origins (N, F, 3) of a walk's poses (N, P, 3, 3), (N, P, 3)."""
        r = rotations[:, self.poses]
        return r @ self.rotations, positions[:, self.poses] + np.einsum("nfij,fj->nfi", r, self.translations)


@dataclass(frozen=True)
class SpatialTree:
    """The arm as rigid transforms, read off Pinocchio's model (module doc)."""

    parents: np.ndarray  #: (J,) int: the parent pose of pose k + 1
    rotations: np.ndarray  #: (J, 3, 3) joint placements' rotations
    translations: np.ndarray  #: (J, 3) m, joint placements' offsets
    axes: np.ndarray  #: (J, 3) unit joint axes in their own frames
    prismatic: np.ndarray  #: (J,) bool
    columns: np.ndarray  #: (J,) int: the θ column of pose k + 1's joint
    masses: np.ndarray  #: (P,) kg, the body of each pose
    levers: np.ndarray  #: (P, 3) m, its CoM in the pose's frame
    inertias: np.ndarray  #: (P, 3, 3) kg·m², about its CoM, in the pose's frame
    n: int  #: joint columns

    @classmethod
    def of(cls, model: pin.Model, joint_names: Sequence[str]) -> SpatialTree:
        """The tree of a free-flyer model whose arm joints are ``joint_names`` (θ's order)."""
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        ids = range(2, model.njoints)
        motion = [np.asarray(data.joints[j].S).reshape(6) for j in ids]  # (linear, angular) subspace, joint frame
        prismatic = np.array([np.linalg.norm(s[3:]) == 0 for s in motion], dtype=bool)
        axes = np.array([s[:3] if p else s[3:] for s, p in zip(motion, prismatic)]).reshape(-1, 3)
        poses = range(1, model.njoints)
        return cls(
            parents=np.array([model.parents[j] - 1 for j in ids], dtype=int),
            rotations=np.array([model.jointPlacements[j].rotation for j in ids]).reshape(-1, 3, 3),
            translations=np.array([model.jointPlacements[j].translation for j in ids]).reshape(-1, 3),
            axes=axes,
            prismatic=prismatic,
            columns=np.array([list(joint_names).index(model.names[j]) for j in ids], dtype=int),
            masses=np.array([model.inertias[j].mass for j in poses]),
            levers=np.array([model.inertias[j].lever for j in poses]),
            inertias=np.array([model.inertias[j].inertia for j in poses]),
            n=len(joint_names),
        )

    @staticmethod
    def frames(model: pin.Model, names: Sequence[str]) -> Frames:
        """The placements of Pinocchio frames ``names`` in their joint poses."""
        frames = [model.frames[model.getFrameId(name)] for name in names]
        return Frames(
            np.array([f.parentJoint - 1 for f in frames], dtype=int),
            np.array([f.placement.rotation for f in frames]).reshape(-1, 3, 3),
            np.array([f.placement.translation for f in frames]).reshape(-1, 3),
        )

    @functools.cached_property
    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Each body's principal moments (P, 3) [kg·m²] and axes (P, 3, 3) (columns, in its pose's frame):
        I_b = Σ_k λ_k a_k a_kᵀ."""
        moments, axes = np.linalg.eigh(self.inertias)
        return moments, axes

    @property
    def poses(self) -> int:
        return len(self.parents) + 1

    @property
    def column_poses(self) -> np.ndarray:
        """(n,) the pose of each θ column's joint."""
        out = np.empty(self.n, dtype=int)
        out[self.columns] = np.arange(1, self.poses)
        return out

    @property
    def column_prismatic(self) -> np.ndarray:
        """(n,) whether each θ column's joint slides."""
        out = np.empty(self.n, dtype=bool)
        out[self.columns] = self.prismatic
        return out

    def moves(self) -> np.ndarray:
        """(n, P) 1.0 where the joint of θ column c moves pose p (its own pose and those below it)."""
        out = np.zeros((self.n, self.poses))
        for c, pose in enumerate(self.column_poses):
            for p in range(self.poses):
                at = p
                while at > 0 and at != pose:
                    at = self.parents[at - 1]
                out[c, p] = float(at == pose)
        return out

    def above(self) -> np.ndarray:
        """(n, n) 1.0 where the joint of column i lies strictly above that of column c (moves it)."""
        moves, poses = self.moves(), self.column_poses
        out = moves[:, poses].copy()
        np.fill_diagonal(out, 0.0)
        return out

    def walk_rows(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`walk` component-major: rotations (P, 3, 3, N) and origins (P, 3, N), the configurations last
        (each product a long vector operation; every joint's turn from one call of scipy's rotation vectors)."""
        count, joints = theta.shape[0], self.poses - 1
        rot = np.empty((self.poses, 3, 3, count))
        pos = np.empty((self.poses, 3, count))
        rot[0], pos[0] = np.eye(3)[:, :, None], 0.0
        vectors = theta[:, self.columns][:, :, None] * self.axes[None]  # (N, J, 3)
        turns = Rotation.from_rotvec(vectors.reshape(-1, 3)).as_matrix().reshape(count, joints, 3, 3)
        turns = np.ascontiguousarray(turns.transpose(1, 2, 3, 0))  # (J, 3, 3, N)
        for k in range(joints):
            parent, angle = self.parents[k], theta[:, self.columns[k]]
            if parent == 0:  # on the base: the placement itself
                placed = np.broadcast_to(self.rotations[k][:, :, None], (3, 3, count))
                pos[k + 1] = self.translations[k][:, None]
            else:
                placed = np.ascontiguousarray((rot[parent].transpose(0, 2, 1) @ self.rotations[k]).transpose(0, 2, 1))
                pos[k + 1] = pos[parent] + np.einsum("ikn,k->in", rot[parent], self.translations[k])
            if self.prismatic[k]:
                rot[k + 1] = placed
                pos[k + 1] += np.einsum("ikn,k->in", placed, self.axes[k]) * angle
            elif parent == 0:
                rot[k + 1] = np.einsum("ik,kjn->ijn", self.rotations[k], turns[k])
            else:
                rot[k + 1] = np.einsum("ikn,kjn->ijn", placed, turns[k])
        return rot, pos

    def walk(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every pose's rotation (N, P, 3, 3) and origin (N, P, 3) [m] at joint values θ (N, n) [rad, m],
        the base at the origin with the identity attitude."""
        count = theta.shape[0]
        rot = np.empty((count, self.poses, 3, 3))
        pos = np.empty((count, self.poses, 3))
        rot[:, 0], pos[:, 0] = np.eye(3), 0.0
        for k in range(self.poses - 1):
            parent, angle = self.parents[k], theta[:, self.columns[k]]
            placed = rot[:, parent] @ self.rotations[k]
            pos[:, k + 1] = pos[:, parent] + rot[:, parent] @ self.translations[k]
            if self.prismatic[k]:
                rot[:, k + 1] = placed
                pos[:, k + 1] += (placed @ self.axes[k]) * angle[:, None]
            else:
                rot[:, k + 1] = placed @ Rotation.from_rotvec(angle[:, None] * self.axes[k]).as_matrix()
        return rot, pos
