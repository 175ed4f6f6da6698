r"""Cycle simulation of a spatial arm: drive the joints around a loop and carry the base's attitude.

The joints follow the loop with the timing law (:class:`~pipeline.motion.drive.LoopDrive`), one cycle per
``period``; the base's attitude obeys :math:`\dot R = R\,[\mathcal A(\theta)\dot\theta]_\times`, integrated
by the fourth-order Magnus method of :mod:`pipeline.loops.rotation` in time on a fine grid
(:data:`~pipeline.loops.rotation.ROTATION_NODES` steps a cycle at least), with a partial Magnus step from
the grid to any time between (:class:`AttitudeDrive`). Zero linear momentum keeps the system's CoM where
it started: the base's origin is :math:`c^* - R\,c(\theta)`.

Per cycle the result gives the base's rotation vector :math:`\log(R(kT)^T R((k+1)T))` (in base coordinates
at the cycle's start: the loop's R_net every cycle), its angle and the tool's 3-D closure error. The base's
rates that enter the momentum check are derivatives of the integrated attitude and position
(:func:`~pipeline.motion.trajectory.differentiate`), not 𝒜θ̇: the check is independent of the equation
integrated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from ..loops.rotation import ROTATION_NODES, prefix_products, rotation_angle
from ..model.spatial import SpatialArm
from ..motion.drive import LoopDrive
from ..motion.trajectory import DIFFERENTIATION_STEP, differentiate, sample_trajectory
from ..results.simulation import SpatialCycleResult
from ..settings import Conditions, SimulationSettings

_GAUSS = np.array([0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6])
_BRACKET = math.sqrt(3) / 12


def base_pose(base: Sequence[float]) -> np.ndarray:
    """A base pose (7,) (position [m], quaternion x, y, z, w) of ``start.base``: (x0, y0, θ0) in the plane, or
    a position [m] and a rotation vector [rad] (six values)."""
    values = np.asarray(base, float)
    if len(values) == 3:
        position, rotvec = np.array([values[0], values[1], 0.0]), np.array([0.0, 0.0, values[2]])
    else:
        position, rotvec = values[:3], values[3:6]
    return np.concatenate([position, Rotation.from_rotvec(rotvec).as_quat()])


class AttitudeDrive:
    """The base's attitude R(t) along a driven loop: Magnus steps on a grid of ``steps`` equal intervals of
    [0, t_end], and a partial step from the grid to any time between (module doc)."""

    def __init__(self, arm: SpatialArm, drive: LoopDrive, *, start: np.ndarray, t_end: float, steps: int):
        self.arm, self.drive, self.dt, self.steps = arm, drive, t_end / steps, steps
        self.evaluations = 0
        omega = self._exponents(np.arange(steps) * self.dt, np.full(steps, self.dt))
        self.grid = np.asarray(start, float) @ prefix_products(Rotation.from_rotvec(omega))

    def _exponents(self, t0: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Ω (M, 3) of the Magnus steps [t0, t0 + h] (M,) [s]."""
        t = t0[:, None] + h[:, None] * _GAUSS[None, :]
        theta, rate = self.drive(t)
        xi = np.einsum("...ij,...j->...i", self.arm.connection(theta), rate)  # (M, 2, 3) rad/s
        self.evaluations += t.size
        h = h[:, None]
        return 0.5 * h * (xi[:, 0] + xi[:, 1]) + _BRACKET * h * h * np.cross(xi[:, 0], xi[:, 1])

    def __call__(self, times: np.ndarray) -> np.ndarray:
        """R(t) (..., 3, 3) at times (...) [s] in [0, t_end]."""
        t = np.asarray(times, float)
        flat = t.reshape(-1)
        k = np.clip(np.floor(flat / self.dt).astype(int), 0, self.steps - 1)
        partial = Rotation.from_rotvec(self._exponents(k * self.dt, flat - k * self.dt)).as_matrix()
        return (self.grid[k] @ partial).reshape(t.shape + (3, 3))


def simulate_spatial_cycles(
    arm: SpatialArm,
    loop: object,
    settings: SimulationSettings = SimulationSettings(),
    *,
    conditions: Conditions = Conditions(),
    name: str = "loop",
) -> SpatialCycleResult:
    """Drive the joints around ``loop`` for ``settings.cycles`` cycles of ``settings.period`` from the base pose
    of ``conditions`` (module doc; zero momentum)."""
    period, cycles, per = settings.period, settings.cycles, settings.samples_per_cycle
    drive = LoopDrive(loop, period)  # type: ignore[arg-type]
    t_end = cycles * period
    t = np.linspace(0.0, t_end, cycles * per + 1)
    theta, rate = drive(t)
    start = base_pose(conditions.base)
    r0 = Rotation.from_quat(start[3:]).as_matrix()
    com = start[:3] + r0 @ arm.center_of_mass(np.asarray(loop.start, float))  # type: ignore[attr-defined]
    steps = cycles * per * max(1, math.ceil(ROTATION_NODES / per))
    attitude = AttitudeDrive(arm, drive, start=r0, t_end=t_end, steps=steps)

    def pose(times: np.ndarray) -> np.ndarray:  # (12, T): the base origin, then R's entries
        rot = attitude(times)
        origin = com - np.einsum("tij,tj->ti", rot, arm.center_of_mass(drive(times)[0]))
        return np.concatenate([origin, rot.reshape(-1, 9)], 1).T

    now = pose(t).T
    rot = now[:, 3:].reshape(-1, 3, 3)
    rates = differentiate(pose, t, DIFFERENTIATION_STEP * period, (0.0, t_end))
    spin = rates[:, 3:].reshape(-1, 3, 3) @ np.swapaxes(rot, -1, -2)  # Ṙ Rᵀ = [ω]× (inertial)
    omega = 0.5 * np.stack(
        [spin[:, 2, 1] - spin[:, 1, 2], spin[:, 0, 2] - spin[:, 2, 0], spin[:, 1, 0] - spin[:, 0, 1]], 1
    )
    base = np.concatenate([now[:, :3], Rotation.from_matrix(rot).as_quat()], 1)
    traj = sample_trajectory(arm, t, theta, rate, base=base, base_rate=np.concatenate([rates[:, :3], omega], 1))
    ends = np.arange(cycles + 1) * per
    turns = np.swapaxes(rot[ends[:-1]], -1, -2) @ rot[ends[1:]]
    return SpatialCycleResult(
        name=name,
        loop=loop,
        cycles=cycles,
        period=period,
        trajectory=traj,
        rotation_per_cycle=Rotation.from_matrix(turns).as_rotvec(),
        angle_per_cycle=rotation_angle(turns),
        ee_closure_per_cycle=np.linalg.norm(np.diff(traj.end_effector[ends], axis=0), axis=1),
        nfev=attitude.evaluations,
        integrator=f"fourth-order Magnus of Ṙ = R[𝒜θ̇]×, {steps // cycles} steps per cycle",
    )
