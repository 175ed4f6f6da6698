r"""The arm as a planar tree: joint poses, placements, bodies and end effectors, read off the model.

One description of the arm's geometry and inertia in the plane, shared by the closed-form
centroidal rows (:mod:`pipeline.model.centroidal`), their straight-line code
(:mod:`pipeline.model.straight_line`), the batched positions
(:meth:`pipeline.model.planar.PlanarArm.kinematics`) and the MJCF (:mod:`pipeline.model.mjcf`).

Joint poses. Pose 0 is the root (the base frame); pose k + 1 is the frame of ``chain[k]``, the
arm joint whose parent pose ``chain[k][0]`` comes before it. Planar poses (x, y, yaw) compose as
:math:`(p, a) \circ (p', a') = (p + R(a)\,p', a + a')`; a revolute joint about ±z adds
:math:`\pm\theta_k` to its placement's yaw. A tree (several arms on the base, a branch mid-arm)
is the same list with parents that are not the previous pose: :meth:`PlanarTree.walk_rows` is the one
walk every batched quantity starts from (:meth:`PlanarTree.walk`: the same poses, configuration-major).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a planar placement (x [m], y [m], yaw [rad]) in its pose's frame
Placement = tuple[float, float, float]


@dataclass(frozen=True)
class PlanarTree:
    """The arm as planar transforms, read off Pinocchio's model.

    Joint poses: index 0 is the root (the base frame), index k + 1 the arm joint of ``chain[k]``.
    """

    chain: tuple[tuple[int, Placement, int, float], ...]  #: (parent pose, placement, column, ±1)
    bodies: tuple[tuple[int, float, float, float, float], ...]  #: (pose, mass, CoM x, CoM y, izz)
    end_effectors: tuple[tuple[int, Placement], ...]  #: (pose, placement in it), one per end effector
    n: int  #: joint columns

    def moves(self) -> np.ndarray:
        """s (n, poses): ±1 where the joint in column k moves the joint pose (itself and its subtree)."""
        s = np.zeros((self.n, len(self.chain) + 1))
        for k, (_, _, column, sign) in enumerate(self.chain):
            pose = k + 1
            for j in range(1, len(self.chain) + 1):
                at = j
                while at != 0 and at != pose:
                    at = self.chain[at - 1][0]
                if at == pose:
                    s[column, j] = sign
        return s

    def walk(self, theta: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Every joint pose of joint angles θ (N, n) [rad] on base poses (N, 3) (the origin when None):
        x, y [m], yaw [rad] and its cosine and sine, each (N, poses) (views of :meth:`walk_rows`)."""
        return tuple(v.T for v in self.walk_rows(theta, base))

    def walk_rows(self, theta: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """:meth:`walk` pose-major: x, y, yaw, cos, sin, each (poses, N), a pose's row contiguous."""
        count, poses = theta.shape[0], len(self.chain) + 1
        x, y, a = np.zeros((poses, count)), np.zeros((poses, count)), np.zeros((poses, count))
        c, s = np.ones((poses, count)), np.zeros((poses, count))
        if base is not None:
            x[0], y[0], a[0] = base[:, 0], base[:, 1], base[:, 2]
            c[0], s[0] = np.cos(a[0]), np.sin(a[0])
        angles = theta.T
        for k, (parent, (px, py, pa), column, sign) in enumerate(self.chain):
            x[k + 1] = x[parent] + c[parent] * px - s[parent] * py
            y[k + 1] = y[parent] + s[parent] * px + c[parent] * py
            a[k + 1] = a[parent] + pa + sign * angles[column]
            np.cos(a[k + 1], out=c[k + 1])
            np.sin(a[k + 1], out=s[k + 1])
        return x, y, a, c, s


def placed(
    poses: tuple[np.ndarray, ...], pose: int | np.ndarray, offset_x: np.ndarray | float, offset_y: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """World x, y [m] of points at (offset_x, offset_y) in joint poses ``pose`` of :meth:`PlanarTree.walk`'s
    ``poses``: :math:`p + R(a)\\,o`."""
    x, y, _, c, s = poses
    cp, sp = c[:, pose], s[:, pose]
    return x[:, pose] + cp * offset_x - sp * offset_y, y[:, pose] + sp * offset_x + cp * offset_y
