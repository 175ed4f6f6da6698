r"""The base's net turn per cycle with angular momentum: the geometric phase plus the dynamic one.

With angular momentum L0 [kg·m²/s] about the system CoM (the linear momentum zero), the base turns
by θ̇0 = g(θ)·θ̇ + L0 / I(θ), with I(θ) the locked inertia about the CoM
(:meth:`~pipeline.model.planar.PlanarArm.locked_inertia`). Over one cycle of a loop driven by
the timing law s(τ) (period T, τ = t/T) the base turns by

.. math:: \Delta\theta_0 = \zeta + L_0 \int_0^T \frac{dt}{I(\theta(t))}
          = \zeta + L_0\,T \int_0^1 \frac{d\tau}{I(\theta_{loop}(s(\tau)))} ,

which depends on the timing, not only on the path. The second integral is periodic and smooth
in τ: the trapezoid rule on :data:`NODES` nodes converges exponentially. Its gradient in the
family's parameters is exact but for ∇I, by central differences (step :data:`FD_STEP`):
:math:`\partial_p \int d\tau / I = -\int (\nabla I\cdot\partial\theta/\partial p) / I^2\,d\tau`.
With L0 = 0 every caller takes the plain ζ path, unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.planar import PlanarArm
from ..settings import Conditions
from .family import LoopFamily, PlaneLoop
from .timing import timing_law
from .zeta import LINE_NODES, zeta_gradient, zeta_line

NODES = 64  #: trapezoid nodes in τ of the dynamic part
FD_STEP = 1e-6  #: rad, central-difference step of ∇I


@dataclass(frozen=True)
class NetTurn:
    """The dynamic part L0 ∫ dt / I of a cycle's turn, for loops run with ``period`` [s]."""

    arm: PlanarArm
    momentum: float  #: L0, kg·m²/s
    period: float  #: T, s

    @classmethod
    def of(cls, arm: PlanarArm, conditions: Conditions) -> NetTurn | None:
        """The dynamic part of the turn of loops run in ``conditions`` (None at zero angular momentum)."""
        return cls(arm, conditions.momentum, conditions.period) if conditions.momentum else None

    @property
    def nodes_sigma(self) -> np.ndarray:
        """The loop parameter s(τ) at the :data:`NODES` equally spaced times τ of the quadrature."""
        return timing_law(np.arange(NODES) / NODES)[0]

    def dynamic(self, loop: PlaneLoop) -> float:
        """L0 T ∫₀¹ dτ / I(θ(s(τ))) [rad] for one loop."""
        return float(self.dynamic_of(loop.points(self.nodes_sigma)[None])[0])

    def dynamic_of(self, theta: np.ndarray) -> np.ndarray:
        """The dynamic part (M,) [rad] of loops sampled at the timing law's nodes, θ (M, NODES, n)."""
        inverse = 1.0 / self.arm.locked_inertia(theta)
        return self.momentum * self.period * np.mean(inverse, axis=-1)

    def gradient(self, family: LoopFamily, p: np.ndarray) -> np.ndarray:
        """∂/∂p (k,) of :meth:`dynamic` at the family's parameters p."""
        return self.value_and_gradient(family, p)[1]

    def value_and_gradient(self, family: LoopFamily, p: np.ndarray) -> tuple[float, np.ndarray]:
        """:meth:`dynamic` of ``family.loop(p)`` [rad] and its gradient (k,), from one set of samples."""
        sigma = self.nodes_sigma
        loop = family.loop(p)
        theta = loop.points(sigma)  # (N, n)
        steps = np.zeros((2, theta.shape[-1]))
        steps[0, loop.plane[0]] = steps[1, loop.plane[1]] = FD_STEP
        up = self.arm.locked_inertia(theta[:, None, :] + steps)  # (N, 2): the loop's plane
        down = self.arm.locked_inertia(theta[:, None, :] - steps)
        grad_i = (up - down) / (2 * FD_STEP)  # ∂I/∂(θ_p, θ_q) (N, 2)
        inertia = self.arm.locked_inertia(theta)
        dtheta = family.parameter_derivatives(p, sigma)  # (k, N, 2) in the plane
        scale = self.momentum * self.period
        value = float(scale * np.mean(1.0 / inertia))
        return value, -scale * np.mean(np.einsum("tj,ktj->kt", grad_i, dtheta) / inertia**2, axis=-1)


def net_zeta(
    arm: PlanarArm, loop: PlaneLoop, turn: NetTurn | None, nodes: int = LINE_NODES, *, adapt: bool = False
) -> float:
    """The base's turn per cycle [rad]: ζ by the line integral (``nodes`` nodes, doubled until
    converged with ``adapt``: :func:`~pipeline.loops.zeta.zeta_line`), plus with angular momentum
    (``turn``) its dynamic part; ζ alone without."""
    zeta = zeta_line(arm, loop, nodes, adapt=adapt)
    return zeta if turn is None else zeta + turn.dynamic(loop)


def net_zeta_gradient(
    arm: PlanarArm, family: LoopFamily, p: np.ndarray, turn: NetTurn | None, *, nodes: int = LINE_NODES
) -> tuple[float, np.ndarray]:
    """:func:`net_zeta` of ``family.loop(p)`` and its gradient in p (k,): ζ's exact boundary-flux
    gradient (:func:`~pipeline.loops.zeta.zeta_gradient`), plus the dynamic part's."""
    zg = zeta_gradient(arm, family, p, nodes)
    if turn is None:
        return zg.zeta, zg.gradient
    dynamic, gradient = turn.value_and_gradient(family, p)
    return zg.zeta + dynamic, zg.gradient + gradient
