"""The settings of each stage: one frozen dataclass per spec table, with defaults and bounds.

These are the only place the defaults live. A stage function takes its settings object (the
default instance when omitted); :mod:`pipeline.run.spec` fills them from a spec's tables with
:func:`pipeline.schema.parse_table`. ``python -m pipeline keys`` prints every key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .registry import ENGINES, LAWS
from .schema import SMALLEST_TOLERANCE, key


@dataclass(frozen=True)
class Conditions:
    """What every motion of a run starts from and keeps: the base's pose, the angular momentum, and the
    period the loop's cycles take (built once from a spec's ``[start]`` and ``simulation.period``,
    :attr:`pipeline.run.spec.Spec.conditions`)."""

    base: tuple[float, ...] = (0.0, 0.0, 0.0)  #: x0 [m], y0 [m], θ0 [rad] of the base at t = 0
    momentum: float = 0.0  #: L0, the angular momentum about the system CoM [kg·m²/s] (linear momentum zero)
    period: float = 1.0  #: s per cycle of the loop: with angular momentum, the timing its base turn is for


SEARCH_METHODS = ("newton", "steepest-descent")
SEARCH_METRICS = ("log", "radians")
SEARCH_SELECTIONS = ("nearest", "safest", "first", "optimal")
SEARCH_TRACES = ("follow", "scan")
ROBUSTNESS_OPERATIONS = ("continuous", "reset")


@dataclass(frozen=True)
class SearchSettings:
    """``[search]``: the loop search of Sec. III (:mod:`pipeline.stages.search`)."""

    method: str = key(
        "newton", choices=SEARCH_METHODS, doc="newton (fast, exact gradients) or steepest-descent (the note's Eq. 10)"
    )
    tolerance: float = key(
        1e-10, ge=SMALLEST_TOLERANCE, le=1e-4, doc="stop at |ζ| (or ‖r‖) ≤ tolerance [rad]; 1e-16 or more"
    )
    max_iterations: int | None = key(
        None, ge=1, le=100_000, doc="iteration cap (None: 50 for newton, 5000 for steepest descent)"
    )
    gain: float = key(0.25, gt=0, le=1, doc="κ of the steepest-descent step rule (fraction of ζ removed per step)")
    metric: str = key(
        "log",
        choices=SEARCH_METRICS,
        doc="search coordinates: log (ln a for the ellipse) or radians (a itself, Eq. 10 as printed)",
    )
    fd_step: float = key(1e-6, gt=0, le=1e-2, doc="central-difference step of steepest descent, in search coordinates")
    target_zeta: float = key(
        0.0, ge=-1.0, le=1.0, doc="the base turn per cycle the loop must give [rad] (0: a holonomic loop)"
    )
    target_rotation: tuple[float, ...] = key(
        (0.0, 0.0, 0.0),
        length=3,
        ge=-math.pi,
        le=math.pi,
        doc="spatial arm: the base's net rotation per cycle the loop must give, a rotation vector [rad] "
        "(0: a loop that brings the base back)",
    )
    select: str = key(
        "nearest",
        choices=SEARCH_SELECTIONS,
        doc="which loop of the traced ζ = target set: nearest the initial loop with clearance ≥ "
        "min_clearance, the safest, the first root the method reaches (the note's), or the optimal loop of "
        "the family (largest clearance, SLSQP over its parameters)",
    )
    min_clearance: float = key(
        0.05, ge=0, le=3.2, doc="joint-space distance a selected loop keeps from the dynamic singular set [rad]"
    )
    aspect: tuple[float, ...] = key((0.1, 10.0), length=2, gt=0, le=1e3, doc="bounds on b/a of the traced ellipses")
    trace: str = key(
        "follow",
        choices=SEARCH_TRACES,
        doc="follow: continue each branch of the ζ = target set from the scan's crossings (every loop); "
        "scan: only the scan's crossings, refined together (about 10× faster, one loop per grid edge: for sweeps)",
    )
    compare: bool = key(True, doc="also run the other method from the same initial loop, for comparison")

    @property
    def iteration_cap(self) -> int:
        if self.max_iterations is not None:
            return self.max_iterations
        return 50 if self.method == "newton" else 5000


@dataclass(frozen=True)
class MapSettings:
    """``[maps]``: the maps of Fig. 2 (:mod:`pipeline.stages.maps`)."""

    grid: int = key(121, ge=8, le=1024, doc="samples per axis of [−π, π)² (121: 3° spacing)")


@dataclass(frozen=True)
class SimulationSettings:
    """``[simulation]``: cycles of the joints around a loop (:mod:`pipeline.stages.simulation`)."""

    cycles: int = key(20, ge=1, le=2_000, doc="cycles of joint motion")
    period: float = key(1.0, ge=1e-6, le=1e6, doc="seconds per cycle [s]")
    samples_per_cycle: int = key(100, ge=4, le=10_000, doc="recorded samples per cycle")
    integrator: str = key(
        "quadrature",
        choices=("quadrature", "ode"),
        doc="quadrature: θ0 = ∫ g·θ′ by a Fourier rule and the base from the fixed CoM; "
        "ode: solve_ivp on the momentum equations",
    )
    engine: str = key(
        "kinematic",
        choices=ENGINES,
        doc="kinematic: the joints follow the loop exactly, the base from momentum conservation (integrator); "
        "mujoco: the arm in MuJoCo under full dynamics, its joints driven by torques (pipeline.stages.dynamics); "
        "any engine of pipeline.registry.ENGINES",
    )
    timestep: float = key(
        1e-3, ge=1e-5, le=0.1, doc="mujoco: the RK4 step [s] (shortened so that samples fall on steps)"
    )
    controller: str = key(
        "computed-torque",
        choices=("computed-torque", "pd"),
        doc="mujoco: computed torque through the floating-base dynamics, or PD scaled by the joints' inertia",
    )
    kp: float = key(400.0, ge=0, le=1e6, doc="mujoco: the controller's position gain [1/s²]")
    kd: float = key(40.0, ge=0, le=1e4, doc="mujoco: the controller's velocity gain [1/s]")

    @property
    def steps(self) -> int:
        """MuJoCo steps of one loop's cycles."""
        return math.ceil(self.cycles * self.period / self.timestep)


CIRCLE_BOUND = 100.0  #: m, the largest circle centre offset (ten times the reach of the largest arms in orbit)


@dataclass(frozen=True)
class TrackingSettings:
    """``[tracking]``: resolved-rate tracking of a closed workspace path (:mod:`pipeline.stages.tracking`)."""

    cycles: int = key(10, ge=1, le=2_000, doc="cycles of the workspace path")
    period: float = key(1.0, ge=1e-6, le=1e6, doc="seconds per cycle [s]")
    samples_per_cycle: int = key(100, ge=4, le=10_000, doc="recorded samples per cycle")
    gain: float = key(0.0, ge=0, le=100.0, doc="proportional feedback on the end-effector error [1/s] (0: the note's)")
    law: str = key(
        "pseudoinverse",
        choices=LAWS,
        doc="pseudoinverse: θ̇ = J_G⁺ẋ (the note's); repetitive: plus, in the null space of J_G, the "
        "holonomic loop's own rate, feedback toward it, and a cycle-to-cycle correction from the measured "
        "base attitude (pipeline.motion.repetitive; its keys follow); any law of pipeline.registry.LAWS",
    )
    start_offset: tuple[float, ...] | None = key(
        None,
        le=1.0,
        ge=-1.0,
        doc="joint offsets added to start.theta for tracking [rad]; the joints it leaves at 0 are re-solved "
        "to put the end effector back on the path's first point (a start off the loop, in its null space)",
    )
    circle_center: tuple[float, ...] | None = key(
        None,
        ge=-CIRCLE_BOUND,
        le=CIRCLE_BOUND,
        doc="the circle's centre as an offset from x_E(0) [m]: two values in the plane (x, y), or three for a "
        "spatial arm's circle in space; a closed path that is not C_W",
    )
    circle_normal: tuple[float, ...] | None = key(
        None,
        length=3,
        ge=-1e3,
        le=1e3,
        doc="spatial arm: the normal of the circle's plane (any length; default: z), at right angles to "
        "tracking.circle_center; the circle runs counter-clockwise about it",
    )
    end_effector: str | None = key(
        None, doc="the end effector that follows the path (one of robot.end_effector; default: the first)"
    )
    hold: tuple[str, ...] | None = key(
        None,
        doc="end effectors held still while the tracked one moves (zero velocity: their J_G rows join the tracked "
        "task); the others are free, moved only through the pseudoinverse's null space",
    )


@dataclass(frozen=True)
class RobustnessSettings:
    """``[robustness]``: the model's loop on the plant (:mod:`pipeline.stages.robustness`)."""

    cycles: int = key(20, ge=1, le=2_000, doc="open-loop cycles of the model's loop on the plant")
    correction_cycles: int = key(40, ge=2, le=500, doc="the most cycles the correction may take")
    tolerance: float = key(
        1e-10,
        ge=SMALLEST_TOLERANCE,
        le=1e-4,
        doc="|Δθ0| (‖r‖ spatial) per cycle, and the final attitude error, to reach [rad]; 1e-16 or more",
    )
    max_turn: float = key(0.01, gt=0, le=0.5, doc="the largest base turn a reorientation cycle may aim at [rad]")
    hold_cycles: int = key(
        20, ge=0, le=2_000, doc="cycles the corrected loop runs on, unchanged and measured, after it"
    )
    operation: str = key(
        "continuous",
        choices=ROBUSTNESS_OPERATIONS,
        doc="continuous: each cycle runs on from the plant's state where the last one ended (a MuJoCo plant's "
        "controller closes its joints on the start itself, robustness.closing_time); reset: every cycle from the "
        "start configuration at rest, its base where the last one ended (for comparison)",
    )
    closing_time: float = key(
        1.0,
        ge=0,
        le=100,
        doc="continuous MuJoCo plant: seconds each cycle ends holding the start under the closing gains, where the "
        "loop's feedback leaves the joints short of it (friction's stiction) [s]",
    )
    closing_kp: float = key(
        4e4,
        gt=0,
        le=1e8,
        doc="the closing hold's K_p [1/s²], its K_d the critical 2√K_p [1/s]; √K_p · simulation.timestep ≤ 1",
    )


@dataclass(frozen=True)
class PlantSettings:
    """``[plant]``: the arm as it really is, for the robustness stage (:mod:`pipeline.stages.robustness`); loops
    and J_G still come from ``[robot]`` (the model)."""

    urdf: str | None = key(None, doc="the true arm's URDF, relative to the spec file (or perturb the model:)")
    mass: float = key(0.0, ge=0, le=0.5, doc="relative standard deviation of each body's mass")
    izz: float = key(0.0, ge=0, le=0.5, doc="relative standard deviation of each body's izz")
    com: float = key(0.0, ge=0, le=0.5, doc="relative standard deviation of each CoM coordinate")
    inertia: float = key(
        0.0,
        ge=0,
        le=0.5,
        doc="relative standard deviation of every inertia tensor's second moments (all six entries and the "
        "principal axes, kept a rigid body's; for spatial arms)",
    )
    seed: int = key(0, ge=0, le=2**32 - 1, doc="seed of the perturbation draws")
    engine: str = key(
        "kinematic",
        choices=ENGINES,
        doc="kinematic: the plant's joints follow the loop exactly; mujoco: the plant in MuJoCo, its joints "
        "driven by torques (the [simulation] timestep, controller and gains); any engine of "
        "pipeline.registry.ENGINES",
    )
    joint_damping: float = key(0.0, ge=0, le=1e4, doc="mujoco: each joint's viscous damping [N·m·s/rad]")
    friction: float = key(0.0, ge=0, le=1e4, doc="mujoco: each joint's Coulomb friction [N·m]")
    torque_limit: float | None = key(None, gt=0, le=1e6, doc="mujoco: the largest torque of each joint [N·m]")

    @property
    def perturbed(self) -> bool:
        return self.mass > 0 or self.izz > 0 or self.com > 0 or self.inertia > 0
