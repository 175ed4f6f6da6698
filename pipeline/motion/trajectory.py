r"""A sampled motion of the whole system, and rates by differentiation.

Both stages that move the arm (cycle simulation and workspace tracking) return their motion
as a :class:`Trajectory`: every sample carries the joint angles, the base pose, their rates,
the end effector, the system CoM, the body-frame poses (for drawing) and the total momentum.

The momentum is a check, so it must not be computed from the equations that were integrated:
the rates that enter it are derivatives of the *integrated* motion (:func:`differentiate`, a
fourth-order central difference of the integrator's dense output), and Pinocchio's
``computeCentroidalMomentum`` turns them into momentum. If the right-hand side were wrong, the
integrated motion would not conserve momentum and the check would say so.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..model.arm import Arm
from ..results.trajectory import Trajectory

DIFFERENTIATION_STEP = 1e-3  #: step of :func:`differentiate` as a fraction of a cycle


def differentiate(
    fn: Callable[[np.ndarray], np.ndarray], t: np.ndarray, h: float, span: tuple[float, float] | None = None
) -> np.ndarray:
    r"""d/dt of a smooth ``fn`` (vectorized, (T,) ↦ (d, T)) at t, as (T, d), error O(h⁴).

    Central five-point stencil :math:`(-f(t+2h) + 8f(t+h) - 8f(t-h) + f(t-2h)) / 12h`; within
    2h of an end of ``span`` (where ``fn`` is defined) the one-sided five-point stencil
    :math:`(25f(t) - 48f(t-d) + 36f(t-2d) - 16f(t-3d) + 3f(t-4d)) / 12d` with d = ±h.
    """
    t = np.asarray(t, float)
    lo, hi = span if span is not None else (-np.inf, np.inf)
    # offsets (in units of h) and weights (× 1/12h) of each sample's stencil
    central = (np.array([2.0, 1.0, -1.0, -2.0]), np.array([-1.0, 8.0, -8.0, 1.0]))
    one_sided = (np.arange(5.0), np.array([-25.0, 48.0, -36.0, 16.0, -3.0]))  # forward; backward: negated
    offsets = np.zeros((len(t), 5))
    weights = np.zeros((len(t), 5))
    fwd, bwd = t - 2 * h < lo, t + 2 * h > hi
    mid = ~(fwd | bwd)
    offsets[mid, :4], weights[mid, :4] = central
    offsets[fwd & ~bwd], weights[fwd & ~bwd] = one_sided
    offsets[bwd], weights[bwd] = -one_sided[0], -one_sided[1]
    values = np.asarray(fn((t[:, None] + h * offsets).ravel()))  # one call: (d, T·5)
    values = values.reshape(values.shape[0], len(t), 5)
    return np.einsum("dts,ts->td", values, weights) / (12 * h)


RATE_TOLERANCE = 1e-6  #: relative change of a rate at a tenth of the step above which the step is too coarse
SMALLEST_STEP = 1e-6  #: the finest step :func:`converged_rates` tries, as a fraction of the first


def converged_rates(
    fn: Callable[[np.ndarray], np.ndarray], t: np.ndarray, h: float, span: tuple[float, float] | None = None
) -> np.ndarray:
    r""":func:`differentiate` at step h, and a tenth of it wherever the two disagree by more than
    :data:`RATE_TOLERANCE` relative (|Δ| > tol · max(1, |ḟ|)): again a tenth there, down to
    :data:`SMALLEST_STEP` · h. The stencil's error is O(h⁴ f⁽⁵⁾): where the motion's own time
    scale shrinks toward h (the joint rates grow as J_G's margin falls near a singularity stop) the
    step must shrink with it; elsewhere the rates are those of step h."""
    rates = differentiate(fn, t, h, span)
    idx = np.arange(len(t))
    step = h
    while idx.size and step > SMALLEST_STEP * h * 1.0001:
        step /= 10
        finer = differentiate(fn, t[idx], step, span)
        coarse = rates[idx]
        moved = np.linalg.norm(finer - coarse, axis=1) > RATE_TOLERANCE * np.maximum(1.0, np.linalg.norm(finer, axis=1))
        rates[idx[moved]] = finer[moved]
        idx = idx[moved]
    return rates


def sample_trajectory(
    arm: Arm,
    t: ArrayLike,
    theta: ArrayLike,
    theta_rate: ArrayLike,
    *,
    base: ArrayLike,
    base_rate: ArrayLike,
    angular_momentum: ArrayLike = 0.0,
) -> Trajectory:
    """Fill in the poses and the momentum of sampled states and their rates: joint angles and rates (T, n),
    the base's poses and rates in the model's terms (:meth:`~pipeline.model.arm.Arm.poses`,
    :meth:`~pipeline.model.arm.Arm.base_twist`); ``angular_momentum``: the L0 [kg·m²/s] about the CoM the
    motion keeps (a number: about z; or a 3-vector)."""
    theta, base = np.asarray(theta, float), np.asarray(base, float)
    theta_rate, base_rate = np.asarray(theta_rate, float), np.asarray(base_rate, float)
    poses = arm.poses(theta, base)
    kept = np.zeros(6)
    spin = np.asarray(angular_momentum, float)
    kept[3:] = spin if spin.ndim else (0.0, 0.0, float(spin))
    return Trajectory(
        t=np.asarray(t, float),
        theta=theta,
        theta_rate=theta_rate,
        base_position=poses.base_position,
        base_attitude=poses.base_attitude,
        base_velocity=arm.base_twist(base, base_rate),
        end_effectors=poses.end_effectors,
        center_of_mass=poses.center_of_mass,
        frames=poses.frames,
        momentum=arm.momentum(theta, base, base_rate, theta_rate),
        kept_momentum=kept,
        base_angle=base[:, 2].copy() if arm.kind == "planar" else None,
    )
