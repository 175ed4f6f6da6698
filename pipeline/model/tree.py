"""The arm as a planar tree: joint poses, placements, bodies and the end effector, read off the model.

One description of the arm's geometry and inertia in the plane, shared by the closed-form
centroidal rows (:mod:`pipeline.model.centroidal`), their straight-line code
(:mod:`pipeline.model.straight_line`) and the MJCF (:mod:`pipeline.model.mjcf`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlanarTree:
    """The arm as planar transforms, read off Pinocchio's model.

    Joint poses: index 0 is the root (the base frame), index k + 1 the arm joint of ``chain[k]``.
    """

    chain: tuple[tuple[int, tuple[float, float, float], int, int], ...]  #: (parent pose, placement, column, ±1)
    bodies: tuple[tuple[int, float, float, float, float], ...]  #: (pose, mass, CoM x, CoM y, izz)
    end_effector: tuple[int, tuple[float, float, float]]  #: (pose, placement in it)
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
