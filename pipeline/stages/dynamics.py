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

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import lapack
from scipy.spatial.transform import Rotation

from ..errors import StageError
from ..loops.family import PlaneLoop
from ..model.arm import Arm
from ..model.mjcf_spatial import arm_mjcf_xml
from ..model.planar import PlanarArm
from ..motion.drive import LoopDrive, spin_twist
from ..motion.trajectory import sample_trajectory
from ..settings import Conditions, PlantSettings, SimulationSettings
from .plants import Closing
from .simulation import cycles_of
from .spatial_simulation import spatial_cycles_of

_gesv = lapack.dgesv  #: LU with partial pivoting, the routine of numpy.linalg.solve
ACCELERATION_STEP = 1e-6  #: of a cycle: the central difference of θ̇_d that gives θ̈_d


@dataclass(frozen=True)
class Controller:
    """Joint torques from the state and the desired joint path."""

    kind: str = "computed-torque"
    kp: float = 400.0  #: 1/s²
    kd: float = 40.0  #: 1/s
    torque_limit: float | None = None  #: N·m, per joint


class MujocoArm:
    """The arm as a MuJoCo plant (one ``MjModel`` and ``MjData``), stepped under a :class:`Controller`.

    A planar arm's base is three coordinates (x0, y0, θ0: slides x, y and a hinge z); a spatial arm's is MuJoCo's
    free joint (:mod:`pipeline.model.mjcf_spatial`): qpos (p0, quaternion w, x, y, z), qvel (v0 inertial, ω0 in
    the base frame). :meth:`state` gives the base in the model's terms either way."""

    def __init__(
        self,
        arm: Arm,
        timestep: float = 1e-3,
        controller: Controller = Controller(),
        joint_damping: float = 0.0,
        *,
        friction: float = 0.0,
    ):
        import mujoco

        self.mujoco, self.arm, self.controller = mujoco, arm, controller
        self.spatial = arm.kind == "spatial"
        xml = arm_mjcf_xml(arm, timestep, joint_damping=joint_damping, friction=friction)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.n = arm.n
        # qpos/qvel addresses of each arm joint column (MuJoCo orders joints depth-first, as the tree)
        self.q = np.array([self.model.jnt_qposadr[self.model.joint(name).id] for name in arm.joint_names])
        self.v = np.array([self.model.jnt_dofadr[self.model.joint(name).id] for name in arm.joint_names])
        self._mass = np.zeros((self.model.nv, self.model.nv))
        nb = 6 if self.spatial else 3
        base = np.arange(nb)
        self._bb, self._bj, self._jb, self._jj = (
            np.ix_(base, base),
            np.ix_(base, self.v),
            np.ix_(self.v, base),
            np.ix_(self.v, self.v),
        )
        # the joints' dofs after the base's, in the arm's order (every MJCF built here): M's blocks and the bias's
        # parts as views of MuJoCo's arrays, read without copies every step
        self._views = np.array_equal(self.v, np.arange(nb, nb + self.n))
        qs = int(self.q[0]) if self.n else 0
        contiguous = self._views and np.array_equal(self.q, np.arange(qs, qs + self.n))
        self._qi: Any = slice(qs, qs + self.n) if contiguous else self.q  # θ's and θ̇'s places, sliced where they can be
        self._vi: Any = slice(nb, nb + self.n) if contiguous else self.v
        if self._views:
            mass, bias = self._mass, self.data.qfrc_bias
            self._blocks = (mass[:nb, :nb], mass[:nb, nb:], mass[nb:, :nb], mass[nb:, nb:], bias[:nb], bias[nb:])

    def reset(self, base: ArrayLike, theta: ArrayLike, theta_rate: ArrayLike, momentum: float = 0.0) -> None:
        """Base pose (x0, y0, θ0) planar, (p0, quaternion x, y, z, w) spatial, and joints; the base velocity that
        gives zero linear momentum and the angular momentum ``momentum`` [kg·m²/s] about the CoM for the joint
        rates (a spatial arm's from MuJoCo's own mass matrix: M_bb v_b + M_bj θ̇ = 0, zero momentum)."""
        d = self.data
        base, theta, theta_rate = (np.asarray(x, float) for x in (base, theta, theta_rate))
        self.mujoco.mj_resetData(self.model, d)  # nothing of an earlier run stays (time, warm starts, forces)
        d.qpos[self.q], d.qvel[self.v] = theta, theta_rate
        if self.spatial:
            d.qpos[:3], d.qpos[3:7] = base[:3], np.roll(base[3:7], 1)
            self.mujoco.mj_forward(self.model, d)
            self.mujoco.mj_fullM(self.model, d, self._mass)
            d.qvel[:6] = -np.linalg.solve(self._mass[self._bb], self._mass[self._bj] @ theta_rate)
        else:
            arm = self.arm
            assert isinstance(arm, PlanarArm)
            d.qpos[:3] = base
            d.qvel[:3] = arm.base_velocity_map_and_jacobian_at(theta, float(base[2]))[0] @ theta_rate
            if momentum:  # the whole system turning about its CoM at L0/I
                d.qvel[:3] += spin_twist(
                    arm, theta, base, arm.kinematics(theta, base).center_of_mass, momentum=momentum
                )
        self.mujoco.mj_forward(self.model, d)

    def _mass_blocks(self) -> tuple[np.ndarray, ...]:
        """M_bb, M_bj, M_jb, M_jj of the state's mass matrix and the bias c_b, c_j (after ``mj_fullM``)."""
        if self._views:
            return self._blocks
        mass, bias = self._mass, self.data.qfrc_bias
        nb = len(self._bb[0])
        return mass[self._bb], mass[self._bj], mass[self._jb], mass[self._jj], bias[:nb], bias[self.v]

    def advance(
        self,
        theta_d: np.ndarray,
        rate_d: np.ndarray,
        accel_d: np.ndarray,
        every: int = 1,
        controller: Controller | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """One step per row of the desired θ_d, θ̇_d, θ̈_d (S, n), each under the τ [N·m] at its start of
        ``controller`` (None: the plant's own; module doc), held over the step. Returns MuJoCo's qpos, qvel and the
        τ at the start of every ``every``-th step ((S/every, nq), (S/every, nv), (S/every, n)) and the largest
        |θ − θ_d| at the steps' starts [rad].

        Each step: M and the bias at the state (``mj_fullM``; the state's ``mj_forward`` is done), τ, MuJoCo's
        accelerations for it (``mj_forwardSkip`` past the velocity stage), the RK4 step (``mj_RungeKutta``) and the
        new state's ``mj_forward``: ``mj_step``'s work without computing M twice. The feedback is
        a = (θ̈_d + K_p θ_d + K_d θ̇_d) − (K_p θ + K_d θ̇), the first part for every step at once; the base's block
        is solved by LAPACK's ``dgesv`` (numpy's ``solve``, without its checks)."""
        mj, m, d, c = self.mujoco, self.model, self.data, controller or self.controller
        kp, kd, limit, pd = c.kp, c.kd, c.torque_limit, c.kind == "pd"
        target = kp * theta_d + kd * rate_d + (0.0 if pd else accel_d)
        gain_p, gain_d = np.full(self.n, kp), np.full(self.n, kd)  # arrays: numpy multiplies them faster than floats
        full_mass, skip, rk4, forward = mj.mj_fullM, mj.mj_forwardSkip, mj.mj_RungeKutta, mj.mj_forward
        stage, mass, qpos, qvel, applied = mj.mjtStage.mjSTAGE_VEL, self._mass, d.qpos, d.qvel, d.qfrc_applied
        q, v = self._qi, self._vi
        seen = np.empty_like(theta_d)
        samples = -(-len(theta_d) // every)
        qpos_at, qvel_at, tau_at = np.empty((samples, m.nq)), np.empty((samples, m.nv)), np.empty((samples, self.n))
        blocks = self._mass_blocks() if self._views else None  # views: what mj_fullM writes, read in place
        for i in range(len(theta_d)):
            full_mass(m, d, mass)
            m_bb, m_bj, m_jb, m_jj, c_b, c_j = blocks or self._mass_blocks()  # c: Coriolis, centrifugal
            theta = seen[i] = qpos[q]
            a = target[i] - (gain_p * theta + gain_d * qvel[v])
            tau = m_jj.dot(a) if pd else m_jj.dot(a) + c_j - m_jb.dot(_gesv(m_bb, c_b + m_bj.dot(a))[2])
            if limit is not None:
                tau = np.clip(tau, -limit, limit)
            if i % every == 0:
                k = i // every
                qpos_at[k], qvel_at[k], tau_at[k] = qpos, qvel, tau
            applied[v] = tau
            skip(m, d, stage, 1)
            rk4(m, d, 4)
            forward(m, d)
        return qpos_at, qvel_at, tau_at, float(np.max(np.abs(seen - theta_d), initial=0.0))

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(θ, θ̇, base pose, base rate) now (:meth:`states` of the state as it is)."""
        theta, rate, base, base_rate = self.states(self.data.qpos[None], self.data.qvel[None])
        return theta[0], rate[0], base[0], base_rate[0]

    def states(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(θ, θ̇, base pose, base rate) of MuJoCo's states (T, nq), (T, nv): the base as (x0, y0, θ0) and its rates
        planar; as (p0, quaternion x, y, z, w) and (v0, ω0) in the inertial frame spatial."""
        theta, rate = qpos[:, self.q], qvel[:, self.v]
        if not self.spatial:
            return theta, rate, qpos[:, :3].copy(), qvel[:, :3].copy()
        quat = np.roll(qpos[:, 3:7], -1, axis=1)
        omega = Rotation.from_quat(quat).apply(qvel[:, 3:6])
        return theta, rate, np.concatenate([qpos[:, :3], quat], 1), np.concatenate([qvel[:, :3], omega], 1)


@dataclass
class DynamicCycles:
    """What the MuJoCo plant did over the cycles: its samples and its torques."""

    t: np.ndarray  #: (T,) s
    theta: np.ndarray  #: (T, n) rad
    theta_rate: np.ndarray  #: (T, n) rad/s
    base: np.ndarray  #: (T, 3) planar (x0, y0, θ0), (T, 7) spatial (p0, quaternion x, y, z, w)
    base_rate: np.ndarray  #: (T, 3) planar, (T, 6) spatial (v0, ω0 inertial)
    torques: np.ndarray  #: (T, n) N·m, applied over the step that starts at each sample
    max_joint_error: float  #: rad, max |θ − θ_d| over every step
    steps: int
    samples_per_cycle: int  #: the loop's samples and the closing hold's (:class:`Closing`)


@contextmanager
def _warnings_kept(mujoco: Any, into: list[str]) -> Iterator[None]:
    """MuJoCo's warnings appended to ``into`` while the block runs (not printed, nor written to MUJOCO_LOG.TXT in
    the working directory), the handler before restored after."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(into.append)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def _check_stable(plant: MujocoArm, qpos: np.ndarray, qvel: np.ndarray, *, cycle: int, warnings: list[str]) -> None:
    """StageError where the plant diverged in ``cycle`` (0-based): a sampled position or velocity, or the state's
    acceleration, not finite or beyond MuJoCo's own bound on them (``mjMAXVAL``, 1e10), with MuJoCo's first
    warning, if it gave one."""
    bound = plant.mujoco.mjMAXVAL
    for name, values in (("qpos", qpos), ("qvel", qvel), ("qacc", plant.data.qacc)):
        largest = float(np.max(np.abs(values), initial=0.0))
        if not largest <= bound:
            said = f"; MuJoCo warned: {warnings[0].strip()}" if warnings else ""
            raise StageError(
                f"the MuJoCo plant diverged in cycle {cycle + 1}: |{name}| reached {largest:.3g} (MuJoCo's bound "
                f"{bound:g}){said}; a smaller simulation.timestep keeps it stable (or gentler simulation.kp, "
                "simulation.kd, plant.joint_damping)"
            )


def drive_cycles(
    plant: MujocoArm,
    drive: LoopDrive,
    base0: ArrayLike,
    cycles: int,
    *,
    samples_per_cycle: int,
    timestep: float,
    momentum: float = 0.0,
    closing: Closing | None = None,
    resume: bool = False,
) -> DynamicCycles:
    """Run ``cycles`` cycles of ``drive`` on ``plant`` from its start at rest with the base at ``base0``
    (``resume``: from the plant's state as its last run left it, ``base0`` unused), sampling each cycle's loop
    ``samples_per_cycle`` times (the step is ``timestep`` shortened so that samples fall on steps); with
    ``closing``, each cycle then holds the loop's start (:class:`Closing`), sampled at the same interval."""
    period = drive.period
    per_sample = max(1, round(period / samples_per_cycle / timestep))
    dt = period / samples_per_cycle / per_sample
    plant.model.opt.timestep = dt
    h = ACCELERATION_STEP * period

    def desired(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ_d, θ̇_d, θ̈_d (S, n) at the steps' times t (S,) [s]."""
        theta, rate = drive(t)
        return theta, rate, (drive(t + h)[1] - drive(t - h)[1]) / (2 * h)

    theta0, rate0 = drive.at(0.0)
    if not resume:
        plant.reset(base0, theta0, rate0, momentum)
    held = round(closing.time / (per_sample * dt)) if closing is not None else 0  # the hold's samples a cycle
    stiff = Controller("computed-torque", closing.kp, closing.kd, plant.controller.torque_limit) if closing else None
    hold = (np.repeat(theta0[None], held * per_sample, 0), np.zeros((held * per_sample, plant.n))) if held else None
    per_cycle = samples_per_cycle + held
    count = cycles * per_cycle + 1
    tau = np.zeros((count, plant.n))
    qpos, qvel = np.empty((count, plant.model.nq)), np.empty((count, plant.model.nv))  # MuJoCo's own, as sampled
    worst = 0.0
    steps = samples_per_cycle * per_sample  # a cycle's loop
    warnings: list[str] = []
    with _warnings_kept(plant.mujoco, warnings), np.errstate(over="ignore", invalid="ignore"):  # checked below
        for cycle in range(cycles):  # the desired path of each cycle, every step at once, then its steps
            plan = desired(np.arange(cycle * steps, (cycle + 1) * steps) * dt)
            first = cycle * per_cycle
            rows = slice(first, first + samples_per_cycle)
            qpos[rows], qvel[rows], tau[rows], error = plant.advance(*plan, every=per_sample)
            worst = max(worst, error)
            if hold is not None:
                rows = slice(first + samples_per_cycle, first + per_cycle)
                qpos[rows], qvel[rows], tau[rows], error = plant.advance(
                    hold[0], hold[1], hold[1], every=per_sample, controller=stiff
                )
                worst = max(worst, error)
            _check_stable(
                plant, qpos[first : first + per_cycle], qvel[first : first + per_cycle], cycle=cycle, warnings=warnings
            )
    qpos[-1], qvel[-1] = plant.data.qpos, plant.data.qvel
    if count > 1:
        tau[-1] = tau[-2]
    t = np.arange(count) * per_sample * dt  # from this run's start
    theta, rate, base, base_rate = plant.states(qpos, qvel)
    return DynamicCycles(t, theta, rate, base, base_rate, tau, worst, (count - 1) * per_sample, per_cycle)


@dataclass(frozen=True)
class MujocoEngine:
    """Cycles of a loop on ``arm`` in MuJoCo (an engine of :mod:`pipeline.stages.plants`), as a result of the
    kinematic engine's shape: Δθ0 and the end effector's closure per cycle, the trajectory (its kinematics and
    momentum by Pinocchio from MuJoCo's states), the joint error and the torques."""

    arm: Arm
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
        arm: Arm,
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

    @cached_property
    def plant(self) -> MujocoArm:
        """The arm in MuJoCo, compiled once for every run of this engine (each run resets it whole)."""
        return MujocoArm(
            self.arm, self.timestep, self.controller, joint_damping=self.joint_damping, friction=self.friction
        )

    def __call__(self, loop: PlaneLoop, base0: ArrayLike, cycles: int, name: str) -> Any:
        return self.run(loop, base0, cycles, name)

    def operate(self, base0: ArrayLike, closing: Closing = Closing()) -> ContinuousOperation:
        """Cycles one at a time, each from the plant's state where the last one ended (the first from the loop's
        start at rest, the base at ``base0``), each ending with ``closing``'s hold of the start."""
        return ContinuousOperation(self, base0, closing)

    def run(
        self,
        loop: PlaneLoop,
        base0: ArrayLike,
        cycles: int,
        name: str,
        *,
        closing: Closing | None = None,
        resume: bool = False,
    ) -> Any:
        """``cycles`` cycles of ``loop`` (:func:`drive_cycles` with ``closing`` and ``resume``), as measured."""
        arm, controller, plant = self.arm, self.controller, self.plant
        drive = LoopDrive(loop, self.period)
        run = drive_cycles(
            plant,
            drive,
            base0,
            cycles,
            samples_per_cycle=self.samples_per_cycle,
            timestep=self.timestep,
            momentum=self.momentum,
            closing=closing,
            resume=resume,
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
        if closing is not None:
            integrator += f", each cycle closed by {closing.time:g} s holding the start (K_p = {closing.kp:g} /s²)"
        measured = {
            "max_joint_error": run.max_joint_error,
            "peak_torque": tuple(float(x) for x in np.max(np.abs(run.torques), axis=0)),
            "torques": run.torques,
        }
        period = float(run.t[run.samples_per_cycle] - run.t[0]) if cycles else self.period
        if plant.spatial:
            return spatial_cycles_of(
                name,
                loop,
                traj,
                period=period,
                samples_per_cycle=run.samples_per_cycle,
                nfev=run.steps,
                integrator=integrator,
                **measured,
            )
        return cycles_of(
            name,
            loop,
            traj,
            cycles=cycles,
            period=period,
            samples_per_cycle=run.samples_per_cycle,
            evaluations=run.steps,
            integrator=integrator,
            **measured,
        )


class ContinuousOperation:
    """A MuJoCo plant run as a real arm is: one call a cycle, each from the state the last one left (joints,
    rates, base), nothing put back; each cycle ends holding the loop's start (:class:`Closing`)."""

    def __init__(self, engine: MujocoEngine, base0: ArrayLike, closing: Closing):
        self.engine, self.base0, self.closing, self.started = engine, np.asarray(base0, float), closing, False

    def __call__(self, loop: PlaneLoop, name: str, cycles: int = 1) -> Any:
        """``cycles`` cycles of ``loop`` from where the plant is, as measured."""
        sim = self.engine.run(loop, self.base0, cycles, name, closing=self.closing, resume=self.started)
        self.started = True
        return sim
