r"""What the stages ask of a free-floating arm: the :class:`Arm` protocol, and the poses it gives.

A free-floating arm is a base (a spacecraft) carrying a tree of n joints θ [rad], with no external
force and a given momentum. Two models implement :class:`Arm`:

- the planar model (:class:`~pipeline.model.planar.PlanarArm`): every joint about ±z, the base's
  attitude one angle θ0 [rad]; the connection is the row g(θ) of Eq. (3), ``connection`` (..., n),
  dθ0 = g·dθ; the curvature the 2-form F_ij (..., n, n) of Eq. (6); J_G two rows (x, y) per end
  effector;
- the spatial model (a free-flyer base, attitude in SO(3)): the connection 𝒜(θ) (..., 3, n) with
  ω_base = 𝒜θ̇ in base coordinates, the curvature (..., n, n, 3), J_G six rows per end effector.

``kind`` names which, and ``attitude_rows`` the rows of the base's angular velocity the connection
gives (1 planar, 3 spatial). Everything is batched: joint angles (..., n) in, the same leading shape
out.

Whatever the model, :meth:`Arm.poses` gives the rigid poses of a batch in 3-D (positions [m] as
3-vectors, attitudes as unit quaternions (x, y, z, w)): what trajectories and records hold, so that
one recorder draws any arm (:class:`Poses`). A planar arm's poses lie in the plane z = 0 and turn about
z.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from .urdf import ArmDescription


@dataclass(frozen=True)
class Poses:
    """Poses of a batch of configurations in the inertial frame (positions [m], unit quaternions x, y, z, w).

    ``frames`` holds the frame tree of the arm as it is drawn: each body frame in its parent body's frame
    (the base in the inertial frame), then each end effector in the frame of the body that carries it
    (:attr:`Arm.body_parents`, :attr:`Arm.end_effector_bodies`)."""

    base_position: np.ndarray  #: (..., 3) the base frame's origin
    base_attitude: np.ndarray  #: (..., 4) the base frame's attitude
    end_effectors: np.ndarray  #: (..., k, 3) every end effector, in order
    center_of_mass: np.ndarray  #: (..., 3) the whole system's
    frames: np.ndarray  #: (..., B + k, 7) position and quaternion of each frame in its parent's


class Arm(Protocol):
    """A free-floating arm as the stages, records and specs use it (see the module doc for the shapes)."""

    kind: str  #: the model: "planar" or "spatial"
    description: ArmDescription  #: what the URDF declares
    urdf_path: Path
    n: int  #: joints
    joint_names: tuple[str, ...]  #: in θ's order (depth-first from the base)
    joint_limits: np.ndarray  #: (n, 2) lower and upper, rad (±inf for a continuous joint)
    end_effectors: tuple[str, ...]  #: frame names, in the order of J_G's rows
    body_names: tuple[str, ...]  #: the base, then the body each joint moves
    body_parents: tuple[int, ...]  #: the body each body hangs from (-1 for the base)
    end_effector_bodies: tuple[int, ...]  #: the body that carries each end effector
    total_mass: float  #: kg

    @property
    def jacobian_rows(self) -> int:
        """Rows of J_G: 2 (planar) or 6 (spatial) per end effector."""
        ...

    @property
    def attitude_rows(self) -> int:
        """Rows of the base's angular velocity the connection gives: 1 (planar θ̇0) or 3 (spatial ω)."""
        ...

    def connection(self, theta: ArrayLike) -> np.ndarray:
        """The base's angular velocity per joint rate: g (..., n) planar, 𝒜 (..., 3, n) spatial [rad/rad]."""
        ...

    def curvature_matrix(self, theta: ArrayLike) -> np.ndarray:
        """The curvature: F_ij (..., n, n) planar, (..., n, n, 3) spatial [1/rad]."""
        ...

    def generalized_jacobian(self, theta: ArrayLike, attitude: ArrayLike = 0.0) -> np.ndarray:
        """J_G (..., rows, n) [m/rad, rad/rad] at a base attitude (θ0 [rad] planar, a quaternion spatial)."""
        ...

    def locked_inertia(self, theta: ArrayLike) -> np.ndarray:
        """The system's inertia about its CoM with the joints locked: (...) [kg·m²] planar, (..., 3, 3) spatial."""
        ...

    def poses(self, theta: ArrayLike, base: ArrayLike) -> Poses:
        """The poses of joint angles (..., n) at base poses (..., 3) planar (x0, y0, θ0) or (..., 7) spatial
        (position, quaternion x, y, z, w)."""
        ...

    def base_twist(self, base: ArrayLike, base_rate: ArrayLike) -> np.ndarray:
        """The base's velocity (..., 6) in the inertial frame, linear [m/s] then angular [rad/s], from base
        poses and their rates in the model's terms ((ẋ0, ẏ0, θ̇0) planar; (v, ω) spatial)."""
        ...

    def momentum(self, theta: ArrayLike, base: ArrayLike, base_rate: ArrayLike, theta_rate: ArrayLike) -> np.ndarray:
        """Linear momentum [kg·m/s] and angular momentum about the CoM [kg·m²/s], (..., 6), by Pinocchio from
        the state alone (the base's rate in the inertial frame: (ẋ0, ẏ0, θ̇0) planar, (v, ω) spatial)."""
        ...

    def paths_within_limits(self, theta: ArrayLike) -> np.ndarray:
        """(M,) whether every sample of each of M paths (M, ..., n) lies inside the joint limits."""
        ...


def paths_within(limits: np.ndarray, theta: ArrayLike) -> np.ndarray:
    """(M,) whether every sample of each of M paths (M, ..., n) lies inside joint limits (n, 2)."""
    theta = np.asarray(theta, float)
    inside = (theta >= limits[:, 0]) & (theta <= limits[:, 1])
    return np.asarray(inside.reshape(len(theta), -1).all(axis=1))
