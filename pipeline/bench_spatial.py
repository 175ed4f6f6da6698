"""The spatial model's figures of ``python -m pipeline bench``: a loop's net rotation and its gradient batched
against Pinocchio one configuration at a time (the same Magnus product and curvature flux, side by side), and
the spatial search of ``experiments/spatial.toml``."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .loops.rotation import ROTATION_NODES, net_rotation_gradient
from .model.reference import spatial_by_pinocchio
from .model.spatial import SpatialArm
from .run.experiment import build, run_stages
from .run.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent


class PinocchioConnection:
    """A spatial arm's connection and curvature by Pinocchio's own path, one configuration at a time (𝒜 from
    ``computeCentroidalMap``, F from :func:`~pipeline.model.reference.spatial_by_pinocchio`'s derivatives of the
    loop's columns): the batched model's reference, as the net rotation asks for them (a loop's joints free, the
    others held at the start)."""

    def __init__(self, arm: SpatialArm, joints: Sequence[int] = (), start: ArrayLike = ()):
        self.arm, self.joints, self.start = arm, list(joints), np.asarray(start, float)

    def restricted(self, joints: Sequence[int], start: ArrayLike) -> PinocchioConnection:
        return PinocchioConnection(self.arm, joints, start)

    def _full(self, theta: np.ndarray) -> np.ndarray:
        flat = np.asarray(theta, float).reshape(-1, len(self.joints))
        full = np.tile(self.start, (len(flat), 1))
        full[:, self.joints] = flat
        return full

    def connection(self, theta: ArrayLike) -> np.ndarray:
        """𝒜's loop columns from ``computeCentroidalMap`` alone, per configuration: at the identity base the
        angular rows are [0, I_lock, L_θ], so 𝒜 = −I_lock⁻¹ L_θ (a 3 × 3 solve)."""
        lead, arm = np.shape(theta)[:-1], self.arm
        columns = arm.velocity_columns[self.joints]
        configurations = arm.configuration(self._full(np.asarray(theta)))
        out = np.empty((len(configurations), 3, len(self.joints)))
        for k, q in enumerate(configurations):
            a_g = pin.computeCentroidalMap(arm.model, arm.data, q)
            out[k] = -np.linalg.solve(a_g[3:6, 3:6], a_g[3:6, columns])
        return out.reshape(lead + (3, len(self.joints)))

    def turns(self, theta: np.ndarray, rates: np.ndarray) -> np.ndarray:
        return np.einsum("gij,gj->gi", self.connection(theta), rates)

    def turns_and_curvature(self, theta: np.ndarray, rates: np.ndarray, split: int) -> tuple[np.ndarray, np.ndarray]:
        turns = np.einsum("gij,gj->gi", self.connection(theta[:split]), rates)
        return turns, self.curvature_matrix(theta[split:])

    def curvature_matrix(self, theta: ArrayLike) -> np.ndarray:
        lead, m, j = np.shape(theta)[:-1], len(self.joints), self.joints
        batch = spatial_by_pinocchio(self.arm, self._full(np.asarray(theta)), jacobian=False, columns=j)
        assert batch.curvature is not None
        return batch.curvature[:, j][:, :, j].reshape(lead + (m, m, 3))


def side_by_side(first: Callable[[], object], second: Callable[[], object], repeat: int) -> tuple[float, float]:
    """The best wall times [s] of two functions, run alternately ``repeat`` times (a drift of the machine's speed
    touches both)."""
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(repeat):
        for fn, out in ((first, times[0]), (second, times[1])):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return min(times[0]), min(times[1])


def spatial_benchmarks(repeat: int) -> dict[str, Any]:
    """The net rotation and its gradient of spatial_reorient.toml's initial loop (three joints of the UR5 on a
    bus, at :data:`~pipeline.loops.rotation.ROTATION_NODES` Magnus steps) batched and one configuration at a
    time, side by side; the search stages of spatial.toml and spatial_reorient.toml."""
    spec = load_spec(ROOT / "experiments" / "spatial_reorient.toml")
    arm = SpatialArm(spec.urdf, spec.robot.end_effectors)
    loop = spec.initial_loop()
    family, p = loop.make_family(), np.asarray(loop.params, float)
    reference = PinocchioConnection(arm)
    batched = net_rotation_gradient(arm, family, p)
    by_pinocchio = net_rotation_gradient(reference, family, p)
    batched_s, pinocchio_s = side_by_side(
        lambda: net_rotation_gradient(arm, family, p), lambda: net_rotation_gradient(reference, family, p), repeat
    )
    assert batched.gradient is not None and by_pinocchio.gradient is not None
    difference = max(
        float(np.max(np.abs(batched.vector - by_pinocchio.vector))),
        float(np.max(np.abs(batched.gradient - by_pinocchio.gradient))),
    )
    out: dict[str, Any] = {
        "spatial_rotation_nodes": ROTATION_NODES,
        "spatial_rotation_gradient_ms": 1e3 * batched_s,
        "spatial_rotation_gradient_pinocchio_ms": 1e3 * pinocchio_s,
        "spatial_rotation_gradient_speedup": pinocchio_s / batched_s,
        "spatial_rotation_gradient_difference": difference,
    }
    print(
        f"spatial net rotation + gradient ({ROTATION_NODES} Magnus steps, a loop of {len(loop.joints)} of the UR5's "
        f"{arm.n} joints): batched {out['spatial_rotation_gradient_ms']:.1f} ms, Pinocchio one configuration at a "
        f"time {out['spatial_rotation_gradient_pinocchio_ms']:.1f} ms "
        f"({out['spatial_rotation_gradient_speedup']:.1f}×), "
        f"largest difference {difference:.1e}"
    )
    for name in ("spatial", "spatial_reorient"):
        res = build(load_spec(ROOT / "experiments" / f"{name}.toml"))
        start = time.perf_counter()
        run_stages(res, progress=lambda _: None, only=["search"])
        out[f"{name}_search_s"] = time.perf_counter() - start
        out[f"{name}_search_rotations"] = res.search.result.nfev
        print(f"spatial search ({name}.toml): {out[f'{name}_search_s']:.2f} s, {res.search.result.nfev} net rotations")
    return out
