"""Extensions of each kind the pipeline offers, written outside the package as a researcher would write them:
a loop family, a recorder, a tracking law and an engine (``tests/run/test_extensions.py`` runs them).

- ``tilted``: Eq. (8)'s ellipse with its semi-axes a, b fixed, its tilt φ the one parameter the search moves
  (the area πab is kept by construction);
- :class:`Collector`: a recorder that keeps every record item it is given, in the run's process;
- ``damped``: damped least squares, θ̇ = J_Gᵀ (J_G J_Gᵀ + λ² I)⁻¹ ẋ_d, with its own key ``tracking.damping``;
- ``stepper``: the joints on the loop and θ0 integrated by ``solve_ivp`` on g·θ̇, the base placed where the
  system's CoM stays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from scipy.integrate import solve_ivp

from pipeline.loops.family import TWO_PI, PlaneLoop
from pipeline.motion.drive import LoopDrive
from pipeline.motion.trajectory import DIFFERENTIATION_STEP, differentiate, sample_trajectory
from pipeline.schema import REQUIRED, key
from pipeline.stages.simulation import cycles_of


@dataclass(frozen=True)
class TiltedTable:
    """``[loop]`` keys of ``family = "tilted"``."""

    a: float = key(REQUIRED, gt=0, le=math.pi, doc="semi-axis along u = (cos φ, sin φ) [rad], fixed")
    b: float = key(REQUIRED, gt=0, le=math.pi, doc="semi-axis along v [rad], fixed")
    phi: float = key(REQUIRED, ge=-10.0, le=10.0, doc="the tilt the search starts from [rad]")


@dataclass(frozen=True)
class TiltedLoop(PlaneLoop):
    a: float = 0.0
    b: float = 0.0
    phi: float = 0.0

    family: ClassVar[str] = "tilted"

    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = np.array([math.cos(self.phi), math.sin(self.phi)])
        v = np.array([-u[1], u[0]])
        return self.start_in_plane - self.a * u, u, v

    def plane_points(self, t: Any) -> np.ndarray:
        c, u, v = self._frame()
        w = TWO_PI * np.asarray(t, float)[..., None]
        return c + self.a * np.cos(w) * u + self.b * np.sin(w) * v

    def plane_tangent(self, t: Any) -> np.ndarray:
        _, u, v = self._frame()
        w = TWO_PI * np.asarray(t, float)[..., None]
        return TWO_PI * (-self.a * np.sin(w) * u + self.b * np.cos(w) * v)

    def plane_at(self, t: float) -> tuple[float, float, float, float]:
        (x, y), (dx, dy) = self.plane_points(t), self.plane_tangent(t)
        return float(x), float(y), float(dx), float(dy)

    @property
    def area(self) -> float:
        return math.pi * self.a * self.b

    @property
    def params(self) -> np.ndarray:
        return np.array([self.phi])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return ("phi",)

    def make_family(self) -> TiltedFamily:
        return TiltedFamily(self.start, self.plane, self.a, self.b)

    def describe(self) -> dict[str, Any]:
        return {"a": self.a, "b": self.b, "phi": self.phi}


@dataclass(frozen=True)
class _TiltChart:
    x0: np.ndarray

    def params(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, float)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return np.eye(1)

    def valid(self, x: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(x)))


class TiltedFamily:
    name: ClassVar[str] = "tilted"
    Table: ClassVar[type] = TiltedTable

    def __init__(self, start: Any, plane: tuple[int, int], a: float, b: float):
        self.start, self.plane, self.a, self.b = tuple(float(x) for x in start), plane, float(a), float(b)

    @classmethod
    def from_table(cls, table: TiltedTable, start: Any, plane: tuple[int, int]) -> tuple[TiltedFamily, np.ndarray]:
        return cls(start, plane, table.a, table.b), np.array([table.phi])

    def loop(self, p: np.ndarray) -> TiltedLoop:
        return TiltedLoop(self.start, self.plane, self.a, self.b, float(p[0]))

    def parameter_derivatives(self, p: np.ndarray, t: Any) -> np.ndarray:
        """∂θ/∂φ = a (cos 2πt − 1) v − b sin 2πt u (1, ..., 2)."""
        phi = float(p[0])
        u, v = np.array([math.cos(phi), math.sin(phi)]), np.array([-math.sin(phi), math.cos(phi)])
        w = TWO_PI * np.asarray(t, float)[..., None]
        return (self.a * (np.cos(w) - 1.0) * v - self.b * np.sin(w) * u)[None]

    def chart(self, p: np.ndarray, metric: str = "log") -> _TiltChart:
        return _TiltChart(np.array([float(p[0])]))


@dataclass
class Collector:
    """A recorder in the run's process: every item it is given, with its start time."""

    context: Any
    items: list[tuple[float, Any]] = field(default_factory=list)
    closed: bool = False

    def record(self, item: Any, t0: float) -> None:
        self.items.append((t0, item))

    def close(self) -> None:
        self.closed = True


@dataclass(frozen=True)
class DampedTable:
    """``[tracking]`` keys of ``law = "damped"``."""

    damping: float = key(1e-3, gt=0, le=1.0, doc="damped law: λ [m/rad]")


@dataclass(frozen=True)
class Damped:
    """Damped least squares: θ̇ = J_Gᵀ (J_G J_Gᵀ + λ² I)⁻¹ ẋ_d."""

    damping: float
    name: str = "damped"
    Table: ClassVar[type] = DampedTable

    @classmethod
    def build(cls, arm: Any, path: Any, start: np.ndarray, table: DampedTable | None) -> Damped:
        return cls((table or DampedTable()).damping)

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        square = j_g @ j_g.T + self.damping**2 * np.eye(len(j_g))
        return j_g.T @ np.linalg.solve(square, xdot)


@dataclass(frozen=True)
class Stepper:
    """The joints on the loop; θ0 by ``solve_ivp`` (RK45, tolerances 1e-12) on θ̇0 = g(θ)·θ̇."""

    arm: Any
    period: float
    samples_per_cycle: int

    @classmethod
    def build(cls, arm: Any, *, simulation: Any, conditions: Any, plant: Any = None) -> Stepper:
        return cls(arm, simulation.period, simulation.samples_per_cycle)

    def __call__(self, loop: PlaneLoop, base0: Any, cycles: int, name: str) -> Any:
        drive, base0 = LoopDrive(loop, self.period), np.asarray(base0, float)
        com = self.arm.kinematics(loop.start, base0).center_of_mass
        t = np.linspace(0.0, cycles * self.period, cycles * self.samples_per_cycle + 1)

        def turn(time: float, y: np.ndarray) -> np.ndarray:
            theta, rate = drive.at(time)
            return np.array([self.arm.connection(theta) @ rate])

        sol = solve_ivp(turn, (0.0, t[-1]), [base0[2]], method="RK45", rtol=1e-12, atol=1e-12, dense_output=True)

        def pose(times: np.ndarray) -> np.ndarray:
            theta, _ = drive(times)
            return self.arm.base_for_center_of_mass(theta, sol.sol(times)[0], com).T

        theta, rate = drive(t)
        base = pose(t).T
        base_rate = differentiate(pose, t, DIFFERENTIATION_STEP * self.period, (0.0, float(t[-1])))
        trajectory = sample_trajectory(self.arm, t, theta, rate, base=base, base_rate=base_rate)
        return cycles_of(
            name,
            loop,
            trajectory,
            cycles=cycles,
            period=self.period,
            samples_per_cycle=self.samples_per_cycle,
            evaluations=int(sol.nfev),
            integrator="stepper: solve_ivp RK45 on g·θ̇",
        )
