"""Run an experiment spec end to end: a new run directory, the stages, every record.

Run directory (never reused): ``logs/<experiment>/<UTC time>-<short id>/`` or ``--out DIR``
(which must not exist or be empty) with ``spec.toml`` (the spec as run), ``manifest.json``,
``results.json`` (status ``running`` until the end, then ``complete`` or ``failed``),
``run.mcap``, ``run.rrd``, ``figures/*.png`` and ``report.md``.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import platform
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..errors import EXIT_COMPLETE, EXIT_FAILED_RUN, EXIT_INTERRUPTED, PipelineError, RunInterrupted
from ..records import sinks
from ..records.base import Recorder
from ..records.figure_worker import FigureWorker
from ..records.remote import RemoteRecorder
from ..records.results_json import check_finite, results_dict, write_results
from .experiment import ExperimentResult, build, run_stages
from .out_paths import out_taken
from .signals import signals_deferred, signals_end_the_run
from .spec import Spec
from .timeline import Timeline

RERUN_MODES = ("save", "spawn", "connect", "off")
MIN_ROOM = 1 << 18  #: bytes: no run's records fit in less (the smallest run.mcap is about this size)
_PACKAGES = ("pin", "numpy", "scipy", "rerun-sdk", "mcap", "foxglove-sdk", "protobuf", "matplotlib", "mujoco")


@dataclass
class RunOutcome:
    """What :func:`run_spec` returns: where the run went and how it ended."""

    run_dir: Path
    status: str  #: "complete", "failed" or "interrupted"
    error: str | None
    result: ExperimentResult | None
    results: dict
    exit_code: int  #: 0 complete, 1 a stage failed, 130 interrupted


def new_run_dir(spec: Spec, out: Path | None, logs: Path = Path("logs")) -> tuple[Path, str]:
    """Create the run directory; refuse an existing non-empty ``out``. Returns (dir, run id)."""
    run_id = uuid.uuid4().hex[:8]
    if out is not None:
        out = Path(out)
        try:
            if out.is_dir() and not any(out.iterdir()):
                out.rmdir()  # an empty folder counts as free; creating it again below is the claim
            out.mkdir(parents=True, exist_ok=False)  # atomic: fails if anything took the path meanwhile
        except FileExistsError:
            raise out_taken(out) from None
        except OSError as exc:
            raise PipelineError(f"--out {out}: cannot create it ({exc.strerror})") from None
        return out, run_id
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    run_dir = logs / spec.name / f"{stamp}-{run_id}"
    run_dir.mkdir(parents=True, exist_ok=False)
    return run_dir, run_id


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _manifest(spec: Spec, run_id: str, started: str) -> dict:
    versions: dict[str, str | None] = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "run_id": run_id,
        "experiment": spec.name,
        "spec": str(spec.path),
        "urdf": str(spec.urdf),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "packages": versions,
        "git_commit": _git_commit(),
        "argv": sys.argv,
        "started": started,
    }


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def run_spec(
    spec: Spec,
    out: Path | None = None,
    rerun: str = "save",
    rerun_url: str | None = None,
    progress: Callable[[str], None] = print,
    logs: Path = Path("logs"),
    figures: FigureWorker | None = None,
) -> RunOutcome:
    """Run every stage of ``spec`` and record it. Never raises for a failed stage: see ``status``.

    ``figures``: the worker that draws the figures (one is started here if not given; it is closed
    before this returns)."""
    if rerun not in RERUN_MODES:
        raise PipelineError(f"--rerun must be one of {', '.join(RERUN_MODES)} (got '{rerun}')")
    sinks.check_destination(rerun, rerun_url)  # an unreachable server is bad input, like a bad spec
    check_room(Path(out) if out is not None else logs)  # a file-size limit or a disk that cannot hold any records
    res = build(spec)  # bad URDF or spec-vs-arm mismatch: before any directory is made
    start_ns = time.time_ns()  #: where the recorded timeline's t = 0 lies
    cpu_start = time.process_time()
    status, error, code = "failed", None, EXIT_FAILED_RUN
    recorders: list[Recorder] = []
    timeline: Timeline | None = None
    overview: list[str] = []  #: what ran and its headline numbers, line by line (the records' overview)
    mcap: RemoteRecorder | None = None
    rerun_recorder: RemoteRecorder | None = None
    run_dir: Path | None = None
    manifest: dict = {}
    received: list[int] = []
    own_figures: FigureWorker | None = None  #: a worker this call started (and so closes)
    with signals_end_the_run():
        try:
            with signals_deferred(received):  # the directory and its first files, or nothing
                run_dir, run_id = new_run_dir(spec, out, logs)
                progress(f"run {run_id}: {spec.name} → {run_dir}")
                (run_dir / "spec.toml").write_text(spec.as_run())
                manifest = _manifest(spec, run_id, _now())
                (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
                write_results(run_dir / "results.json", results_dict("running", None, spec.name, res.arm))
            if received:  # a signal while the run directory was made: the run ends here, its records say so
                raise RunInterrupted(received.pop(0))
            if res.plant is not None and spec.plant.perturbed:
                shutil.copyfile(res.plant.urdf_path, run_dir / "plant.urdf")  # the plant the run was judged on
            if figures is None:
                figures = own_figures = FigureWorker()
            figures.folder = run_dir / "figures"
            from ..records.visuals import urdf_visuals

            attachments = [
                ("spec.toml", "application/toml", (run_dir / "spec.toml").read_bytes()),
                (spec.urdf.name, "application/xml", spec.urdf.read_bytes()),
            ]
            if res.plant is not None:
                attachments.append(("plant.urdf", "application/xml", res.plant.urdf_path.read_bytes()))
            mcap = RemoteRecorder(  # each recorder in a process of its own, fed as the stages end
                "run.mcap",
                "pipeline.records.mcap:McapRecorder",
                run_dir / "run.mcap",
                res.arm.body_names,
                res.arm.joint_names,
                start_ns,
                {
                    "run_id": run_id,
                    "experiment": spec.name,
                    "started": manifest["started"],
                    "git_commit": manifest["git_commit"] or "",
                    "python": manifest["python"],
                    **{f"package.{k}": v or "" for k, v in manifest["packages"].items()},
                },
                attachments,
                urdf_visuals(spec.urdf, res.arm.body_names),
                res.arm.body_parents,
                res.arm.end_effector_bodies,
            )
            recorders.append(mcap)
            if rerun != "off":
                rerun_recorder = RemoteRecorder(
                    "run.rrd" if rerun == "save" else "run.rrd and the Rerun stream",
                    "pipeline.records.rerun:RerunRecorder",
                    run_id,
                    rerun,
                    run_dir / "run.rrd",
                    rerun_url,
                    spec.urdf,
                    res.arm.joint_names,
                    sinks.FLUSH_TIMEOUT,
                )
                recorders.append(rerun_recorder)
            timeline = Timeline(recorders)
            worker = figures
            overview.append(_headline(res))
            timeline.summary(overview)

            def after_stage(result: object) -> None:
                worker.update(res.snapshot())  # every figure whose stages are final, drawn while the stage is recorded
                timeline(result)

            def stage_line(line: str) -> None:
                progress(line)
                overview.append(line.split("] ", 1)[-1])  # "[k/n] stage: …" without its counter
                timeline.summary(overview)

            run_stages(res, after_stage, stage_line)
            status, code = "complete", EXIT_COMPLETE
        except RunInterrupted as exc:
            if run_dir is None:
                raise
            status, error, code = "interrupted", _interrupted(exc.signum), exc.exit_code
        except KeyboardInterrupt:
            if run_dir is None:
                raise
            status, error, code = "interrupted", _interrupted(signal.SIGINT), EXIT_INTERRUPTED
        except PipelineError as exc:
            if run_dir is None:
                raise  # a taken --out: bad input, and no run
            error = str(exc)  # inside a run every error fails the run (exit 1)
        except OSError as exc:
            if run_dir is None:
                raise PipelineError(f"the run directory could not be made: {write_error(exc)}") from None
            error = write_error(exc)
        except Exception as exc:  # an unexpected failure must still leave a failed, finished run
            if run_dir is None:
                raise
            error = f"{type(exc).__name__}: {exc}"
    assert run_dir is not None
    finishing = time.perf_counter()

    def failed(message: str) -> None:
        nonlocal status, code, error
        error = error or message
        status, code = ("failed", EXIT_FAILED_RUN) if status == "complete" else (status, code)

    with signals_deferred(received):  # the records are finished whatever arrives now
        if timeline is not None and (status != "complete" or error):
            with contextlib.suppress(Exception):  # the overview says how the run ended, if it can
                timeline.summary([*overview, f"{'failed' if status == 'failed' else status}: {error}"])
        for r in recorders:
            try:
                try:
                    if r is mcap:  # the results as they stand, inside the file: its status is this run's
                        results = json.dumps(res.results(status, error)).encode()
                        mcap.call("attach", "results.json", "application/json", results)
                finally:
                    r.close()
            except Exception as exc:
                failed(write_error(exc) if isinstance(exc, OSError) else f"closing {type(r).__name__}: {exc}")
        from ..records.report import write_report

        drawn: list[Path] = []
        if figures is not None:
            try:
                drawn = figures.finish(res.snapshot())
            except Exception as exc:  # a full disk, an unwritable folder: the run's numbers still get written
                failed(f"figures: {write_error(exc) if isinstance(exc, OSError) else exc}")
        res.durations["records"] = time.perf_counter() - finishing  # closing the files, figures, report
        processes = {
            "run": time.process_time() - cpu_start,  # this process, from the run's start
            "figures": figures.cpu_s if figures is not None else None,
            "mcap": mcap.cpu_s if mcap else None,
            "rerun": rerun_recorder.cpu_s if rerun_recorder else None,
        }
        cpu = {k: v for k, v in processes.items() if v is not None}  # the workers that ended
        try:
            doc = res.results(status, error)
            check_finite(doc)
        except Exception as exc:  # numbers that cannot be written are a failed run, said as such
            failed(f"results: {exc}")
            doc = results_dict(status, error, spec.name)
        for name, write in (
            ("report.md", lambda: write_report(run_dir / "report.md", doc, drawn)),
            ("manifest.json", lambda: _write_manifest(run_dir, manifest, status, res.durations, cpu)),
        ):
            try:
                write()
            except Exception as exc:
                failed(f"{name}: {write_error(exc) if isinstance(exc, OSError) else f'{type(exc).__name__}: {exc}'}")
                doc.update(status=status, error=error)
        if own_figures is not None:
            own_figures.close()
        doc = _finish_results(run_dir / "results.json", doc, spec.name)
        status, error = doc["status"], doc["error"]
        code = code if status != "failed" or code != EXIT_COMPLETE else EXIT_FAILED_RUN
    if received:
        progress(f"({', '.join(signal.Signals(s).name for s in received)} arrived while the records were finished)")
    progress(f"{status}: {run_dir}" + (f" — {error}" if error else ""))
    return RunOutcome(run_dir, status, error, res, doc, code)


def _write_manifest(run_dir: Path, manifest: dict, status: str, durations: dict, cpu: dict) -> None:
    manifest.update(ended=_now(), status=status, stage_seconds=durations, cpu_seconds=cpu)
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")


def _finish_results(path: Path, doc: dict, experiment: str) -> dict:
    """Write the final results.json: the whole document, or where that cannot be written (a full
    disk) the status (``failed``, or how the run ended) and the error alone, or where not even that can,
    no results.json at all (never one that still says ``running``). Returns the document as it stands."""
    try:
        write_results(path, doc)
        return doc
    except OSError as exc:
        error = f"the run's records could not be finished: {write_error(exc)}"
        if doc.get("error"):
            error += f" (after: {doc['error']})"
        small = results_dict(
            "failed" if doc.get("status") == "complete" else doc.get("status", "failed"), error, experiment
        )
    try:
        write_results(path, small)
    except OSError:
        path.unlink(missing_ok=True)
    return small


def check_room(where: Path) -> None:
    """Refuse a run whose records cannot fit anywhere, before any work: a file-size limit
    (``ulimit -f``) or free disk below :data:`MIN_ROOM` bytes, where ``where`` (the run's folder,
    or the nearest existing parent) lies."""
    import os
    import resource

    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and limit < MIN_ROOM:
        raise PipelineError(
            f"the file-size limit is {limit} bytes (ulimit -f); a run's records need files of at least "
            f"{MIN_ROOM // 1024} KiB: raise the limit (ulimit -f unlimited)"
        )
    folder = Path(where).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        fs = os.statvfs(folder)
    except OSError:
        return
    free = fs.f_bavail * fs.f_frsize
    if fs.f_blocks and free < MIN_ROOM:  # (a pseudo file system has no blocks: creating the folder answers)
        raise PipelineError(
            f"{folder} has {free // 1024} KiB free; a run's records need at least {MIN_ROOM // 1024} KiB: "
            "free some space or choose another --out"
        )


def _headline(res: ExperimentResult) -> str:
    """The overview's first line: the experiment and the arm it runs on."""
    spec, arm = res.spec, res.arm
    what = f"{spec.name}: {spec.experiment.description}" if spec.experiment.description else spec.name
    ends = ", ".join(arm.end_effectors)
    return (
        f"{what} — {arm.description.robot_name}, {arm.n} joints ({', '.join(arm.joint_names)}), "
        f"end effector{'s' if len(arm.end_effectors) > 1 else ''} {ends}"
    )


def _interrupted(signum: int) -> str:
    name = signal.Signals(signum).name
    return f"interrupted by {name}" + (" (Ctrl-C)" if signum == signal.SIGINT else "")


def write_error(exc: OSError) -> str:
    """An OS error as a message that names the file: 'cannot write run.mcap: File too large'."""
    where = f" {exc.filename}" if exc.filename else ""
    return f"cannot write{where}: {exc.strerror or exc}"
