"""Command line: ``python -m pipeline {robot,run,sweep,replay,screenshot,bench,mjcf,keys}``.

Bad input (URDF, spec, run directory) prints ``error: <message>`` and exits with the status of
its exception type (:mod:`pipeline.errors`: 2); a run whose stage failed exits with status 1
(its results.json says ``failed``); Ctrl-C, 130.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .errors import EXIT_INTERRUPTED, PipelineError, RunInterrupted


def _end_effector_option(parser: argparse.ArgumentParser, what: str) -> None:
    """``--end-effector NAME``, given once per end effector (read by :func:`_end_effectors`)."""
    parser.add_argument(
        "--end-effector",
        action="append",
        help=f"end-effector link name, once per end effector (default: end_effector); {what}",
    )


def _end_effectors(args: argparse.Namespace) -> list[str]:
    """The --end-effector frames (given once per frame), or the default."""
    return args.end_effector or ["end_effector"]


def _robot(args: argparse.Namespace) -> int:
    from .model.load import load_arm
    from .robot_command import describe_planar, describe_spatial

    locked = _locked(args.lock or [])
    arm = load_arm(args.urdf, _end_effectors(args), model=args.model, locked=locked, task=args.task)
    for warning in arm.description.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    theta = np.array(args.theta if args.theta is not None else np.zeros(arm.n), float)
    if theta.shape != (arm.n,):
        raise PipelineError(f"--theta needs {arm.n} values for this arm (got {theta.size}), in the order of its joints")
    if not np.all(np.isfinite(theta)):
        raise PipelineError(f"--theta must be finite numbers in rad (got {theta.tolist()})")
    describe = describe_planar if arm.kind == "planar" else describe_spatial
    print(describe(arm, theta, as_json=args.json, urdf=args.urdf))  # type: ignore[arg-type]
    return 0


def _locked(pairs: list[str]) -> dict[str, float]:
    """``--lock NAME=VALUE`` pairs as {name: value [rad, m]}."""
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise PipelineError(f"--lock takes NAME=VALUE (a joint and its value in rad or m), got {pair!r}")
    return out


def _run(args: argparse.Namespace) -> int:
    from .records.figure_worker import FigureWorker
    from .records.sinks import check_destination
    from .run.out_paths import check_out_free
    from .run.signals import signals_deferred, signals_end_the_run
    from .run.spec import check_urdfs, load_spec

    spec = load_spec(args.spec)
    # a bad URDF or output, a Rerun server that does not answer: refused before the figure worker starts
    for warning in check_urdfs(spec):
        print(f"warning: {warning}", file=sys.stderr)
    if spec.sweep is not None:
        print(
            f"note: {args.spec} has a [sweep] of {spec.sweep.count} tasks; `run` runs its base spec once, without them "
            f"(`python -m pipeline sweep {args.spec}` runs them)",
            file=sys.stderr,
        )
    if args.out:
        check_out_free(Path(args.out))
    check_destination(args.rerun, args.rerun_url)
    with signals_end_the_run():  # a signal from here on ends the run as such, and takes the workers with it
        figures = FigureWorker()  # it imports matplotlib while this process imports the stages and runs them
        try:
            received: list[int] = []
            with signals_deferred(received):  # a module whose import a signal cut short is an ImportError
                from .run.runner import run_spec
            if received:
                raise RunInterrupted(received[0])
            out = Path(args.out) if args.out else None
            return run_spec(spec, out, rerun=args.rerun, rerun_url=args.rerun_url, figures=figures).exit_code
        finally:
            figures.close()


def _sweep(args: argparse.Namespace) -> int:
    from .run.spec import load_spec
    from .sweep.engine import run_sweep

    if args.spec is None and args.resume is None:
        raise PipelineError("give a SPEC with a [sweep] section, or --resume DIR to finish a sweep")
    if args.workers is not None and args.workers < 1:
        raise PipelineError(f"--workers must be at least 1 (got {args.workers})")
    spec = load_spec(args.spec) if args.spec is not None else None
    outcome = run_sweep(
        spec,
        Path(args.out) if args.out else None,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=Path(args.resume) if args.resume else None,
        rerun=args.rerun,
        rerun_url=args.rerun_url,
        **({} if args.worker_timeout is None else {"worker_timeout": args.worker_timeout}),
    )
    return outcome.exit_code


def _screenshot(args: argparse.Namespace) -> int:
    from .run.screenshot import screenshot
    from .run.signals import signals_end_the_run

    run_dir = Path(args.run_dir)
    out = Path(args.out) if args.out else run_dir / "figures" / "rerun_web.png"
    rrd = args.rrd or (
        "sweep.rrd" if (run_dir / "sweep.rrd").is_file() and not (run_dir / "run.rrd").exists() else "run.rrd"
    )
    with signals_end_the_run():  # SIGTERM or SIGHUP too stop its server and browser, as Ctrl-C does
        shot = screenshot(run_dir / rrd, out, args.chromium, tabs=args.tabs)
    state = "loaded" if shot.loaded else "did NOT finish loading (the screenshot shows how far it got)"
    print(f"Rerun's web viewer {state} in {shot.seconds:.0f} s: {shot.path}")
    for path in shot.tabs:
        print(f"  a tab: {path}")
    return 0 if shot.loaded else 1


def _replay(args: argparse.Namespace) -> int:
    from .run.replay import replay

    replay(Path(args.run_dir), args.rerun, args.rerun_url, Path(args.rrd) if args.rrd else None)
    return 0


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmarks

    json_path = Path(args.json) if args.json else None
    if json_path is not None:
        from .run.out_paths import writable_new_file

        writable_new_file(json_path, "--json")  # before the benchmark, not after it
    run_benchmarks(json_path, quick=args.quick)
    return 0


def _mjcf(args: argparse.Namespace) -> int:
    from .model.load import load_arm
    from .model.mjcf_spatial import arm_mjcf_xml
    from .run.out_paths import writable_new_file

    if not 1e-5 <= args.timestep <= 0.1:  # (NaN fails too)
        raise PipelineError(f"--timestep must be between 1e-05 and 0.1 s (got {args.timestep})")
    arm = load_arm(args.urdf, _end_effectors(args), model=args.model)
    text = arm_mjcf_xml(arm, args.timestep)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    writable_new_file(out, "--out")
    out.write_text(text)
    base = "a free joint, full inertia tensors" if arm.kind == "spatial" else "a planar base; ixx = iyy = izz"
    print(f"{out}: {arm.description.robot_name} as MJCF ({arm.n} joints on {base})")
    return 0


def _keys(args: argparse.Namespace) -> int:
    from .run.spec import describe_keys

    print(describe_keys())
    return 0


def _robot_command(sub: Any) -> None:
    """The ``robot`` command's arguments."""
    p = sub.add_parser(
        "robot",
        help="print an arm and g, F, J_G at a configuration",
        description="Load a URDF on a free-floating base (planar or spatial) and print its bodies, joints, "
        "and the connection, curvature and generalized Jacobian J_G at --theta.",
    )
    p.add_argument("urdf", help="path of the URDF")
    _end_effector_option(p, "J_G stacks their rows")
    p.add_argument("--theta", type=float, nargs="+", help="joint angles in rad, in the joints' order (default: zeros)")
    p.add_argument(
        "--model",
        choices=("auto", "planar", "spatial"),
        default="auto",
        help="the planar model (every joint about ±z, every origin in the plane) or the spatial one (any arm); "
        "auto (default) picks planar where the arm is planar",
    )
    p.add_argument(
        "--lock", action="append", metavar="NAME=VALUE", help="freeze a joint at a value in rad (m for a slide)"
    )
    p.add_argument(
        "--task",
        choices=("position", "pose"),
        default="position",
        help="spatial model: the rows of J_G whose σ_min is the singularity margin (default: position)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the model, joints, the connection (g, or 𝒜 3 × n), the curvature (the n × n 2-form, or "
        "n × n × 3), J_G by end effector, the singularity margin and the locked inertia about the CoM as JSON",
    )
    p.set_defaults(func=_robot)


def _run_command(sub: Any) -> None:
    """The ``run`` command's arguments."""
    p = sub.add_parser(
        "run",
        help="run an experiment spec end to end",
        description="Validate SPEC, then run maps, loop search, cycle simulation, workspace tracking and "
        "robustness (the stages a spec's arm and sections allow), writing results.json, report.md, figures, "
        "run.mcap and run.rrd to a new run directory (default logs/<experiment>/<UTC time>-<id>/).",
    )
    p.add_argument("spec", help="experiment spec (TOML), e.g. experiments/paper.toml")
    p.add_argument("--out", help="run directory; must not exist or be empty")
    p.add_argument(
        "--rerun",
        choices=("save", "spawn", "connect", "off"),
        default="save",
        help="save: write run.rrd (default); connect: also stream to --rerun-url; "
        "spawn: also start a local viewer; off: no Rerun records",
    )
    p.add_argument(
        "--rerun-url",
        help="gRPC URL of a viewer or `rerun --serve-grpc` (default "
        "rerun+http://127.0.0.1:9876/proxy); with connect, a URL where "
        "nothing answers stops the run before any work (exit 2)",
    )
    p.set_defaults(func=_run)


def _sweep_command(sub: Any) -> None:
    """The ``sweep`` command's arguments."""
    p = sub.add_parser(
        "sweep",
        help="run a spec's [sweep]: many tasks on Dask, one table row each",
        description="Expand SPEC's [sweep] section into tasks (the product of its [[sweep.vary]] tables), "
        "run each task's stages on Dask (a local cluster, or --scheduler), and write sweep.parquet (one row "
        "per task, results.json's keys flattened), report.md with the atlas or the distributions, "
        "sweep.mcap and sweep.rrd. Rows are written as tasks finish: an interrupted sweep keeps them, "
        "and --resume DIR runs only what is missing.",
    )
    p.add_argument("spec", nargs="?", help="experiment spec with a [sweep] section, e.g. experiments/atlas.toml")
    p.add_argument("--out", help="sweep directory; must not exist or be empty")
    p.add_argument("--workers", type=int, help="local cluster: worker processes (default: one per core)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--resume", help="a sweep directory to finish (its spec.toml is used; SPEC, if given, must match)")
    p.add_argument(
        "--worker-timeout",
        type=float,
        metavar="S",
        help="seconds to wait for a worker when the cluster has none; then the sweep ends interrupted and "
        "--resume runs the rest (default 120)",
    )
    p.add_argument(
        "--rerun",
        choices=("save", "connect", "off"),
        default="save",
        help="save: write sweep.rrd at the end (default); connect: also stream the atlas to --rerun-url as "
        "rows arrive; off: no .rrd",
    )
    p.add_argument("--rerun-url", help="gRPC URL of a viewer (default rerun+http://127.0.0.1:9876/proxy)")
    p.set_defaults(func=_sweep)


def _replay_command(sub: Any) -> None:
    """The ``replay`` command's arguments."""
    p = sub.add_parser(
        "replay",
        help="stream a recorded run's MCAP file into Rerun",
        description="Read RUN_DIR/run.mcap and stream it to Rerun (a viewer, a gRPC server, or an .rrd file).",
    )
    p.add_argument("run_dir", help="a run directory with run.mcap")
    p.add_argument(
        "--rerun",
        choices=("spawn", "connect", "save"),
        default="spawn",
        help="spawn a viewer (default), connect to --rerun-url, or save to --rrd",
    )
    p.add_argument("--rerun-url", help="gRPC URL for connect or spawn (default rerun+http://127.0.0.1:9876/proxy)")
    p.add_argument("--rrd", help="with save: the .rrd file to write (default RUN_DIR/replay.rrd)")
    p.set_defaults(func=_replay)


def _screenshot_command(sub: Any) -> None:
    """The ``screenshot`` command's arguments."""
    p = sub.add_parser(
        "screenshot",
        help="open a run's .rrd in Rerun's web viewer in headless Chromium and save a PNG",
        description="Serve RUN_DIR/run.rrd with `rerun --serve-web` on loopback, open Rerun's web viewer in "
        "headless Chromium (software WebGL; about a minute), and save a screenshot once the viewer has "
        "loaded and drawn the recording. Needs Chromium (Debian: apt-get install chromium).",
    )
    p.add_argument("run_dir", help="a run (or sweep) directory")
    p.add_argument("--rrd", help="the recording in RUN_DIR (default run.rrd, or a sweep directory's sweep.rrd)")
    p.add_argument("--out", help="the PNG to write (default RUN_DIR/figures/rerun_web.png; must not exist)")
    p.add_argument("--chromium", help="the browser's executable (default: chromium on PATH)")
    p.add_argument(
        "--tabs", action="store_true", help="also click each tab of the layout and save one PNG per tab (<out>_<k>.png)"
    )
    p.set_defaults(func=_screenshot)


def _bench_command(sub: Any) -> None:
    """The ``bench`` command's arguments."""
    p = sub.add_parser(
        "bench",
        help="measure speed and memory side by side",
        description="Time the model, ζ, both searches, the whole paper run, and the recorders; "
        "print each figure with the ratios measured in the same run.",
    )
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (for a smoke test)")
    p.set_defaults(func=_bench)


def _mjcf_command(sub: Any) -> None:
    """The ``mjcf`` command's arguments."""
    p = sub.add_parser(
        "mjcf",
        help="write the arm as a MuJoCo model (MJCF)",
        description="Build the MuJoCo model the mujoco engine runs from URDF, zero gravity, RK4, the joint "
        "limits. A planar arm: a planar free-floating base (slide x, slide y, hinge z), the links' masses, CoMs "
        "and izz (ixx = iyy = izz, which planar motion does not see and MuJoCo's inertia check accepts). A "
        "spatial arm: a free joint base, one body per joint (fixed links merged) with its full inertia tensor.",
    )
    p.add_argument("urdf", help="path of the URDF")
    p.add_argument(
        "--model",
        choices=("auto", "planar", "spatial"),
        default="auto",
        help="the arm's model (default auto: planar where every joint turns about ±z in one plane)",
    )
    _end_effector_option(p, "a site each in the MJCF")
    p.add_argument("--timestep", type=float, default=1e-3, help="the integrator's step in s (default 0.001)")
    p.add_argument("--out", help="the .xml file to write (must not exist; default: standard output)")
    p.set_defaults(func=_mjcf)


def _keys_command(sub: Any) -> None:
    """The ``keys`` command's arguments."""
    p = sub.add_parser(
        "keys",
        help="list every spec key with its default, bounds and unit",
        description="Print every section and key an experiment spec may have, with defaults, "
        "bounds and units, including each loop family's own keys.",
    )
    p.set_defaults(func=_keys)


#: every command, in the order ``--help`` lists them
COMMANDS = (
    _robot_command,
    _run_command,
    _sweep_command,
    _replay_command,
    _screenshot_command,
    _bench_command,
    _mjcf_command,
    _keys_command,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m pipeline",
        description="Holonomic loops of free-floating space robots, planar and spatial (Pinocchio model, loop "
        "search, cycle simulation kinematically or in MuJoCo, workspace tracking, robustness to the arm's "
        "parameters; records to MCAP and Rerun).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command(sub)
    return parser


#: the arguments that name a file or a directory
PATHS = ("spec", "urdf", "run_dir", "out", "rrd", "resume", "json", "chromium")


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse a path given as an empty string (``--out ""`` would otherwise mean the default), or one
    the file system cannot even look up (a name or a path too long, a loop of links)."""
    for name in PATHS:
        value = getattr(args, name, None)
        if not isinstance(value, str):
            continue
        flag = name.replace("_", "-")
        flag = flag if name in ("spec", "urdf", "run_dir") else "--" + flag
        if not value.strip():
            raise PipelineError(f"{flag} is empty: give a path")
        try:
            Path(value).exists()
        except OSError as exc:
            shown = value if len(value) <= 80 else f"{value[:40]}…{value[-20:]} ({len(value)} characters)"
            raise PipelineError(f"{flag} {shown}: {exc.strerror or exc}; give a shorter path") from None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        _check_paths(args)
        return args.func(args)
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (KeyboardInterrupt, RunInterrupted) as exc:
        return _interrupted(exc)
    except ImportError as exc:  # a signal inside a compiled module's import surfaces as the import's failure
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, KeyboardInterrupt | RunInterrupted):
            return _interrupted(cause)
        raise


def _interrupted(exc: KeyboardInterrupt | RunInterrupted) -> int:
    """Say how a signal ended the command; its exit status (128 + the signal)."""
    if isinstance(exc, RunInterrupted):
        print(str(exc), file=sys.stderr)
        return exc.exit_code
    print("interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED
