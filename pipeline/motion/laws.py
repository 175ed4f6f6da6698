r"""Tracking laws: the joint rates that follow a workspace path.

A law maps the measured state to joint rates that realise the path's velocity ẋ_d,
:math:`J_G\dot\theta = \dot x_d`. For n = 2 that fixes θ̇; for n > 2 a law also chooses the
motion in the null space of J_G, :math:`N = I - J_G^{+}J_G`, and that choice decides whether the
motion repeats.

- :class:`Pseudoinverse` (Eq. 12, the note's): :math:`\dot\theta = J_G^{+}\dot x_d`, no null-space
  motion. The joints need not come back after a cycle, and the base drifts.
- :class:`~pipeline.motion.repetitive.Repetitive`: the null-space motion of a holonomic loop, with a
  cycle-to-cycle correction from the measured base attitude.

A law is an extension point (:data:`pipeline.registry.LAWS`, by ``tracking.law``): a class with a
``name``, its own ``[tracking]`` keys as a ``Table`` (a frozen dataclass of
:func:`pipeline.schema.key` fields; None for a law without any), a ``build`` classmethod and
:meth:`TrackingLaw.rates`. Two capabilities are optional, and :func:`~pipeline.stages.tracking.track`
asks for them: ``fast_rhs`` (the model's right-hand side on Python floats, where nothing but the law
moves the joints) and ``next_cycle`` (a law corrected from one cycle to the next, with its
``correction`` to report).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

if TYPE_CHECKING:
    from ..model.planar import PlanarArm
    from .workspace_paths import WorkspacePath

Reference = Callable[[float], tuple[np.ndarray, np.ndarray]]  #: t ↦ θ_r(t), θ̇_r(t) [rad, rad/s]


def resolved_rates(j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    r"""Joint rates :math:`J_G^{+}\dot x = J_G^T (J_G J_G^T)^{-1} \dot x` [rad/s] for one (m, n) task Jacobian.

    For one end effector :math:`J_G J_G^T` is 2×2 for every n and is inverted in closed form; a task of
    several end effectors' rows (m > 2) is solved by LAPACK.
    """
    if j_g.shape[0] != 2:
        return j_g.T @ np.linalg.solve(j_g @ j_g.T, xdot)
    (p, r), (_, s) = (j_g @ j_g.T).tolist()
    x, y = xdot.tolist()
    det = p * s - r * r
    return j_g.T @ np.array([(s * x - r * y) / det, (p * y - r * x) / det])


class TrackingLaw(Protocol):
    """Joint rates [rad/s] from the time [s], the measured joints θ [rad], J_G [m/rad] there and ẋ_d [m/s]."""

    @property
    def name(self) -> str: ...

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray: ...


class LawType(Protocol):
    """A law as the registry holds it: its own ``[tracking]`` keys and how it is built for a path."""

    Table: type | None  #: the frozen dataclass of its keys, None for a law without any

    def build(self, arm: PlanarArm, path: WorkspacePath, start: np.ndarray, table: Any) -> TrackingLaw:
        """The law for tracking ``path`` from joints ``start`` [rad] with ``table`` (its keys; None: the defaults)."""
        ...


@dataclass(frozen=True)
class CycleEnd:
    """What a law corrected cycle to cycle learns at the end of a cycle
    (:meth:`~pipeline.motion.repetitive.Repetitive.next_cycle`)."""

    index: int  #: the cycle just run, 0-based
    cycles: int  #: the cycles of the whole tracking
    first: np.ndarray  #: (θ0, θ) at the start of the first cycle [rad]
    start: np.ndarray  #: (θ0, θ) at the start of this one
    end: np.ndarray  #: (θ0, θ) at its end
    rows: list[int]  #: the task's rows of J_G
    motion: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]  #: τ (M,) ↦ θ, θ̇ (M, n) along this cycle
    model_turn: Callable[[Any, np.ndarray], float]  #: (law, state) ↦ the model's base turn over one cycle [rad]


@dataclass(frozen=True)
class Pseudoinverse:
    r""":math:`\dot\theta = J_G^{+}\dot x_d` (Eq. 12)."""

    name: str = "pseudoinverse"
    Table: ClassVar[type | None] = None

    @classmethod
    def build(cls, arm: PlanarArm, path: WorkspacePath, start: np.ndarray, table: Any) -> Pseudoinverse:
        return cls()

    def rates(self, t: float, theta: np.ndarray, j_g: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        return resolved_rates(j_g, xdot)

    def fast_rhs(
        self, arm: PlanarArm, path: WorkspacePath, end_effector: int
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        """:func:`pseudoinverse_rhs`: the model's right-hand side on Python floats."""
        return pseudoinverse_rhs(arm, path, end_effector)


def pseudoinverse_rhs(
    arm: PlanarArm, path: WorkspacePath, end_effector: int = 0
) -> Callable[[float, np.ndarray], np.ndarray]:
    r"""d/dt (θ0, θ) under Eq. (12) on the model, on Python floats: :math:`\dot\theta = J_G^T (J_G J_G^T)^{-1}
    \dot x_d`, :math:`\dot\theta_0 = g\cdot\dot\theta` (the same numbers as the general right-hand side with
    :class:`~pipeline.motion.laws.Pseudoinverse`, without its arrays), J_G the rows of end effector
    ``end_effector`` (an index)."""

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        theta0, *theta = y.tolist()
        g, _, _, jacobian = arm.rows_at(theta, theta0)
        jx, jy = jacobian[2 * end_effector], jacobian[2 * end_effector + 1]
        vx, vy = path.velocity(t)
        p = r = s = 0.0
        for a, b in zip(jx, jy):
            p += a * a
            r += a * b
            s += b * b
        det = p * s - r * r
        lx, ly = (s * vx - r * vy) / det, (p * vy - r * vx) / det
        rate = [a * lx + b * ly for a, b in zip(jx, jy)]
        return np.array([sum(gi * ri for gi, ri in zip(g, rate)), *rate])

    return rhs


__all__ = ["CycleEnd", "LawType", "Pseudoinverse", "TrackingLaw", "pseudoinverse_rhs", "resolved_rates"]
