"""A sampled motion of the whole system, and the smooth timing law that drives loops.

Both stages that move the arm (cycle simulation and workspace tracking) return their motion
as a :class:`Trajectory`: every sample carries the joint angles, the base pose, their rates,
the end effector, the system CoM, the body-frame poses (for drawing) and the total momentum
recomputed by Pinocchio from the state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arm import FreeFloatingArm
from .loop import TWO_PI


def timing_law(tau):
    """Loop parameter s(τ) = τ − sin(2πτ)/(2π) and ds/dτ = 1 − cos(2πτ), τ in cycles.

    s advances by exactly 1 per cycle and its rate vanishes at whole cycles, so the joints
    start and stop each cycle at rest and the motion is C^∞ across cycles.
    """
    tau = np.asarray(tau, float)
    return tau - np.sin(TWO_PI * tau) / TWO_PI, 1.0 - np.cos(TWO_PI * tau)


@dataclass
class Trajectory:
    """Samples of a motion, in the inertial frame. Units: s, rad, m, kg·m/s, kg·m²/s."""

    t: np.ndarray  #: (T,)
    theta: np.ndarray  #: (T, n) joint angles
    theta_rate: np.ndarray  #: (T, n)
    base: np.ndarray  #: (T, 3) x0, y0, θ0
    base_rate: np.ndarray  #: (T, 3)
    end_effector: np.ndarray  #: (T, 2)
    center_of_mass: np.ndarray  #: (T, 2)
    link_poses: np.ndarray  #: (T, L, 3) x, y, yaw of each body frame
    momentum: np.ndarray  #: (T, 3) px, py, Lz from Pinocchio's computeCentroidalMomentum

    @property
    def max_momentum(self) -> float:
        """Largest |px|, |py| or |Lz| over the samples."""
        return float(np.max(np.abs(self.momentum)))


def sample_trajectory(arm: FreeFloatingArm, t, theta, theta_rate, base) -> Trajectory:
    """Fill in the kinematics, the base rates and the momentum of sampled states."""
    theta = np.asarray(theta, float)
    theta_rate = np.asarray(theta_rate, float)
    base = np.asarray(base, float)
    g = arm.base_velocity_map(theta, base[:, 2])
    base_rate = np.einsum("kij,kj->ki", g, theta_rate)
    kin = arm.kinematics(theta, base)
    momentum = arm.momentum(theta, base, base_rate, theta_rate)
    return Trajectory(
        np.asarray(t, float), theta, theta_rate, base, base_rate,
        kin.end_effector, kin.center_of_mass, kin.link_poses, momentum,
    )
