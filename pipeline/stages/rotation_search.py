r"""Loop search for a spatial arm: loops whose net rotation is the target rotation R*.

The residual of a loop p is the rotation vector :math:`r(p) = \log(R^{*T} R_{net}(p))` [rad]
(:mod:`pipeline.loops.rotation`), zero where the loop turns the base by exactly R* (the identity: a loop
that brings the base back). The search moves on the family's chart x (the loop's size kept, so it cannot
shrink to the trivial loop), with the exact Jacobian :math:`\partial r/\partial x = J_{log}(r)\,\eta\,
(dp/dx)` (η the holonomy's gradient, J_log Pinocchio's ``Jlog3``).

Equations. The net rotation can change only about the axes the loop's joints turn the base about and
their brackets: the span of the connection's columns and of the curvature's values over the loop
(:func:`attitude_span`): three axes for a spatial arm, one (z) for a planar arm in the 3-D model. Its
dimension e is the number of equations; the family's free parameters at its size (the rank of dp/dx)
must be at least e.

Gauss–Newton toward the nearest loop. Each step solves the linearized equations for the point nearest
the initial loop's x₀, :math:`x \leftarrow x_0 + J^+\,(J(x - x_0) - r)` with the minimum-norm
pseudoinverse, so that the loop moves as little as possible from the spec's loop (its fixed point: r = 0
with x − x₀ normal to the solution set); a step that does not lower |r| is halved (Levenberg–Marquardt's
safeguard). It stops at |r| ≤ ``search.tolerance``.

With exactly one free parameter more than equations the solutions form a curve: it is traced from the
root both ways (pseudo-arclength predictor, minimum-norm Newton corrector) and the selection chooses on it
as the planar search does (nearest safe loop, moved to the safe edge; or the safest). Otherwise the
root is the nearest solution and is selected as it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..loops.rotation import ROTATION_NODES, loop_joints, net_rotation_gradient
from ..model.spatial import SpatialArm
from ..model.spatial_clearance import loop_clearances, point_clearance
from ..results.rotation_search import (
    RotationCurve,
    RotationCurvePoint,
    RotationIterates,
    RotationSearchResult,
    RotationSelection,
    SpatialLoopCheck,
)
from ..settings import SearchSettings

RANK_TOLERANCE = 1e-9  #: relative singular value below which a direction counts as absent
SPAN_SAMPLES = 32  #: loop samples of the attitude span
STEP = (0.002, 0.02, 0.08)  #: continuation step in chart coordinates: smallest, first, largest
MAX_POINTS = 60  #: traced loops per direction
MAX_TURN = 0.3  #: rad, the largest turn of the tangent per step
CORRECTOR_STEPS = 8
BISECTIONS = 12  #: halvings toward the safe edge
EDGE_SLACK = 1e-6  #: the safe end keeps this much more than the margin, relative


def attitude_span(arm: SpatialArm, loop: Any, samples: int = SPAN_SAMPLES) -> np.ndarray:
    """An orthonormal basis (3, e) of the axes the loop's joints turn the base about: the span of 𝒜's
    columns of those joints and of their curvature F_ij over ``samples`` samples of the loop."""
    theta = loop.points(np.arange(samples) / samples)
    joints = list(loop_joints(loop))
    batch = arm.evaluate(theta, curvature=True)
    assert batch.curvature is not None
    at = batch.connection[:, :, joints].transpose(0, 2, 1)  # (S, m, 3)
    f = batch.curvature[:, joints][:, :, joints]  # (S, m, m, 3)
    vectors = np.concatenate([at.reshape(-1, 3), f.reshape(-1, 3)])
    _, s, vt = np.linalg.svd(vectors, full_matrices=False)
    rank = int(np.sum(s > RANK_TOLERANCE * max(s[0], 1e-300)))
    return vt[:rank].T


def free_parameters(chart: Any, x: np.ndarray) -> int:
    """The family's free parameters at the chart point x: the rank of dp/dx."""
    s = np.linalg.svd(chart.jacobian(x), compute_uv=False)
    return int(np.sum(s > RANK_TOLERANCE * s[0]))


class RotationObjective:
    """The residual log(R*ᵀ R_net) on a chart x ↦ loop, its Jacobian in the span's basis, the count."""

    def __init__(self, arm: SpatialArm, family: Any, chart: Any, *, target: np.ndarray, basis: np.ndarray):
        self.arm, self.family, self.chart, self.basis = arm, family, chart, basis
        self.target = np.asarray(target, float)
        self.target_matrix = pin.exp3(self.target)
        self.nodes = ROTATION_NODES
        self.nfev = 0
        self.iterates = RotationIterates()

    def evaluate(self, x: np.ndarray, *, record: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """r(x) (3,), ∂(Bᵀr)/∂x (e, m) and R_net's rotation vector (3,) [rad]."""
        p = self.chart.params(x)
        net = net_rotation_gradient(self.arm, self.family, p, self.nodes)
        assert net.gradient is not None
        residual = np.asarray(pin.log3(self.target_matrix.T @ net.matrix), float).copy()
        jacobian = np.asarray(pin.Jlog3(self.target_matrix.T @ net.matrix)) @ net.gradient @ self.chart.jacobian(x)
        self.nfev += 1
        if record:
            self.iterates.add(p, net.vector, float(np.linalg.norm(residual)), self.nfev)
        return residual, self.basis.T @ jacobian, net.vector


@dataclass
class Root:
    """Where Gauss–Newton stopped."""

    x: np.ndarray
    residual: np.ndarray
    rotation: np.ndarray
    iterations: int
    success: bool
    message: str


def _minimum_norm(jacobian: np.ndarray) -> np.ndarray | None:
    """J⁺ (m, e) of J (e, m), its singular values below :data:`RANK_TOLERANCE` of the largest dropped (the
    minimum-norm least-squares solution where J loses rank: a symmetric loop's); None where J vanishes."""
    s = np.linalg.svd(jacobian, compute_uv=False)
    if s[0] == 0 or not np.isfinite(s[0]):
        return None
    return np.linalg.pinv(jacobian, rcond=RANK_TOLERANCE)


def _rank(jacobian: np.ndarray) -> str:
    """The Jacobian's rank in words, for a message."""
    s = np.linalg.svd(jacobian, compute_uv=False)
    rank = int(np.sum(s > RANK_TOLERANCE * max(s[0], 1e-300)))
    return f"the Jacobian has rank {rank} of {len(jacobian)}"


def _lower(
    z: RotationObjective, x: np.ndarray, size: float, steps: list[tuple[np.ndarray, int]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The first of ``steps`` (each tried at most its count of halvings) that lowers |r| below ``size``:
    (x, r, its Jacobian, its rotation), or None."""
    for step, halvings in steps:
        for _ in range(halvings):
            trial = x + step
            if z.chart.valid(trial):
                r, jac, rot = z.evaluate(trial)
                if np.linalg.norm(r) < size:
                    return trial, r, jac, rot
            step = 0.5 * step
    return None


def gauss_newton(z: RotationObjective, settings: SearchSettings) -> Root:
    """Gauss–Newton toward the nearest solution from the chart's x₀ (module doc)."""
    x0 = z.chart.x0.copy()
    x, cap = x0.copy(), settings.iteration_cap
    r, jac, rot = z.evaluate(x)
    for iteration in range(cap + 1):
        size = float(np.linalg.norm(r))
        if size <= settings.tolerance:
            return Root(
                x, r, rot, iteration, True, f"|log R*ᵀR_net| ≤ {settings.tolerance:g} rad after {iteration} steps"
            )
        if iteration == cap:
            break
        inverse = _minimum_norm(jac)
        if inverse is None:
            return Root(x, r, rot, iteration, False, "the net rotation's Jacobian vanishes: no step reaches the target")
        nearest = x0 + inverse @ (jac @ (x - x0) - z.basis.T @ r) - x
        plain = -inverse @ (z.basis.T @ r)  # Gauss–Newton's own step, where the nearest one does not lower |r|
        got = _lower(z, x, size, [(nearest, 3), (plain, 7)])
        if got is None:
            message = f"no step lowers |log R*ᵀR_net| = {size:.3e} rad ({_rank(jac)})"
            return Root(x, r, rot, iteration, False, message)
        x, r, jac, rot = got
    size = float(np.linalg.norm(r))
    return Root(x, r, rot, cap, False, f"no convergence in {cap} steps (|log R*ᵀR_net| = {size:.3e} rad)")


def correct(z: RotationObjective, x: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """x moved onto the solution set by minimum-norm Newton steps: (x, its Jacobian, its rotation), or None."""
    for _ in range(CORRECTOR_STEPS):
        if not z.chart.valid(x):
            return None
        r, jac, rot = z.evaluate(x, record=False)
        if np.linalg.norm(r) <= tolerance:
            return x, jac, rot
        inverse = _minimum_norm(jac)
        if inverse is None:
            return None
        x = x - inverse @ (z.basis.T @ r)
    return None


def _tangent(z: RotationObjective, x: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """The unit tangent of the solution curve at x: orthogonal to the rows of J and to the chart's trivial
    directions (those dp/dx sends to zero)."""
    _, s, vt = np.linalg.svd(z.chart.jacobian(x))
    trivial = vt[int(np.sum(s > RANK_TOLERANCE * s[0])) :]
    _, _, vt = np.linalg.svd(np.vstack([jac, trivial]))
    return vt[-1]


def trace(z: RotationObjective, root: Root, settings: SearchSettings) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The solution curve through the root, both ways: chart points and their net rotations, in order."""
    _, jac, _ = z.evaluate(root.x, record=False)
    sides = []
    for sense in (1.0, -1.0):
        x, t, h = root.x, sense * _tangent(z, root.x, jac), STEP[1]
        xs: list[np.ndarray] = []
        rots: list[np.ndarray] = []
        while len(xs) < MAX_POINTS and h >= STEP[0]:
            got = correct(z, x + h * t, settings.tolerance)
            if got is None:
                h *= 0.5
                continue
            new_t = _tangent(z, got[0], got[1])
            new_t = new_t if new_t @ t >= 0 else -new_t
            if math.acos(min(1.0, float(new_t @ t))) > MAX_TURN:
                h *= 0.5
                continue
            x, t, h = got[0], new_t, min(1.5 * h, STEP[2])
            xs.append(x)
            rots.append(got[2])
            if len(xs) > 3 and np.linalg.norm(x - root.x) < h:  # the branch closed on itself
                break
            if not z.arm.within_limits(z.family.loop(z.chart.params(x)).points(np.linspace(0, 1, 64))):
                break
        sides.append((xs, rots))
    (ahead, ahead_r), (back, back_r) = sides
    return back[::-1] + [root.x] + ahead, back_r[::-1] + [root.rotation] + ahead_r


def checks(arm: SpatialArm, loops: Sequence[Any]) -> list[SpatialLoopCheck]:
    """:class:`SpatialLoopCheck` of loops, one batched model call."""
    got = loop_clearances(arm, loops)
    return [
        SpatialLoopCheck(float(m), bool(c), float(d), bool(inside))
        for m, c, d, inside in zip(got.margin, got.crosses, got.clearance, got.within_limits)
    ]


@dataclass(frozen=True)
class Problem:
    """A spatial search's objective, its equations and its free parameters (known before any step)."""

    objective: RotationObjective
    equations: int
    parameters: int


def problem(arm: SpatialArm, initial: Any, settings: SearchSettings, *, target: Sequence[float]) -> Problem:
    """The objective of ``initial``'s family on its chart, with the span's basis; raises ValueError where
    the family has fewer free parameters than the net rotation has equations."""
    family = initial.make_family()
    chart = family.chart(np.asarray(initial.params, float), settings.metric)
    basis = attitude_span(arm, initial)
    equations, parameters = basis.shape[1], free_parameters(chart, chart.x0)
    if equations == 0:
        raise ValueError("the loop's joints do not turn the base at all: every loop of them brings it back")
    if parameters < equations:
        raise ValueError(
            f"the {initial.family} loop has {parameters} free parameters at its size, fewer than the {equations} "
            'equations of its net rotation (the axes its joints turn the base about): use family = "fourier" '
            "with more joints (loop.joints) or harmonics"
        )
    return Problem(
        RotationObjective(arm, family, chart, target=np.asarray(target, float), basis=basis), equations, parameters
    )


def search_rotation(
    arm: SpatialArm, initial: Any, settings: SearchSettings, *, target: Sequence[float], joint_names: tuple[str, ...]
) -> tuple[RotationSearchResult, Problem, Root]:
    """The first root from ``initial`` (module doc), its result, the problem and the root."""
    prob = problem(arm, initial, settings, target=target)
    z = prob.objective
    root = gauss_newton(z, settings)
    loop = z.family.loop(z.chart.params(root.x))
    first, last = checks(arm, [initial, loop])
    result = RotationSearchResult(
        method="gauss-newton",
        success=root.success,
        message=root.message,
        initial_loop=initial,
        loop=loop,
        target=z.target,
        initial_rotation=z.iterates.rotation[0],
        rotation=root.rotation,
        residual=float(np.linalg.norm(root.residual)),
        nit=root.iterations,
        nfev=z.nfev,
        tolerance=settings.tolerance,
        equations=prob.equations,
        parameters=prob.parameters,
        initial_check=first,
        check=last,
        iterates=z.iterates,
        parameter_names=tuple(getattr(initial, "parameter_names", ())),
        joint_names=joint_names,
    )
    return result, prob, root


def trace_curve(arm: SpatialArm, prob: Problem, root: Root, settings: SearchSettings) -> RotationCurve | None:
    """The traced solution curve where the loop has one free parameter more than equations (else None)."""
    if not root.success or prob.parameters != prob.equations + 1:
        return None
    z = prob.objective
    before = z.nfev
    xs, rotations = trace(z, root, settings)
    loops = [z.family.loop(z.chart.params(x)) for x in xs]
    points = [
        RotationCurvePoint(x, z.chart.params(x), rot, check, 0)
        for x, rot, check in zip(xs, rotations, checks(arm, loops))
    ]
    return RotationCurve([points], z.nfev - before)


def _safe(check: SpatialLoopCheck, settings: SearchSettings) -> bool:
    return check.within_limits and check.clearance >= settings.min_clearance


def _usable(check: SpatialLoopCheck) -> bool:
    return check.within_limits and check.clearance > 0


def _to_safe_edge(z: RotationObjective, good: np.ndarray, bad: np.ndarray, settings: SearchSettings) -> np.ndarray:
    """The point of the solution set between a safe ``good`` and an unsafe ``bad`` where the clearance crosses
    the margin (:data:`BISECTIONS` halvings)."""
    for _ in range(BISECTIONS):
        got = correct(z, 0.5 * (good + bad), settings.tolerance)
        if got is None:
            break
        check = checks(z.arm, [z.family.loop(z.chart.params(got[0]))])[0]
        keeps = check.within_limits and check.clearance >= settings.min_clearance * (1 + EDGE_SLACK)
        good, bad = (got[0], bad) if keeps else (good, got[0])
    return good


def select_rotation(
    prob: Problem,
    found: tuple[RotationSearchResult, Root],
    curve: RotationCurve | None,
    settings: SearchSettings,
    *,
    start: float,
) -> RotationSelection:
    """``settings.select``'s loop on the traced curve (or the root, where there is none): its outcome (safe,
    below_margin, no_root, singular), as the planar selection (:mod:`pipeline.stages.selection`)."""
    result, root = found
    made: dict[str, Any] = dict(start_clearance=start, min_clearance=settings.min_clearance)
    if not result.success:
        outcome = "no_root"
        return RotationSelection(
            settings.select, outcome, result.message, result.loop, result.rotation, result.check, **made
        )
    z = prob.objective
    branch = (
        curve.branches[0]
        if curve is not None
        else [RotationCurvePoint(root.x, result.loop.params, result.rotation, result.check, 0)]
    )
    usable = [p for p in branch if _usable(p.check)]
    if not usable:
        message = "every loop found meets the singular set or leaves the joint limits"
        return RotationSelection(
            settings.select, "singular", message, result.loop, result.rotation, result.check, **made
        )
    # without a traced curve the root is the loop the minimum-norm steps reach: the nearest, or only the first
    mode = settings.select if curve is not None else ("nearest" if settings.select == "nearest" else "first")
    good = [p for p in usable if _safe(p.check, settings)]
    x, message = _choice(z, branch, good, usable, mode=mode, settings=settings)
    got = correct(z, x, settings.tolerance)
    rotation = got[2] if got is not None else result.rotation
    loop = z.family.loop(z.chart.params(x))
    check = checks(z.arm, [loop])[0]
    outcome = "safe" if _safe(check, settings) else ("below_margin" if _usable(check) else "singular")
    return RotationSelection(mode, outcome, message, loop, rotation, check, **made)


def _choice(
    z: RotationObjective,
    branch: list[RotationCurvePoint],
    good: list[RotationCurvePoint],
    usable: list[RotationCurvePoint],
    *,
    mode: str,
    settings: SearchSettings,
) -> tuple[np.ndarray, str]:
    """The chosen chart point and its description: the safest usable loop, or the safe loop nearest the
    initial one moved to the safe edge where an unsafe neighbour lies nearer."""
    x0 = z.chart.x0
    if mode == "safest" or not good:
        return max(usable, key=lambda p: p.clearance).x, "the clearest loop found"
    nearest = min(good, key=lambda p: float(np.linalg.norm(p.x - x0)))
    k = next(i for i, p in enumerate(branch) if p is nearest)
    x = nearest.x
    for j in (k - 1, k + 1):
        nearer = 0 <= j < len(branch) and np.linalg.norm(branch[j].x - x0) < np.linalg.norm(nearest.x - x0)
        if nearer and not _safe(branch[j].check, settings):
            x = _to_safe_edge(z, nearest.x, branch[j].x.copy(), settings)
    if len(branch) == 1:
        word = "the loop nearest the initial one (minimum-norm steps)" if mode == "nearest" else "the first root"
        return x, word
    return x, f"the loop nearest the initial one with clearance ≥ {settings.min_clearance:g} rad"


def start_clearance(arm: SpatialArm, initial: Any) -> float:
    """The start configuration's distance [rad] from the singular set, in the loop's joints."""
    return point_clearance(arm, np.asarray(initial.start, float), loop_joints(initial))
