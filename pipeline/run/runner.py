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
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..errors import EXIT_COMPLETE, EXIT_FAILED_RUN, EXIT_INTERRUPTED, PipelineError, RunInterrupted
from ..records import sinks
from ..records.base import Recorder, RecordingContext, ResultsRecord
from ..records.figure_worker import FigureWorker
from ..records.remote import RemoteRecorder
from ..records.report import write_report
from ..records.results_json import check_finite, results_dict, write_results
from ..records.visuals import urdf_visuals
from ..registry import RECORDERS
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


#: the recorders a run has by default (:data:`~pipeline.registry.RECORDERS`); ``rerun`` only where a Rerun mode is on
DEFAULT_RECORDERS = ("mcap", "rerun")

#: a recorder of a run: a name of :data:`~pipeline.registry.RECORDERS` (built in a process of its own), or a
#: factory ``context -> Recorder`` called in the run's process
RecorderChoice = str | Callable[[RecordingContext], Recorder]


def run_spec(
    spec: Spec,
    out: Path | None = None,
    *,
    rerun: str = "save",
    rerun_url: str | None = None,
    progress: Callable[[str], None] = print,
    logs: Path = Path("logs"),
    figures: FigureWorker | None = None,
    recorders: Sequence[RecorderChoice] = DEFAULT_RECORDERS,
) -> RunOutcome:
    """Run every stage of ``spec`` and record it. Never raises for a failed stage: see ``status``.

    ``figures``: the worker that draws the figures (one is started here if not given; it is closed
    before this returns). ``recorders``: names of :data:`~pipeline.registry.RECORDERS` (each in a process of
    its own; ``rerun`` is left out with ``rerun = "off"``) and factories of recorders in this process, each
    given the run's :class:`~pipeline.records.base.RecordingContext`."""
    if rerun not in RERUN_MODES:
        raise PipelineError(f"--rerun must be one of {', '.join(RERUN_MODES)} (got '{rerun}')")
    unknown = [r for r in recorders if isinstance(r, str) and r not in RECORDERS]
    if unknown:
        raise PipelineError(f"no recorder named {unknown[0]!r} (known: {', '.join(RECORDERS)})")
    sinks.check_destination(rerun, rerun_url)  # an unreachable server is bad input, like a bad spec
    check_room(Path(out) if out is not None else logs)  # a file-size limit or a disk that cannot hold any records
    res = build(spec)  # bad URDF or spec-vs-arm mismatch: before any directory is made
    run = _Run(spec, res, progress)
    with signals_end_the_run():
        run.execute(out, logs, rerun, rerun_url, figures=figures, recorders=recorders)
    run.finish()
    if run.received:
        progress(f"({', '.join(signal.Signals(s).name for s in run.received)} arrived while the records were finished)")
    assert run.run_dir is not None
    progress(f"{run.status}: {run.run_dir}" + (f" — {run.error}" if run.error else ""))
    return RunOutcome(run.run_dir, run.status, run.error, res, run.doc, run.code)


class _Run:
    """One run of a spec: its directory, its recorders and figures, its stages, and how it ends."""

    def __init__(self, spec: Spec, res: ExperimentResult, progress: Callable[[str], None]):
        self.spec, self.res, self.progress = spec, res, progress
        self.start_ns = time.time_ns()  #: where the recorded timeline's t = 0 lies
        self.cpu_start = time.process_time()
        self.status, self.code = "failed", EXIT_FAILED_RUN
        self.error: str | None = None
        self.recorders: list[Recorder] = []
        self.remote: dict[str, RemoteRecorder] = {}  #: the recorders in processes of their own, by name
        self.timeline: Timeline | None = None
        self.overview: list[str] = []  #: what ran and its headline numbers, line by line (the records' overview)
        self.run_dir: Path | None = None
        self.manifest: dict = {}
        self.received: list[int] = []
        self.figures: FigureWorker | None = None
        self.own_figures: FigureWorker | None = None  #: a worker this run started (and so closes)
        self.doc: dict = {}

    def execute(
        self,
        out: Path | None,
        logs: Path,
        rerun: str,
        rerun_url: str | None,
        *,
        figures: FigureWorker | None,
        recorders: Sequence[RecorderChoice],
    ) -> None:
        """Make the run directory, start the recorders and the figures, run the stages; how it ends is in
        :attr:`status`, :attr:`error` and :attr:`code` (never raised once the directory exists)."""
        try:
            self.open(out, logs)
            if figures is None:
                figures = self.own_figures = FigureWorker()
            self.figures = figures
            figures.folder = self.folder / "figures"
            self.start_recorders(self.context(rerun, rerun_url), recorders, rerun)
            self.stages()
            self.status, self.code = "complete", EXIT_COMPLETE
        except RunInterrupted as exc:
            if self.run_dir is None:
                raise
            self.status, self.error, self.code = "interrupted", _interrupted(exc.signum), exc.exit_code
        except KeyboardInterrupt:
            if self.run_dir is None:
                raise
            self.status, self.error, self.code = "interrupted", _interrupted(signal.SIGINT), EXIT_INTERRUPTED
        except PipelineError as exc:
            if self.run_dir is None:
                raise  # a taken --out: bad input, and no run
            self.error = str(exc)  # inside a run every error fails the run (exit 1)
        except OSError as exc:
            if self.run_dir is None:
                raise PipelineError(f"the run directory could not be made: {write_error(exc)}") from None
            self.error = write_error(exc)
        except Exception as exc:  # an unexpected failure must still leave a failed, finished run
            if self.run_dir is None:
                raise
            self.error = f"{type(exc).__name__}: {exc}"

    @property
    def folder(self) -> Path:
        assert self.run_dir is not None
        return self.run_dir

    def open(self, out: Path | None, logs: Path) -> None:
        """The run directory and its first files (spec.toml, manifest.json, results.json ``running``), or
        nothing: a signal meanwhile ends the run once they are there."""
        spec, res = self.spec, self.res
        with signals_deferred(self.received):
            self.run_dir, run_id = new_run_dir(spec, out, logs)
            self.progress(f"run {run_id}: {spec.name} → {self.run_dir}")
            (self.run_dir / "spec.toml").write_text(spec.as_run())
            self.manifest = _manifest(spec, run_id, _now())
            (self.run_dir / "manifest.json").write_text(json.dumps(self.manifest, indent=2) + "\n")
            write_results(self.run_dir / "results.json", results_dict("running", None, spec.name, res.arm))
        if self.received:  # a signal while the run directory was made: the run ends here, its records say so
            raise RunInterrupted(self.received.pop(0))
        if res.plant_urdf is not None and spec.plant.perturbed:
            (self.run_dir / "plant.urdf").write_bytes(res.plant_urdf)  # the plant the run was judged on

    def context(self, rerun: str, rerun_url: str | None) -> RecordingContext:
        """What the run's recorders are built from."""
        spec, arm, manifest = self.spec, self.res.arm, self.manifest
        attachments = [
            ("spec.toml", "application/toml", (self.folder / "spec.toml").read_bytes()),
            (spec.urdf.name, "application/xml", spec.urdf.read_bytes()),
        ]
        if self.res.plant_urdf is not None:
            attachments.append(("plant.urdf", "application/xml", self.res.plant_urdf))
        metadata = {
            "run_id": manifest["run_id"],
            "experiment": spec.name,
            "started": manifest["started"],
            "git_commit": manifest["git_commit"] or "",
            "python": manifest["python"],
            **{f"package.{k}": v or "" for k, v in manifest["packages"].items()},
        }
        return RecordingContext(
            folder=self.folder,
            run_id=manifest["run_id"],
            start_ns=self.start_ns,
            urdf=spec.urdf,
            body_names=arm.body_names,
            joint_names=arm.joint_names,
            body_parents=arm.body_parents,
            end_effector_bodies=arm.end_effector_bodies,
            visuals=urdf_visuals(spec.urdf, arm.body_names),
            metadata=metadata,
            attachments=tuple(attachments),
            rerun=rerun,
            rerun_url=rerun_url,
            flush_timeout=sinks.FLUSH_TIMEOUT,
        )

    def start_recorders(self, context: RecordingContext, chosen: Sequence[RecorderChoice], rerun: str) -> None:
        """Each recorder: a registry's in a process of its own, fed as the stages end; a factory's here."""
        for choice in chosen:
            if isinstance(choice, str):
                if choice == "rerun" and rerun == "off":
                    continue
                path = RECORDERS.path(choice)  # an object registered at run time: imported by its module's name
                factory = path or f"{RECORDERS[choice].__module__}:{RECORDERS[choice].__qualname__}"
                label = RECORDERS.about(choice) or f"the records of recorder {choice!r}"
                recorder = RemoteRecorder(label, f"{factory}.from_context", context)
                self.remote[choice] = recorder
                self.recorders.append(recorder)
            else:
                self.recorders.append(choice(context))
        self.timeline = Timeline(self.recorders)
        self.overview.append(_headline(self.res))
        self.timeline.summary(self.overview)

    def stages(self) -> None:
        """Every stage in order, each result recorded and its figures drawn as it ends."""
        res, timeline, worker = self.res, self.timeline, self.figures
        assert timeline is not None and worker is not None

        def after_stage(result: object) -> None:
            worker.update(res.snapshot())  # every figure whose stages are final, drawn while the stage is recorded
            timeline(result)

        def stage_line(line: str) -> None:
            self.progress(line)
            self.overview.append(line.split("] ", 1)[-1])  # "[k/n] stage: …" without its counter
            timeline.summary(self.overview)

        run_stages(res, after_stage, stage_line, heartbeat=self.progress)

    def failed(self, message: str) -> None:
        """A failure while the records are finished: the run fails (unless it ended otherwise already)."""
        self.error = self.error or message
        if self.status == "complete":
            self.status, self.code = "failed", EXIT_FAILED_RUN

    def finish(self) -> None:
        """Finish every record whatever arrives now: the recorders, the figures, results.json, report.md and
        manifest.json, each failure said in the run's error."""
        finishing = time.perf_counter()
        with signals_deferred(self.received):
            self.close_recorders()
            drawn = self.close_figures()
            self.res.durations["records"] = time.perf_counter() - finishing  # closing the files, figures, report
            self.write_documents(drawn)

    def close_recorders(self) -> None:
        if self.timeline is not None and (self.status != "complete" or self.error):
            with contextlib.suppress(Exception):  # the overview says how the run ended, if it can
                word = "failed" if self.status == "failed" else self.status
                self.timeline.summary([*self.overview, f"{word}: {self.error}"])
        for r in self.recorders:
            try:
                try:  # the results as they stand, inside the files that keep them: its status is this run's
                    r.record(ResultsRecord(json.dumps(self.res.results(self.status, self.error)).encode()), 0.0)
                finally:
                    r.close()
            except Exception as exc:
                self.failed(write_error(exc) if isinstance(exc, OSError) else f"closing {type(r).__name__}: {exc}")

    def close_figures(self) -> list[Path]:
        if self.figures is None:
            return []
        try:
            return self.figures.finish(self.res.snapshot())
        except Exception as exc:  # a full disk, an unwritable folder: the run's numbers still get written
            self.failed(f"figures: {write_error(exc) if isinstance(exc, OSError) else exc}")
            return []

    def write_documents(self, drawn: list[Path]) -> None:
        """results.json, report.md and manifest.json, the CPU of every process that ended."""
        res, run_dir = self.res, self.folder
        processes = {
            "run": time.process_time() - self.cpu_start,  # this process, from the run's start
            "figures": self.figures.cpu_s if self.figures is not None else None,
            **{name: recorder.cpu_s for name, recorder in self.remote.items()},
        }
        cpu = {k: v for k, v in processes.items() if v is not None}  # the workers that ended
        try:
            doc = res.results(self.status, self.error)
            check_finite(doc)
        except Exception as exc:  # numbers that cannot be written are a failed run, said as such
            self.failed(f"results: {exc}")
            doc = results_dict(self.status, self.error, self.spec.name)
        snapshot = res.snapshot()

        def report() -> None:
            write_report(run_dir / "report.md", snapshot, status=self.status, error=self.error, figures=drawn)

        def manifest() -> None:
            _write_manifest(run_dir, self.manifest, status=self.status, durations=res.durations, cpu=cpu)

        for name, write in (("report.md", report), ("manifest.json", manifest)):
            try:
                write()
            except Exception as exc:
                reason = write_error(exc) if isinstance(exc, OSError) else f"{type(exc).__name__}: {exc}"
                self.failed(f"{name}: {reason}")
                doc.update(status=self.status, error=self.error)
        if self.own_figures is not None:
            self.own_figures.close()
        self.doc = _finish_results(run_dir / "results.json", doc, self.spec.name)
        self.status, self.error = self.doc["status"], self.doc["error"]
        self.code = self.code if self.status != "failed" or self.code != EXIT_COMPLETE else EXIT_FAILED_RUN


def _write_manifest(run_dir: Path, manifest: dict, *, status: str, durations: dict, cpu: dict) -> None:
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
