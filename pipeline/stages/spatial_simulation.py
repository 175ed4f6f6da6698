r"""Cycle simulation of a spatial arm: drive the joints around a loop and carry the base's attitude.

The joints follow the loop with the timing law (:class:`~pipeline.motion.drive.LoopDrive`), one cycle per
``period``; the base's attitude obeys :math:`\dot R = R\,[\mathcal A(\theta)\dot\theta]_\times`, integrated
by the fourth-order Magnus method of :mod:`pipeline.loops.rotation` in time on a fine grid
(:data:`~pipeline.loops.rotation.ROTATION_NODES` steps a cycle at least), with a partial Magnus step from
the grid to any time between (:class:`~pipeline.motion.attitude.AttitudeDrive`). Zero linear momentum keeps
the system's CoM where it started: the base's origin is :math:`c^* - R\,c(\theta)`.

Per cycle the result gives the base's rotation vector :math:`\log(R(kT)^T R((k+1)T))` (in base coordinates
at the cycle's start: the loop's R_net every cycle), its angle and the tool's 3-D closure error. The base's
rates that enter the momentum check are derivatives of the integrated attitude and position
(:func:`~pipeline.motion.trajectory.differentiate`), not 𝒜θ̇: the check is independent of the equation
integrated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..loops.rotation import ROTATION_NODES, rotation_angle
from ..model.spatial import SpatialArm
from ..motion.attitude import AttitudeDrive, angular_velocity
from ..motion.drive import LoopDrive
from ..motion.trajectory import DIFFERENTIATION_STEP, differentiate, sample_trajectory
from ..results.simulation import SpatialCycleResult
from ..results.trajectory import Trajectory
from ..settings import Conditions, SimulationSettings


def base_pose(base: Sequence[float]) -> np.ndarray:
    """A base pose (7,) (position [m], quaternion x, y, z, w) of ``start.base``: (x0, y0, θ0) in the plane, or
    a position [m] and a rotation vector [rad] (six values); a pose of seven values is one already."""
    values = np.asarray(base, float)
    if len(values) == 7:
        return values.copy()
    if len(values) == 3:
        position, rotvec = np.array([values[0], values[1], 0.0]), np.array([0.0, 0.0, values[2]])
    else:
        position, rotvec = values[:3], values[3:6]
    return np.concatenate([position, Rotation.from_rotvec(rotvec).as_quat()])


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
    omega = angular_velocity(rot, rates[:, 3:].reshape(-1, 3, 3))
    base = np.concatenate([now[:, :3], Rotation.from_matrix(rot).as_quat()], 1)
    traj = sample_trajectory(arm, t, theta, rate, base=base, base_rate=np.concatenate([rates[:, :3], omega], 1))
    return spatial_cycles_of(
        name,
        loop,
        traj,
        period=period,
        samples_per_cycle=per,
        nfev=attitude.evaluations,
        integrator=f"fourth-order Magnus of Ṙ = R[𝒜θ̇]×, {steps // cycles} steps per cycle",
    )


def spatial_cycles_of(
    name: str,
    loop: object,
    traj: Trajectory,
    *,
    period: float,
    samples_per_cycle: int,
    nfev: int,
    integrator: str,
    **measured: Any,
) -> SpatialCycleResult:
    r"""The per-cycle view of a motion sampled ``samples_per_cycle`` times a cycle: the base's rotation vector
    :math:`\log(R(kT)^T R((k+1)T))` and angle (atan2) and the tool's closure, each cycle; ``measured``: a
    plant's own fields (joint error, torques)."""
    ends = np.arange(0, len(traj.t), samples_per_cycle)
    rot = Rotation.from_quat(traj.base_attitude[ends]).as_matrix()
    turns = np.swapaxes(rot[:-1], -1, -2) @ rot[1:]
    return SpatialCycleResult(
        name=name,
        loop=loop,
        cycles=len(ends) - 1,
        period=period,
        trajectory=traj,
        rotation_per_cycle=Rotation.from_matrix(turns).as_rotvec(),
        angle_per_cycle=rotation_angle(turns),
        ee_closure_per_cycle=np.linalg.norm(np.diff(traj.end_effector[ends], axis=0), axis=1),
        nfev=nfev,
        integrator=integrator,
        **measured,
    )
