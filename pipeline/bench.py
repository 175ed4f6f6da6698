"""``python -m pipeline bench``: speed and memory, measured side by side in one run.

Each figure is the best of a few repetitions (``time.perf_counter``); ratios are taken between
figures measured here, in the same process, never against stored numbers. The whole paper run
is timed as a separate process (wall time, and peak RSS from ``resource``).
"""

from __future__ import annotations

import contextlib
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import plane_tables
from .bench_spatial import side_by_side, spatial_benchmarks
from .loops import FAMILIES, TRACED_SETS
from .loops.ellipse_set import REFINE_ITERATIONS, REFINE_NODES, ZetaSet, wrap
from .loops.family import PlaneLoop
from .loops.zeta import zeta_line, zeta_surface
from .model.planar import PlanarArm
from .model.reference import centroidal_by_pinocchio, kinematics_by_pinocchio
from .records.base import MotionRecord
from .records.mcap import McapRecorder
from .records.rerun import RerunRecorder
from .records.transport import receive, send
from .results.search import LoopSearchResult
from .run.experiment import build, run_stages
from .run.spec import load_spec, parse_spec
from .run.stage_runs import stage_tracking
from .settings import Conditions, SearchSettings, SimulationSettings
from .stages import tracking as tracking_module
from .stages.dynamics import MujocoEngine
from .stages.search import search_loop
from .stages.simulation import simulate_cycles
from .stages.spatial_simulation import base_pose
from .sweep.batch import run_batch
from .sweep.engine import MAX_BATCH, run_sweep
from .sweep.task import task_arm

ROOT = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    """CPU seconds (user + system) of every child process ended and waited for so far."""
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def _best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _zeta_nodes(arm: PlanarArm, loop: PlaneLoop) -> int:
    surface = zeta_surface(arm, loop, (48, 256))
    for n in (8, 12, 16, 24, 32, 48, 64, 96, 128, 256):
        if abs(zeta_line(arm, loop, n) - surface) <= 1e-12:
            return n
    return -1


def _chain_urdf(n: int, folder: Path) -> Path:
    links = [
        '<link name="base"><inertial><mass value="150"/>'
        '<inertia ixx="20" ixy="0" ixz="0" iyy="20" iyz="0" izz="40"/></inertial></link>'
    ]
    joints = []
    for i in range(1, n + 1):
        links.append(
            f'<link name="link{i}"><inertial><origin xyz="0.3 0 0"/><mass value="{12 / i}"/>'
            f'<inertia ixx="{0.25 / i}" ixy="0" ixz="0" iyy="{0.25 / i}" iyz="0" izz="{0.5 / i}"/></inertial></link>'
        )
        parent = "base" if i == 1 else f"link{i - 1}"
        joints.append(
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
            f'<origin xyz="0.6 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>'
        )
    joints.append(
        f'<joint name="ee" type="fixed"><parent link="link{n}"/><child link="end_effector"/>'
        f'<origin xyz="0.6 0 0"/></joint>'
    )
    path = folder / f"chain{n}.urdf"
    path.write_text(
        '<robot name="chain">' + "".join(links) + '<link name="end_effector"/>' + "".join(joints) + "</robot>"
    )
    return path


def _atlas_spec(folder: Path, count: int) -> Path:
    """experiments/atlas.toml on a count × count grid."""
    text = (ROOT / "experiments" / "atlas.toml").read_text()
    text = text.replace('"../robots/', f'"{ROOT / "robots"}/').replace(", 64]", f", {count}]")
    path = folder / f"atlas{count}.toml"
    path.write_text(text)
    return path


def _lookup(values: list) -> Callable[[float, np.ndarray], Any]:
    """A function of (t, y) that returns ``values`` one after the other."""
    it = iter(values)
    return lambda t, y: next(it)


def _event(fn: Callable[[float, np.ndarray], float], like: Any) -> Any:
    """``fn`` as a solve_ivp event, terminal and directed as ``like``."""
    fn.terminal, fn.direction = like.terminal, like.direction  # type: ignore[attr-defined]
    return fn


def refinement_rows(arm: PlanarArm, loop: PlaneLoop, repeat: int) -> dict:
    """The traced set's batched refinement of the scan's crossings (Anderson–Björck regula falsi, one batched model
    call per step) against scipy's elementwise root finder (``scipy.optimize.elementwise.find_root``,
    Chandrupatla's method) on the same brackets and residuals, to the same |ζ − target| tolerance."""
    from scipy.optimize.elementwise import find_root

    tracer = ZetaSet(arm, TRACED_SETS["ellipse"].member(loop), SearchSettings(trace="scan"))
    brackets = tracer.brackets(*tracer.scan())
    x0 = np.array([e[0] for e in brackets])
    dx = np.array([e[1] for e in brackets]) - x0

    def residual(t: np.ndarray, *edges: np.ndarray) -> np.ndarray:  # find_root passes the edges' (u0, φ0, du, dφ)
        u0, p0, du, dp = edges
        flat = np.stack([u0 + t * du, p0 + t * dp], -1).reshape(-1, 2)
        return tracer.residuals(flat, REFINE_NODES).reshape(t.shape)

    def by_scipy() -> Any:
        return find_root(
            residual,
            (np.zeros(len(x0)), np.ones(len(x0))),
            args=(x0[:, 0], x0[:, 1], dx[:, 0], dx[:, 1]),
            tolerances={"fatol": tracer.tol, "xatol": 0.0, "xrtol": 0.0},
            maxiter=REFINE_ITERATIONS,
        )

    own = tracer.refine_all(brackets)
    found = by_scipy()
    theirs = x0 + found.x[:, None] * dx
    ours = np.array([x for x, _ in own])
    theirs[:, 1] = [wrap(float(phi)) for phi in theirs[:, 1]]
    return {
        "refine_brackets": len(brackets),
        "refine_regula_falsi_ms": _best(lambda: tracer.refine_all(brackets), repeat) * 1e3,
        "refine_scipy_ms": _best(by_scipy, repeat) * 1e3,
        "refine_max_dx": float(np.max(np.abs(ours - theirs))) if len(ours) == len(theirs) else float("nan"),
    }


def tracking_floor(repeat: int) -> dict:
    """The paper's tracking stage against its integrator's own cost: the stage, the ``solve_ivp`` calls in
    it, and those calls replayed with every right-hand side and event value looked up from a first pass
    (the same values, so scipy takes the same steps, evaluates the same dense output and finds the same
    event: what remains is the integrator's floor)."""

    res = run_stages(build(load_spec(ROOT / "experiments" / "paper.toml")), None, lambda _: None, ("maps", "search"))
    real = tracking_module.solve_ivp
    calls: list[tuple] = []
    spent = [0.0]

    def recording(fun: Callable, span: tuple, y0: np.ndarray, events: Any, **kw: Any) -> Any:
        values: list = []
        marks: list = []

        def f(t: float, y: np.ndarray) -> np.ndarray:
            values.append(fun(t, y))
            return values[-1]

        def g(t: float, y: np.ndarray) -> float:
            marks.append(events(t, y))
            return marks[-1]

        start = time.perf_counter()
        sol = real(f, span, y0, events=_event(g, events), **kw)
        spent[0] += time.perf_counter() - start
        calls.append((span, y0, events, kw, values, marks, sol.nfev))
        return sol

    assert res.search is not None
    inputs = (res.spec, res.arm, res.search.loop)
    stage = _best(lambda: stage_tracking(*inputs), repeat)
    tracking_module.solve_ivp = recording
    try:
        stage_tracking(*inputs)
    finally:
        tracking_module.solve_ivp = real

    def replay() -> None:
        for span, y0, events, kw, values, marks, nfev in calls:
            fun, event = _lookup(values), _event(_lookup(marks), events)
            assert real(fun, span, y0, events=event, **kw).nfev == nfev  # the same steps

    return {
        "stage": stage,
        "integration": spent[0],
        "integrator_floor": _best(replay, repeat),
        "rhs_evaluations": sum(c[-1] for c in calls),
    }


def _max_rel_diff(a: Any, b: Any) -> float:
    """The largest relative difference between the numbers of two rows (JSON text parsed), inf where
    anything else differs (a key, a string, a type)."""
    if isinstance(a, str) and isinstance(b, str) and a[:1] in "[{" and b[:1] in "[{":
        with contextlib.suppress(ValueError):
            a, b = json.loads(a), json.loads(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return max((_max_rel_diff(a[k], b[k]) for k in a), default=0.0) if a.keys() == b.keys() else math.inf
    if isinstance(a, list) and isinstance(b, list):
        return max((_max_rel_diff(x, y) for x, y in zip(a, b)), default=0.0) if len(a) == len(b) else math.inf
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))
    return 0.0 if a == b else math.inf


def atlas_block_benchmarks(quick: bool) -> dict:
    """The atlas's tasks searched in blocks (:mod:`pipeline.sweep.block`) against one by one, on the
    same starts (one Dask batch: :data:`~pipeline.sweep.engine.MAX_BATCH`) in one process, best of runs
    taken in turn; the rows' largest relative difference; the block's peak of traced memory."""
    import tracemalloc

    atlas = ROOT / "experiments" / "atlas.toml"
    toml = atlas.read_text().split("[sweep]")[0].replace("../robots/", str(ROOT / "robots") + "/")
    count = 16 if quick else MAX_BATCH  # a Dask batch of the engine's (four blocks); 64 starts vary too much
    rng = np.random.default_rng(0)
    tasks = [
        (k, {"start.theta": [float(a), float(b)]}) for k, (a, b) in enumerate(rng.uniform(-np.pi, np.pi, (count, 2)))
    ]
    run_batch(toml, str(atlas), tasks[:2], ["search"])  # the arm, the imports and the plane's tables
    tables = _plane_tables_seconds(toml, str(atlas))
    blocks, alones = [], []
    for _ in range(2 if quick else 3):
        start = time.perf_counter()
        blocked = run_batch(toml, str(atlas), tasks, ["search"])
        blocks.append(time.perf_counter() - start)
        start = time.perf_counter()
        single = run_batch(toml, str(atlas), tasks, ["search"], blocks=False)
        alones.append(time.perf_counter() - start)
    block, alone = min(blocks), min(alones)
    tracemalloc.start()
    run_batch(toml, str(atlas), tasks, ["search"])
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    out = {
        "atlas_tasks_per_s": count / block,
        "atlas_tasks_per_s_per_task": count / alone,
        "atlas_block_speedup": alone / block,
        "atlas_block_speedup_median": float(np.median([a / b for a, b in zip(alones, blocks)])),  # round by round
        "atlas_plane_tables_s": tables,
        "atlas_rows_max_rel_diff": max(_max_rel_diff(a, b) for a, b in zip(blocked.rows, single.rows)),
        "atlas_block_peak_mb": peak,
    }
    print(
        f"atlas block of {count} starts: {out['atlas_tasks_per_s']:.1f} starts/s, one by one "
        f"{out['atlas_tasks_per_s_per_task']:.1f} starts/s ({out['atlas_block_speedup']:.2f}×, round by round "
        f"{out['atlas_block_speedup_median']:.2f}×); rows' largest relative difference "
        f"{out['atlas_rows_max_rel_diff']:.1e}; peak traced memory {peak:.0f} MB; the plane's tables, once per "
        f"worker: {tables:.2f} s"
    )
    return out


def _plane_tables_seconds(spec_toml: str, spec_path: str) -> float:
    """The time to build a plane's tables (:mod:`pipeline.plane_tables`) afresh: a block's fixed cost."""
    import tomllib

    spec = parse_spec(tomllib.loads(spec_toml), Path(spec_path))
    arm = task_arm(spec)
    start = time.perf_counter()
    plane_tables._tables.__wrapped__(arm, tuple(spec.theta), spec.plane)
    return time.perf_counter() - start


def mcap_writers(repeat: int, count: int = 4000) -> dict:
    """The same ``foxglove.FrameTransforms`` messages (a 4-link tree each) written through the ``mcap``
    library's writer with foxglove-sdk's ``encode()`` (what run.mcap uses) and through foxglove-sdk's own
    MCAP writer and typed channel, zstd both; milliseconds, best of ``repeat``."""
    import foxglove
    from foxglove import messages as fm
    from foxglove.channels import FrameTransformsChannel
    from mcap.writer import CompressionType, Writer

    def frame(k: int, j: int) -> Any:
        angle = 0.01 * k + j
        return fm.FrameTransform(
            timestamp=fm.Timestamp(sec=k // 1000, nsec=(k % 1000) * 1_000_000),
            parent_frame_id=f"body{j}",
            child_frame_id=f"body{j + 1}",
            translation=fm.Vector3(x=math.cos(angle), y=math.sin(angle), z=0.0),
            rotation=fm.Quaternion(x=0.0, y=0.0, z=math.sin(angle / 2), w=math.cos(angle / 2)),
        )

    messages = [fm.FrameTransforms(transforms=[frame(k, j) for j in range(4)]) for k in range(count)]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)

        def by_mcap() -> None:
            with open(tmp / f"m{time.perf_counter_ns()}.mcap", "wb") as stream:
                writer = Writer(stream, compression=CompressionType.ZSTD)
                writer.start()
                schema = fm.FrameTransforms.get_schema().data
                sid = writer.register_schema(name="foxglove.FrameTransforms", encoding="protobuf", data=schema)
                cid = writer.register_channel(topic="/tf", message_encoding="protobuf", schema_id=sid)
                for k, message in enumerate(messages):
                    writer.add_message(cid, log_time=k * 1_000_000, data=message.encode(), publish_time=k * 1_000_000)
                writer.finish()

        def by_sdk() -> None:
            context = foxglove.Context()
            writer = foxglove.open_mcap(str(tmp / f"s{time.perf_counter_ns()}.mcap"), context=context)
            channel = FrameTransformsChannel("/tf", context=context)
            for k, message in enumerate(messages):
                channel.log(message, log_time=k * 1_000_000)
            writer.close()

        mcap_s, sdk_s = _best(by_mcap, repeat), _best(by_sdk, repeat)
    out = {"mcap_writer_ms": mcap_s * 1e3, "mcap_sdk_channel_ms": sdk_s * 1e3, "mcap_writer_over_sdk": mcap_s / sdk_s}
    print(
        f"MCAP writers, {count} FrameTransforms: mcap's Writer with encode() {out['mcap_writer_ms']:.0f} ms, "
        f"foxglove-sdk's typed channel {out['mcap_sdk_channel_ms']:.0f} ms ({out['mcap_writer_over_sdk']:.1f}×)"
    )
    return out


def worker_pipes(repeat: int, count: int = 100) -> dict:
    """A 640 KB record (arrays of a 20,000-sample motion) sent ``count`` times over an OS pipe to a
    reading thread: the runner's length-prefixed pickles (:mod:`pipeline.records.transport`) against
    ``multiprocessing.connection.Connection``; milliseconds per object, best of ``repeat``."""
    import os
    import threading
    from multiprocessing.connection import Connection

    record = {"t": np.arange(20000.0), "theta": np.linspace(0.0, 1.0, 60000).reshape(20000, 3)}

    def through(write: Callable[[Any], None], read: Callable[[], Any]) -> None:
        def writes() -> None:
            for _ in range(count):
                write(record)

        writer = threading.Thread(target=writes)
        writer.start()
        for _ in range(count):
            read()
        writer.join()

    def ours() -> None:
        r, w = os.pipe()
        with os.fdopen(r, "rb") as rf, os.fdopen(w, "wb") as wf:
            through(lambda obj: send(wf, obj), lambda: receive(rf))

    def theirs() -> None:
        r, w = os.pipe()
        rc, wc = Connection(r, writable=False), Connection(w, readable=False)
        through(wc.send, rc.recv)
        rc.close()
        wc.close()

    out = {
        "pipe_pickles_ms": _best(ours, repeat) / count * 1e3,
        "pipe_connection_ms": _best(theirs, repeat) / count * 1e3,
    }
    print(
        f"worker pipes, a 640 KB record: length-prefixed pickles {out['pipe_pickles_ms']:.2f} ms, "
        f"multiprocessing.connection {out['pipe_connection_ms']:.2f} ms"
    )
    return out


def sweep_benchmarks(quick: bool) -> dict:
    """Sweep throughput on a local cluster with one and with two workers, and the atlas's wall time
    (64 × 64; 8 × 8 with ``quick``). In-task share: seconds inside tasks over workers × wall."""

    out: dict = {}
    grid = 6 if quick else 16
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        spec = load_spec(_atlas_spec(tmp, grid))
        rates = {}
        for workers in (1, 2):
            o = run_sweep(
                spec, tmp / f"w{workers}", workers=workers, rerun="off", progress=lambda _: None, bar=lambda _: None
            )
            rates[workers] = o.tasks / o.wall_seconds
            out[f"sweep_tasks_per_s_{workers}_workers"] = rates[workers]
            out[f"sweep_in_task_share_{workers}_workers"] = o.task_seconds / (o.wall_seconds * workers)
        out["sweep_scaling_efficiency"] = rates[2] / (2 * rates[1])
        print(
            f"sweep, {grid}×{grid} atlas tasks on a local cluster: 1 worker {rates[1]:.1f} tasks/s, 2 workers "
            f"{rates[2]:.1f} tasks/s (scaling efficiency {out['sweep_scaling_efficiency']:.2f}; time inside tasks "
            f"{out['sweep_in_task_share_1_workers']:.0%} and {out['sweep_in_task_share_2_workers']:.0%} of "
            "workers × wall)"
        )
        size = 8 if quick else 64
        start = time.perf_counter()
        atlas = run_sweep(
            load_spec(_atlas_spec(tmp, size)), tmp / "atlas", workers=2, progress=lambda _: None, bar=lambda _: None
        )
        out["atlas_s"] = time.perf_counter() - start
        out["atlas_tasks"] = atlas.tasks
        print(f"atlas, {size}×{size} starts on 2 workers, records included: {out['atlas_s']:.1f} s ({atlas.status})")
    return out


def _ellipse(start: tuple[float, ...], plane: tuple[int, int], params: tuple[float, float, float]) -> PlaneLoop:
    """The Eq. (8) ellipse of (a, b, φ) [rad] through ``start`` in ``plane``."""
    return FAMILIES["ellipse"](start, plane).loop(np.array(params))


def model_benchmarks(arm: PlanarArm, thetas: np.ndarray, repeat: int) -> dict:
    """g and J_G batched against one configuration at a time and against the ODE's single path; g, J_G and F
    against Pinocchio per configuration; the batched kinematics against Pinocchio's."""
    out: dict = {}
    count = len(thetas)
    batched = _best(lambda: arm.connection_and_jacobian(thetas), repeat)
    one = thetas[: count // 10]
    looped = _best(lambda: [arm.connection_and_jacobian(t) for t in one], max(1, repeat // 2))
    out["model_batched_us_per_config"] = batched / count * 1e6
    out["model_loop_us_per_config"] = looped / len(one) * 1e6
    out["model_loop_over_batched"] = out["model_loop_us_per_config"] / out["model_batched_us_per_config"]
    single = _best(lambda: [arm.base_velocity_map_and_jacobian_at(t, 0.3) for t in one], max(1, repeat // 2))
    out["model_single_path_us_per_config"] = single / len(one) * 1e6
    print(
        f"model: g and J_G, {count} configurations: batched {out['model_batched_us_per_config']:.2f} µs/config, "
        f"one at a time {out['model_loop_us_per_config']:.2f} µs/config ({out['model_loop_over_batched']:.1f}×), "
        f"the ODE right-hand sides' single-configuration path {out['model_single_path_us_per_config']:.2f} µs/config "
        f"({out['model_single_path_us_per_config'] / out['model_batched_us_per_config']:.1f}×)"
    )
    few = thetas[:200]
    by_pinocchio = _best(lambda: centroidal_by_pinocchio(arm, few), max(1, repeat // 2)) / len(few) * 1e6
    closed = _best(lambda: (arm.connection_and_jacobian(thetas), arm.curvature_matrix(thetas)), repeat) / count * 1e6
    out["model_pinocchio_us_per_config"] = by_pinocchio
    out["model_closed_form_us_per_config"] = closed
    print(
        f"model: g, J_G and F: Pinocchio per configuration (computeCentroidalMap and its derivatives) "
        f"{by_pinocchio:.2f} µs/config, the batched closed form {closed:.2f} µs/config ({by_pinocchio / closed:.0f}×)"
    )
    bases = np.random.default_rng(1).uniform(-1, 1, (count, 3))
    kin_batched = _best(lambda: arm.kinematics(thetas, bases), repeat) / count * 1e6
    kin_single = (
        _best(lambda: kinematics_by_pinocchio(arm, one, bases[: len(one)]), max(1, repeat // 2)) / len(one) * 1e6
    )
    out["kinematics_batched_us_per_sample"] = kin_batched
    out["kinematics_pinocchio_us_per_sample"] = kin_single
    print(
        f"kinematics (end effector, CoM, body poses): batched SE(2) {kin_batched:.2f} µs/sample, Pinocchio one "
        f"at a time {kin_single:.2f} µs/sample ({kin_single / kin_batched:.0f}×)"
    )
    return out


def search_benchmarks(arm: PlanarArm, loop: PlaneLoop, repeat: int) -> tuple[dict, LoopSearchResult]:
    """ζ's cost and node count; both searches from ellipse I; the traced ζ = 0 set and its refinement. Also
    returns Newton's root (the holonomic loop the cycle and recorder figures run)."""
    out: dict = {
        "zeta_us_per_eval": _best(lambda: zeta_line(arm, loop), 20) * 1e6,
        "zeta_nodes": _zeta_nodes(arm, loop),
    }
    print(
        f"ζ: {out['zeta_us_per_eval']:.0f} µs per evaluation (64 nodes); line and surface agree to 1e-12 "
        f"from {out['zeta_nodes']} nodes"
    )
    newton, descent = SearchSettings(method="newton"), SearchSettings(method="steepest-descent")
    first, slow = search_loop(arm, loop, newton), search_loop(arm, loop, descent)
    out["search_fast_ms"] = _best(lambda: search_loop(arm, loop, newton), repeat) * 1e3
    out["search_paper_ms"] = _best(lambda: search_loop(arm, loop, descent), max(1, repeat // 2)) * 1e3
    out["search_fast_evals"], out["search_paper_evals"] = first.nfev, slow.nfev
    out["search_evaluation_ratio"] = out["search_paper_evals"] / out["search_fast_evals"]
    print(
        f"search from ellipse I: newton {out['search_fast_ms']:.1f} ms, {out['search_fast_evals']} evaluations; "
        f"steepest descent {out['search_paper_ms']:.1f} ms, {out['search_paper_evals']} evaluations "
        f"({out['search_evaluation_ratio']:.0f}× the evaluations, "
        f"{out['search_paper_ms'] / out['search_fast_ms']:.1f}× the time)"
    )
    tracer = TRACED_SETS["ellipse"]
    out["search_curve_ms"] = _best(lambda: tracer.trace(arm, loop, SearchSettings(), [first.loop]), repeat) * 1e3
    curve = tracer.trace(arm, loop, SearchSettings(), [first.loop])
    out["search_curve_points"] = len(curve.points)
    print(
        f"ζ = 0 set of the paper's ellipse family, b/a in [0.1, 10]: {out['search_curve_ms']:.0f} ms, "
        f"{len(curve.points)} loops on {len(curve.branches)} branches, {curve.njev} exact gradients"
    )
    out.update(refinement_rows(arm, loop, repeat))
    print(
        f"refining the scan's {out['refine_brackets']} crossings: regula falsi {out['refine_regula_falsi_ms']:.1f} ms, "
        f"scipy's elementwise find_root {out['refine_scipy_ms']:.1f} ms "
        f"({out['refine_scipy_ms'] / out['refine_regula_falsi_ms']:.1f}×; "
        f"roots within {out['refine_max_dx']:.1e} in the chart)"
    )
    return out, first


def cycle_benchmarks(arm: PlanarArm, holonomic: PlaneLoop, repeat: int) -> dict:
    """One 1 s cycle of the holonomic loop, kinematically and in MuJoCo under computed torque."""
    settings = SimulationSettings(cycles=1, period=1.0, samples_per_cycle=100, timestep=1e-3)
    kinematic = _best(lambda: simulate_cycles(arm, holonomic, settings), repeat)
    engine = MujocoEngine.build(arm, simulation=settings, conditions=Conditions())
    dynamic = _best(lambda: engine(holonomic, (0.0, 0.0, 0.0), 1, "bench"), 1)
    out = {
        "cycle_kinematic_s": kinematic,
        "cycle_mujoco_s": dynamic,
        "cycle_mujoco_over_kinematic": dynamic / kinematic,
    }
    print(
        f"one 1 s cycle of the holonomic loop, 100 samples: kinematic (quadrature) {kinematic * 1e3:.1f} ms, "
        f"MuJoCo under computed torque (RK4, 1,000 steps of 1 ms) {dynamic * 1e3:.0f} ms "
        f"({out['cycle_mujoco_over_kinematic']:.0f}×)"
    )
    return out


def mujoco_floor(repeat: int) -> dict:
    """One 1 s cycle at 1 ms steps under computed torque in MuJoCo (the engine the stages run, its model compiled
    once) against a bare ``mj_step`` loop of the same steps on the same model, side by side: the paper's arm on
    ellipse I, and the bus arm on spatial.toml's initial loop."""
    import mujoco

    settings = SimulationSettings(cycles=1, period=1.0, samples_per_cycle=100, timestep=1e-3, engine="mujoco")
    cycle: dict[str, float] = {}
    bare: dict[str, float] = {}
    for kind, name in (("planar", "paper.toml"), ("spatial", "spatial.toml")):
        res = build(load_spec(ROOT / "experiments" / name))
        engine = MujocoEngine.build(res.arm, simulation=settings, conditions=Conditions())
        base0 = base_pose((0.0, 0.0, 0.0)) if kind == "spatial" else (0.0, 0.0, 0.0)
        steps = engine(res.initial_loop, base0, 1, "bench").nfev  # compiles the model once, before the timing
        model, data = engine.plant.model, engine.plant.data

        def steps_alone(model: Any = model, data: Any = data, steps: int = steps) -> None:
            for _ in range(steps):
                mujoco.mj_step(model, data)

        def one_cycle(engine: MujocoEngine = engine, res: Any = res, base0: Any = base0) -> None:
            engine(res.initial_loop, base0, 1, "bench")

        cycle[kind], bare[kind] = (x * 1e3 for x in side_by_side(one_cycle, steps_alone, repeat))
    out = {
        "mujoco_cycle_ms": cycle,
        "mujoco_bare_steps_ms": bare,
        "mujoco_cycle_over_bare": {k: cycle[k] / bare[k] for k in cycle},
    }
    print(
        "one 1 s cycle in MuJoCo (RK4, 1,000 steps of 1 ms, computed torque), against mj_step alone on the same "
        "steps: "
        + "; ".join(
            f"{k} {cycle[k]:.1f} ms against {bare[k]:.1f} ms ({out['mujoco_cycle_over_bare'][k]:.1f}×)" for k in cycle
        )
    )
    return out


def recorder_benchmarks(arm: PlanarArm, holonomic: PlaneLoop, repeat: int, tmp: Path) -> dict:
    """Samples a second through the MCAP and the Rerun recorders (two cycles of the holonomic loop)."""
    sim = simulate_cycles(arm, holonomic, SimulationSettings(cycles=2))
    samples = len(sim.trajectory.t)

    def mcap() -> None:
        rec = McapRecorder(tmp / f"b{time.perf_counter_ns()}.mcap", arm.body_names)
        rec.record(MotionRecord("bench", sim.trajectory), 0.0)
        rec.close()

    def rerun() -> None:
        name = f"bench{time.perf_counter_ns()}"
        rec = RerunRecorder(name, "save", tmp / f"{name}.rrd", None, urdf=arm.urdf_path, joint_names=arm.joint_names)
        rec.record(MotionRecord("bench", sim.trajectory), 0.0)
        rec.close()

    out = {"mcap_samples_per_s": samples / _best(mcap, repeat), "rerun_samples_per_s": samples / _best(rerun, repeat)}
    print(
        f"recorders: MCAP {out['mcap_samples_per_s']:.0f} samples/s, Rerun {out['rerun_samples_per_s']:.0f} samples/s"
    )
    return out


def tracking_benchmarks(repeat: int) -> dict:
    """The paper's tracking stage against its integrator's floor (:func:`tracking_floor`)."""
    floor = tracking_floor(repeat)
    print(
        f"tracking, the paper's C_W and circle: the stage {floor['stage']:.2f} s, its solve_ivp calls "
        f"{floor['integration']:.2f} s ({floor['rhs_evaluations']} right-hand sides), the same calls replayed "
        f"from a table: {floor['integrator_floor']:.2f} s (scipy's DOP853 stepping, dense output and event: "
        f"the floor of this integrator; the stage is {floor['stage'] / floor['integrator_floor']:.1f}× it)"
    )
    return {"tracking_s": {k: v for k, v in floor.items() if k != "rhs_evaluations"}}


#: the run's stage names (manifest.json) and their keys here
_STAGE_KEYS = {
    "maps": "maps",
    "loop search": "loop_search",
    "cycle simulation": "simulation",
    "workspace tracking": "tracking",
    "records": "records",
}


def paper_run_benchmarks(quick: bool, tmp: Path) -> dict:
    """The paper's whole run as a separate process (the median of three): wall, CPU by process, peak memory,
    each stage's seconds; and the run's imports alone."""
    runs, cpu, stage_runs, codes, parts = [], [], [], [], []
    for k in range(1 if quick else 3):  # the median of three: this machine's speed wanders
        start, used = time.perf_counter(), _children_cpu()
        cmd = [sys.executable, "-m", "pipeline", "run", str(ROOT / "experiments" / "paper.toml")]
        proc = subprocess.run([*cmd, "--out", str(tmp / f"paper{k}")], capture_output=True, text=True)
        runs.append(time.perf_counter() - start)
        cpu.append(_children_cpu() - used)  # the run's process and every worker it waited for
        codes.append(proc.returncode)
        manifest = json.loads((tmp / f"paper{k}" / "manifest.json").read_text())
        stage_seconds = manifest.get("stage_seconds", {})
        stage_runs.append({_STAGE_KEYS[key]: v for key, v in stage_seconds.items() if key in _STAGE_KEYS})
        processes = manifest.get("cpu_seconds", {})
        parts.append({**processes, "imports": cpu[-1] - sum(processes.values())})  # and the interpreter's start
    failed = [c for c in codes if c != 0]
    out: dict = {"paper_run_status": f"exit {failed[0]}" if failed else "complete"}  # complete only if every run was
    out["paper_run_s"] = float(np.median(runs))
    out["paper_run_s_range"] = [min(runs), max(runs)]
    out["paper_run_cpu_s"] = float(np.median(cpu))
    out["paper_run_cpu_parts_s"] = {key: float(np.median([p.get(key, 0.0) for p in parts])) for key in parts[0]}
    out["paper_run_peak_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    out["stage_s"] = {key: float(np.median([r[key] for r in stage_runs])) for key in stage_runs[0]}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import pipeline.run.runner"])
    out["imports_s"] = time.perf_counter() - start  # the run's own imports (the recorders' are in their processes)
    print(
        f"paper run (separate process, median of {len(runs)}): {out['paper_run_s']:.2f} s "
        f"({min(runs):.2f}–{max(runs):.2f}), CPU {out['paper_run_cpu_s']:.2f} s in all its processes, "
        f"peak {out['paper_run_peak_mb']:.0f} MB ({out['paper_run_status']}); stages "
        + ", ".join(f"{k} {v:.2f} s" for k, v in out["stage_s"].items())
        + f"; its imports alone, in a fresh process: {out['imports_s']:.2f} s"
    )
    print(
        "paper run, CPU by process (median): "
        + ", ".join(f"{k} {v:.2f} s" for k, v in out["paper_run_cpu_parts_s"].items())
        + f" (run: the run's own process from its start; imports: its imports and start before that). On "
        f"2 cores no schedule ends before half the sum: {out['paper_run_cpu_s'] / 2:.2f} s"
    )
    return out


def scaling_benchmarks(arm: PlanarArm, loop: PlaneLoop, tmp: Path) -> dict:
    """ζ's cost by node count, and ζ and the search by the number of links of a chain."""
    scaling: dict[str, dict] = {"zeta_nodes": {}, "links": {}}
    for n in (16, 32, 64, 128, 256):
        scaling["zeta_nodes"][n] = _best(partial(zeta_line, arm, loop, n), 10) * 1e6
    for n in (2, 3, 5):
        chain = PlanarArm(_chain_urdf(n, tmp))
        chain_loop = _ellipse(tuple([0.8] + [0.5] * (n - 1)), (0, 1), (0.3, 0.2, 0.3))
        r = search_loop(chain, chain_loop)
        scaling["links"][n] = {
            "zeta_us": _best(partial(zeta_line, chain, chain_loop), 10) * 1e6,
            "search_ms": _best(partial(search_loop, chain, chain_loop), 2) * 1e3,
            "search_evals": r.nfev,
            "search_success": r.success,
        }
    print("scaling, ζ µs by node count: " + ", ".join(f"{n}: {v:.0f}" for n, v in scaling["zeta_nodes"].items()))
    print(
        "scaling by links: "
        + "; ".join(
            f"{n} links: ζ {v['zeta_us']:.0f} µs, search {v['search_ms']:.1f} ms ({v['search_evals']} evals, "
            f"{'ok' if v['search_success'] else 'failed'})"
            for n, v in scaling["links"].items()
        )
    )
    return {"scaling": scaling}


def run_benchmarks(json_path: Path | None = None, quick: bool = False) -> dict:
    """Every figure of the module doc, printed as measured; written to ``json_path`` too, if given."""
    repeat = 2 if quick else 5
    arm = PlanarArm(ROOT / "robots" / "paper_2link.urdf")
    thetas = np.random.default_rng(0).uniform(-np.pi, np.pi, (1000 if quick else 10000, 2))
    loop = _ellipse((1.75, -0.15), (0, 1), (0.4, 0.25, 0.2))  # ellipse I
    out = model_benchmarks(arm, thetas, repeat)
    searched, first = search_benchmarks(arm, loop, repeat)
    out.update(searched)
    out.update(cycle_benchmarks(arm, first.loop, repeat))
    out.update(mujoco_floor(repeat))
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        out.update(recorder_benchmarks(arm, first.loop, repeat, tmp))
        out.update(mcap_writers(repeat))
        out.update(worker_pipes(repeat))
        out.update(tracking_benchmarks(repeat))
        out.update(paper_run_benchmarks(quick, tmp))
        out.update(scaling_benchmarks(arm, loop, tmp))
    out.update(spatial_benchmarks(repeat))
    out.update(atlas_block_benchmarks(quick))
    out.update(sweep_benchmarks(quick))
    if json_path is not None:
        json_path.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {json_path}")
    return out
