"""A sampled motion of the whole system: joints, the base's pose and attitude, end effectors, CoM, frames, momentum.

Positions are 3-vectors [m] and attitudes unit quaternions (x, y, z, w), whatever the model
(:class:`~pipeline.model.arm.Poses`): a planar arm's lie in the plane z = 0 and turn about z, and its
base angle θ0 is kept as it was integrated (:attr:`Trajectory.base_angle`, unwrapped: a quaternion
holds an angle only modulo 2π).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class Trajectory:
    """Samples of a motion, in the inertial frame. Units: s, rad, m, kg·m/s, kg·m²/s."""

    t: np.ndarray  #: (T,)
    theta: np.ndarray  #: (T, n) joint angles
    theta_rate: np.ndarray  #: (T, n)
    base_position: np.ndarray  #: (T, 3) the base frame's origin
    base_attitude: np.ndarray  #: (T, 4) the base frame's attitude, quaternion (x, y, z, w)
    base_velocity: np.ndarray  #: (T, 6) d/dt of the integrated base pose: linear, then angular [rad/s]
    end_effectors: np.ndarray  #: (T, k, 3) every end effector, in order
    center_of_mass: np.ndarray  #: (T, 3)
    frames: np.ndarray  #: (T, B + k, 7) each frame in its parent's (:class:`~pipeline.model.arm.Poses`)
    momentum: np.ndarray  #: (T, 6) linear, then angular about the CoM, from Pinocchio
    kept_momentum: np.ndarray  #: (6,) the momentum the motion must keep (zero, or L0 about the CoM)
    base_angle: np.ndarray | None = None  #: (T,) θ0 of a planar arm [rad], as integrated (None: spatial)

    @property
    def base(self) -> np.ndarray:
        """(T, 3) x0, y0, θ0 of a planar arm's base."""
        assert self.base_angle is not None, "a spatial arm's base has no single angle"
        return np.column_stack([self.base_position[:, :2], self.base_angle])

    @property
    def end_pose(self) -> np.ndarray:
        """The base's pose at the last sample: (x0, y0, θ0) of a planar arm (3,), position and quaternion x, y, z, w
        of a spatial one (7,)."""
        if self.base_angle is not None:
            return self.base[-1]
        return np.concatenate([self.base_position[-1], self.base_attitude[-1]])

    @property
    def end_effector(self) -> np.ndarray:
        """(T, 3) the first end effector's path [m]."""
        return self.end_effectors[:, 0]

    def end_effector_path(self, index: int) -> np.ndarray:
        """(T, 3) the path of end effector ``index`` [m]."""
        return self.end_effectors[:, index]

    @property
    def max_momentum(self) -> float:
        """Largest |component| of the momentum less what the motion must keep: how far it is from it."""
        return float(np.max(np.abs(self.momentum - self.kept_momentum)))

    @property
    def max_com_drift(self) -> float:
        """Largest distance of the system CoM from where it started, m."""
        return float(np.max(np.linalg.norm(self.center_of_mass - self.center_of_mass[0], axis=1)))

    def tail(self) -> Trajectory:
        """The samples after the first (the cycles after a first one, joined end to end)."""
        fields: dict[str, Any] = {}
        for name in SAMPLED:
            value = getattr(self, name)
            fields[name] = None if value is None else value[1:]
        return Trajectory(**fields, kept_momentum=self.kept_momentum)

    @staticmethod
    def joined(parts: list[Trajectory], period: float) -> Trajectory:
        """Motions of one cycle each, end to end on one clock (each one's first sample the previous one's last)."""
        pieces = [parts[0]] + [p.tail() for p in parts[1:]]
        fields: dict[str, Any] = {
            name: None if getattr(pieces[0], name) is None else np.concatenate([getattr(p, name) for p in pieces])
            for name in SAMPLED
            if name != "t"
        }
        t = np.concatenate([p.t + k * period for k, p in enumerate(pieces)])
        return Trajectory(t=t, **fields, kept_momentum=parts[0].kept_momentum)


#: the sampled fields of a :class:`Trajectory`: one row per sample
SAMPLED = (
    "t",
    "theta",
    "theta_rate",
    "base_position",
    "base_attitude",
    "base_velocity",
    "end_effectors",
    "center_of_mass",
    "frames",
    "momentum",
    "base_angle",
)
