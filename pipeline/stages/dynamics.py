r"""The loop under full dynamics: the arm in MuJoCo, its joints driven by torques, its base free.

An independent plant: MuJoCo integrates the floating-base dynamics of the MJCF built from the
arm's URDF (:mod:`pipeline.model.mjcf`), RK4 at ``simulation.timestep``; nothing here computes
the base motion. The controller tracks the loop's joint path θ_d(t) (the timing law of
:class:`~pipeline.motion.drive.LoopDrive`) through MuJoCo's own mass matrix M and bias
forces c (Coriolis, centrifugal; a plant's joint damping and friction are not compensated, the
feedback has to hold against them):

- ``computed-torque`` (default): the joint acceleration a_j = θ̈_d + K_d(θ̇_d − θ̇) + K_p(θ_d − θ);
  the base is unactuated, so M_bb a_b = −c_b − M_bj a_j gives the base acceleration the joints'
  motion implies, and τ = M_jb a_b + M_jj a_j + c_j [N·m];
- ``pd``: τ = M_jj (K_p(θ_d − θ) + K_d(θ̇_d − θ̇)), no feed-forward (for comparison).

τ is held over each step (MuJoCo's applied forces), clipped to ``torque_limit`` [N·m] where one is
given. Gains in 1/s² (K_p) and 1/s (K_d). θ̈_d is the central difference of θ̇_d (step 1e-6 of a
cycle: the loop's own derivatives are exact, the timing law's second derivative follows from them).
The base attitude is measured once per cycle, as the robustness stage's correction does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import StageError
from ..loops.family import PlaneLoop
from ..model.mjcf import mjcf_xml
from ..model.planar import PlanarArm
from ..motion.drive import LoopDrive, spin_twist
from ..motion.trajectory import sample_trajectory
from ..settings import Conditions, PlantSettings, SimulationSettings
from .simulation import CycleSimulationResult, cycles_of

ACCELERATION_STEP = 1e-6  #: of a cycle: the central difference of θ̇_d that gives θ̈_d


@dataclass(frozen=True)
class Controller:
    """Joint torques from the state and the desired joint path."""

    kind: str = "computed-torque"
    kp: float = 400.0  #: 1/s²
    kd: float = 40.0  #: 1/s
    torque_limit: float | None = None  #: N·m, per joint


class MujocoArm:
    """The arm as a MuJoCo plant (one ``MjModel`` and ``MjData``), stepped under a :class:`Controller`."""

    def __init__(
        self,
        arm: PlanarArm,
        timestep: float = 1e-3,
        controller: Controller = Controller(),
        joint_damping: float = 0.0,
        *,
        friction: float = 0.0,
    ):
        import mujoco

        self.mujoco, self.arm, self.controller = mujoco, arm, controller
        xml = mjcf_xml(arm, timestep, joint_damping=joint_damping, friction=friction)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.n = arm.n
        # qpos/qvel addresses of each arm joint column (MuJoCo orders joints depth-first, as the tree)
        self.q = np.array([self.model.jnt_qposadr[self.model.joint(name).id] for name in arm.joint_names])
        self.v = np.array([self.model.jnt_dofadr[self.model.joint(name).id] for name in arm.joint_names])
        self._mass = np.zeros((self.model.nv, self.model.nv))
        base = np.arange(3)
        self._bb, self._bj, self._jb, self._jj = (
            np.ix_(base, base),
            np.ix_(base, self.v),
            np.ix_(self.v, base),
            np.ix_(self.v, self.v),
        )

    def reset(self, base: ArrayLike, theta: ArrayLike, theta_rate: ArrayLike, momentum: float = 0.0) -> None:
        """Base pose (x0, y0, θ0) and joints; the base velocity that gives zero linear momentum and the
        angular momentum ``momentum`` [kg·m²/s] about the CoM for the joint rates."""
        d = self.data
        base, theta, theta_rate = (np.asarray(x, float) for x in (base, theta, theta_rate))
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[:3], d.qpos[self.q], d.qvel[self.v] = base, theta, theta_rate
        d.qvel[:3] = self.arm.base_velocity_map_and_jacobian_at(theta, float(base[2]))[0] @ theta_rate
        if momentum:  # the whole system turning about its CoM at L0/I
            d.qvel[:3] += spin_twist(
                self.arm, theta, base, self.arm.kinematics(theta, base).center_of_mass, momentum=momentum
            )
        d.qfrc_applied[:] = 0.0
        self.mujoco.mj_forward(self.model, d)

    def torques(self, theta_d: np.ndarray, rate_d: np.ndarray, accel_d: np.ndarray) -> np.ndarray:
        """The controller's τ (n,) [N·m] at the current state (after ``mj_forward``)."""
        m, d, c = self.model, self.data, self.controller
        self.mujoco.mj_fullM(m, d, self._mass)
        mass, bias = self._mass, d.qfrc_bias  # Coriolis and centrifugal; damping and friction are the plant's
        theta, rate = d.qpos[self.q], d.qvel[self.v]
        feedback = c.kp * (theta_d - theta) + c.kd * (rate_d - rate)
        if c.kind == "pd":
            tau = mass[self._jj] @ feedback
        else:
            a_j = accel_d + feedback
            a_b = -np.linalg.solve(mass[self._bb], bias[:3] + mass[self._bj] @ a_j)
            tau = mass[self._jb] @ a_b + mass[self._jj] @ a_j + bias[self.v]
        if c.torque_limit is not None:
            tau = np.clip(tau, -c.torque_limit, c.torque_limit)
        return tau

    def step(self, tau: np.ndarray) -> None:
        self.data.qfrc_applied[self.v] = tau
        self.mujoco.mj_step(self.model, self.data)
        self.mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(θ, θ̇, base pose, base rate) now."""
        d = self.data
        return d.qpos[self.q].copy(), d.qvel[self.v].copy(), d.qpos[:3].copy(), d.qvel[:3].copy()


@dataclass
class DynamicCycles:
    """What the MuJoCo plant did over the cycles: its samples and its torques."""

    t: np.ndarray  #: (T,) s
    theta: np.ndarray  #: (T, n) rad
    theta_rate: np.ndarray  #: (T, n) rad/s
    base: np.ndarray  #: (T, 3)
    base_rate: np.ndarray  #: (T, 3)
    torques: np.ndarray  #: (T, n) N·m, applied over the step that starts at each sample
    max_joint_error: float  #: rad, max |θ − θ_d| over every step
    steps: int


def drive_cycles(
    plant: MujocoArm,
    drive: LoopDrive,
    base0: ArrayLike,
    cycles: int,
    *,
    samples_per_cycle: int,
    timestep: float,
    momentum: float = 0.0,
) -> DynamicCycles:
    """Run ``cycles`` cycles of ``drive`` on ``plant`` from its start at rest, sampling each cycle
    ``samples_per_cycle`` times (the step is ``timestep`` shortened so that samples fall on steps)."""
    period = drive.period
    per_sample = max(1, round(period / samples_per_cycle / timestep))
    dt = period / samples_per_cycle / per_sample
    plant.model.opt.timestep = dt
    h = ACCELERATION_STEP * period

    def desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        theta, rate = drive.at(t)
        ahead, behind = drive.at(t + h)[1], drive.at(t - h)[1]
        return theta, rate, (ahead - behind) / (2 * h)

    theta0, rate0, _ = desired(0.0)
    plant.reset(base0, theta0, rate0, momentum)
    count = cycles * samples_per_cycle + 1
    out = {k: np.empty((count, plant.n)) for k in ("theta", "rate", "tau")}
    base, base_rate = np.empty((count, 3)), np.empty((count, 3))
    worst = 0.0
    for k in range(count):
        theta, rate, b, br = plant.state()
        out["theta"][k], out["rate"][k], base[k], base_rate[k] = theta, rate, b, br
        if k == count - 1:
            out["tau"][k] = out["tau"][k - 1] if k else 0.0
            break
        for s in range(per_sample):
            theta_d, rate_d, accel_d = desired((k * per_sample + s) * dt)
            if s:
                theta = plant.data.qpos[plant.q]
            worst = max(worst, float(np.max(np.abs(theta - theta_d))))
            tau = plant.torques(theta_d, rate_d, accel_d)
            if s == 0:
                out["tau"][k] = tau
            plant.step(tau)
        if not np.all(np.isfinite(plant.data.qpos)):
            raise StageError(f"the MuJoCo plant diverged at t = {(k + 1) * per_sample * dt:.6g} s")
    t = np.arange(count) * per_sample * dt
    return DynamicCycles(t, out["theta"], out["rate"], base, base_rate, out["tau"], worst, (count - 1) * per_sample)


@dataclass(frozen=True)
class MujocoEngine:
    """Cycles of a loop on ``arm`` in MuJoCo (an engine of :mod:`pipeline.stages.plants`), as a result of the
    kinematic engine's shape: Δθ0 and the end effector's closure per cycle, the trajectory (its kinematics and
    momentum by Pinocchio from MuJoCo's states), the joint error and the torques."""

    arm: PlanarArm
    controller: Controller
    timestep: float  #: s, the RK4 step (shortened so that samples fall on steps)
    period: float  #: s per cycle
    samples_per_cycle: int
    joint_damping: float = 0.0  #: N·m·s/rad, each joint's
    friction: float = 0.0  #: N·m, each joint's Coulomb friction
    momentum: float = 0.0  #: L0 about the CoM, kg·m²/s

    @classmethod
    def build(
        cls,
        arm: PlanarArm,
        *,
        simulation: SimulationSettings,
        conditions: Conditions,
        plant: PlantSettings | None = None,
    ) -> MujocoEngine:
        """The arm in MuJoCo with ``simulation``'s timestep, controller and gains, and ``plant``'s damping,
        friction and torque limit (None: none of them)."""
        limit = plant.torque_limit if plant is not None else None
        return cls(
            arm,
            Controller(simulation.controller, simulation.kp, simulation.kd, limit),
            simulation.timestep,
            simulation.period,
            simulation.samples_per_cycle,
            plant.joint_damping if plant is not None else 0.0,
            plant.friction if plant is not None else 0.0,
            conditions.momentum,
        )

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> CycleSimulationResult:
        arm, controller = self.arm, self.controller
        plant = MujocoArm(arm, self.timestep, controller, joint_damping=self.joint_damping, friction=self.friction)
        drive = LoopDrive(loop, self.period)
        run = drive_cycles(
            plant,
            drive,
            base0,
            cycles,
            samples_per_cycle=self.samples_per_cycle,
            timestep=self.timestep,
            momentum=self.momentum,
        )
        traj = sample_trajectory(
            arm,
            run.t,
            run.theta,
            run.theta_rate,
            base=run.base,
            base_rate=run.base_rate,
            angular_momentum=self.momentum,
        )
        integrator = (
            f"MuJoCo RK4, {plant.model.opt.timestep:.6g} s steps, {controller.kind} "
            f"(K_p = {controller.kp:g} /s², K_d = {controller.kd:g} /s)"
        )
        return cycles_of(
            name,
            loop,
            traj,
            cycles=cycles,
            period=self.period,
            samples_per_cycle=self.samples_per_cycle,
            evaluations=run.steps,
            integrator=integrator,
            max_joint_error=run.max_joint_error,
            peak_torque=tuple(float(x) for x in np.max(np.abs(run.torques), axis=0)),
            torques=run.torques,
        )
