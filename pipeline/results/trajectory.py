"""A sampled motion of the whole system: joints, base, end effectors, CoM, body poses and momentum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Trajectory:
    """Samples of a motion, in the inertial frame. Units: s, rad, m, kg·m/s, kg·m²/s."""

    t: np.ndarray  #: (T,)
    theta: np.ndarray  #: (T, n) joint angles
    theta_rate: np.ndarray  #: (T, n)
    base: np.ndarray  #: (T, 3) x0, y0, θ0
    base_rate: np.ndarray  #: (T, 3) d/dt of the integrated base pose
    end_effector: np.ndarray  #: (T, 2) the first end effector
    center_of_mass: np.ndarray  #: (T, 2)
    link_poses: np.ndarray  #: (T, L, 3) x, y, yaw of each body frame
    momentum: np.ndarray  #: (T, 3) px, py, Lz from Pinocchio's computeCentroidalMomentum
    angular_momentum: float = 0.0  #: L0, the Lz the motion must keep [kg·m²/s] (px and py must stay 0)
    end_effectors: np.ndarray | None = None  #: (T, k, 2) every end effector in order (None: the first alone)

    @property
    def every_end_effector(self) -> np.ndarray:
        """(T, k, 2) every end effector's path [m], in order (k = 1 for an arm with one)."""
        return self.end_effector[:, None] if self.end_effectors is None else self.end_effectors

    def end_effector_path(self, index: int) -> np.ndarray:
        """(T, 2) the path of end effector ``index`` [m]."""
        return self.every_end_effector[:, index]

    @property
    def max_momentum(self) -> float:
        """Largest |px|, |py| or |Lz − L0| over the samples: how far the motion is from the momentum it keeps."""
        if not self.angular_momentum:
            return float(np.max(np.abs(self.momentum)))
        return float(np.max(np.abs(self.momentum - np.array([0.0, 0.0, self.angular_momentum]))))

    @property
    def max_com_drift(self) -> float:
        """Largest distance of the system CoM from where it started, m."""
        return float(np.max(np.linalg.norm(self.center_of_mass - self.center_of_mass[0], axis=1)))
