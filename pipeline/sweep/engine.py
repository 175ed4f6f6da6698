"""Run a sweep on Dask: a local cluster by default, or any scheduler address.

Sweep directory (``logs/<experiment>/<UTC time>-<id>/`` or ``--out``): ``spec.toml`` (the spec
as swept), ``manifest.json`` (status ``running`` until the end; one entry per session),
``rows/`` (a Parquet part per finished batch), and once every task has a row ``sweep.parquet``,
``report.md``, ``figures/``, ``sweep.mcap`` and ``sweep.rrd``.

Work. The pending tasks go out in batches (:func:`batch_size`: about eight per worker, so
scheduling stays a small share and a lost worker costs little), each batch one Dask task of
:func:`pipeline.sweep.batch.run_batch`. Rows are written as batches finish; a worker that dies
has its batches run again elsewhere (Dask's own rescheduling); a batch whose worker died too
often is a set of failed rows. ``--resume DIR`` runs only the tasks without a row.

Endings. ``complete``: every task has a row and every record is written. ``interrupted`` (exit
128 + the signal, or 130): a signal, a lost scheduler, or a cluster without a worker for
``--worker-timeout`` seconds; the tasks it held have no rows. ``failed`` (exit 1): the rows are
all there but a record could not be written (a full disk, a file-size limit) or the live stream
was lost; ``--resume`` writes the records. The manifest holds the ending in every case.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import logging
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import EXIT_COMPLETE, EXIT_FAILED_RUN, EXIT_INTERRUPTED, PipelineError, RunInterrupted, SpecError
from ..model.load import load_arm
from ..records.sinks import check_destination
from ..run.runner import new_run_dir, write_error
from ..run.signals import signals_deferred, signals_end_the_run
from ..run.spec import Spec, check_against_arm, load_spec
from .batch import BatchResult, run_batch
from .live import LiveAtlas
from .outputs import write_sweep_records
from .table import DAMAGED, TABLE, RowWriter, done_tasks, set_aside_damaged, table_rows, write_table
from .task import robot_key

MANIFEST = "manifest.json"
BATCHES_PER_WORKER = 8
#: how long [s] a sweep waits for a worker when its cluster has none before it ends interrupted
WORKER_TIMEOUT = 120.0
#: how often [s] the sweep looks at the cluster while no batch finishes
POLL = 1.0
#: an atlas batch of 256 starts (four blocks) takes 1–3 s; its rows are one part on disk, written
#: in half the time per row of a part of 64 (measured: 0.17 against 0.35 ms)
MAX_BATCH = 256


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` returns."""

    sweep_dir: Path
    status: str  #: "complete", "interrupted", or "failed" (its records could not be written)
    tasks: int
    failed: int  #: rows with status "failed"
    exit_code: int
    wall_seconds: float  #: this session
    task_seconds: float  #: inside the tasks, summed over workers (this session)
    workers: int


def batch_size(pending: int, workers: int) -> int:
    """Tasks per Dask task: about :data:`BATCHES_PER_WORKER` batches per worker, at most :data:`MAX_BATCH`."""
    return max(1, min(MAX_BATCH, math.ceil(pending / (BATCHES_PER_WORKER * max(workers, 1)))))


class Progress:
    """Tasks done, rate and time left, on one line (a TTY) or a line every few seconds."""

    def __init__(self, total: int, done: int, write: Callable[[str], None] | None = None):
        self.total, self.done, self.failed = total, done, 0
        self.start, self.first = time.perf_counter(), done
        self.tty = write is None and sys.stderr.isatty()
        self.write = write or (lambda s: print(s, file=sys.stderr, end="\r" if self.tty else "\n", flush=True))
        self.shown = 0.0

    def update(self, rows: int, failed: int) -> None:
        self.done += rows
        self.failed += failed
        now = time.perf_counter()
        if self.tty or now - self.shown >= 5.0 or self.done == self.total:
            self.shown = now
            self.write(self.line(now))

    def line(self, now: float) -> str:
        elapsed = now - self.start
        rate = (self.done - self.first) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        eta = "?" if not math.isfinite(left) else f"{int(left // 60)}m{int(left % 60):02d}s"
        return (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} tasks · {rate:.1f}/s · "
            f"{eta} left · {self.failed} failed"
        )


def _check_tasks(spec: Spec) -> list[tuple[int, Spec]]:
    """Every task, checked against its arm (joint count, limits), each distinct URDF loaded once."""

    tasks = spec.tasks()
    arms: dict[tuple[Path, tuple[Any, ...]], Any] = {}
    for index, task in tasks:
        key = (task.urdf, robot_key(task))
        if key not in arms:
            ends, model, locked, kind = key[1]
            arms[key] = load_arm(task.urdf, ends, model=model, locked=dict(locked), task=kind)
        arm = arms[key]
        try:
            check_against_arm(task, arm.joint_names, arm.joint_limits.tolist())
        except SpecError as exc:
            raise SpecError(f"sweep task {index}: {exc}") from None
    return tasks


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def check_scheduler(address: str) -> None:
    """A scheduler address that nothing answers at is bad input, found before any directory is made."""
    import socket
    from urllib.parse import urlparse

    url = urlparse(address if "://" in address else f"tcp://{address}")
    if url.scheme not in ("tcp", "tls") or url.hostname is None or url.port is None:
        raise PipelineError(f"--scheduler must be tcp://HOST:PORT (got '{address}')")
    try:
        socket.create_connection((url.hostname, url.port), timeout=5).close()
    except OSError as exc:
        raise _no_scheduler(address, exc.strerror or str(exc)) from None


def _no_scheduler(address: str, reason: str) -> PipelineError:
    return PipelineError(
        f"--scheduler {address}: no Dask scheduler answers there ({reason}); start one with "
        "`dask scheduler` (or dask-jobqueue / dask-kubernetes) and pass its tcp:// address"
    )


def _client(workers: int | None, scheduler: str | None) -> tuple[Any, Any, str | None]:
    """(client, local cluster or None, the cluster's scratch folder or None): a local cluster's workers keep their
    scratch space in a temporary folder of their own, which the sweep removes with the cluster (Dask's default,
    ``dask-scratch-space`` in the system's temporary folder, would stay)."""
    from distributed import Client, LocalCluster

    # Dask's own account of a lost scheduler or worker (its comms closing, tracebacks of the client's
    # reconnection attempts) is not for the researcher: the sweep says what happened, once, in its own
    # words (ClusterLost, failed rows); every failure reaches it through the futures
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None, None
        except (OSError, TimeoutError) as exc:
            raise _no_scheduler(scheduler, str(exc)) from None
    # Dask's defaults for worker processes cost these numpy-heavy tasks about a third: a statistical
    # profiler sampling every 10 ms, and MALLOC_TRIM_THRESHOLD_ = 64 kB, which hands every large
    # temporary array back to the system (measured: 45 → 61 ms per atlas task). One thread per worker.
    import dask

    environ = {
        k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items() if k != "MALLOC_TRIM_THRESHOLD_"
    }
    dask.config.set({"distributed.worker.profile.enabled": False, "distributed.nanny.pre-spawn-environ": environ})
    scratch = tempfile.mkdtemp(prefix="pipeline-dask-")
    dask.config.set({"temporary-directory": scratch})  # the scheduler's and the nannies' scratch too
    cluster = LocalCluster(
        local_directory=scratch,
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.CRITICAL,
        preload=["pipeline.sweep.worker_setup"],  # Ctrl-C to the process group is the sweep's alone
    )
    return Client(cluster), cluster, scratch


def open_sweep_dir(spec: Spec | None, out: Path | None, resume: Path | None, logs: Path) -> tuple[Spec, Path, str]:
    """The sweep's spec and directory, new or resumed, and its id; nothing is written yet."""

    if resume is None:
        assert spec is not None
        if spec.sweep is None:
            raise PipelineError(f"{spec.path} has no [sweep] section: run it with `python -m pipeline run`")
        _check_tasks(spec)  # before any directory is made
        sweep_dir, sweep_id = new_run_dir(spec, out, logs)
        return spec, sweep_dir, sweep_id
    manifest_path = resume / MANIFEST
    if not (resume / "spec.toml").is_file() or not manifest_path.is_file():
        raise PipelineError(f"--resume {resume}: not a sweep directory (no spec.toml and manifest.json)")
    manifest = _read_manifest(resume)
    if manifest.get("kind") != "sweep":
        raise PipelineError(f"--resume {resume}: a run directory, not a sweep's")
    if not (isinstance(manifest.get("sweep_id"), str) and isinstance(manifest.get("sessions"), list)):
        raise PipelineError(
            f"--resume {resume}: {MANIFEST} has no sweep_id or sessions list; it is damaged (its rows are kept): "
            "restore it, or start a new sweep"
        )
    stored = load_spec(resume / "spec.toml")
    if spec is not None and spec.as_run() != stored.as_run():
        raise PipelineError(
            f"--resume {resume}: the sweep there was made from a different spec; resume it without SPEC "
            f"(`python -m pipeline sweep --resume {resume}`) or start a new sweep"
        )
    _check_tasks(stored)
    return stored, resume, manifest["sweep_id"]


def _read_manifest(folder: Path) -> dict[str, Any]:
    """A sweep directory's manifest as a JSON object, or PipelineError naming the damage."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise PipelineError(
            f"--resume {folder}: {MANIFEST} cannot be read ({exc}); it is damaged (its rows are kept): restore it, "
            "or start a new sweep"
        ) from None
    if not isinstance(manifest, dict):
        raise PipelineError(f"--resume {folder}: {MANIFEST} is not a JSON object; it is damaged: restore it")
    return manifest


@contextlib.contextmanager
def _one_session(folder: Path) -> Iterator[None]:
    """Hold the sweep directory for this session (an advisory lock on the directory itself): a second
    session on the same sweep, a resume while it runs, is refused."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise PipelineError(
                f"{folder}: another session is running this sweep; wait for it to end (or stop it), then "
                f"`--resume {folder}`"
            ) from None
        yield
    finally:
        os.close(fd)  # the lock goes with the descriptor


def run_sweep(
    spec: Spec | None,
    out: Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: Path | None = None,
    rerun: str = "save",
    rerun_url: str | None = None,
    progress: Callable[[str], None] = print,
    logs: Path = Path("logs"),
    bar: Callable[[str], None] | None = None,
    worker_timeout: float = WORKER_TIMEOUT,
) -> SweepOutcome:
    """Run (or resume) a sweep; see the module doc. Bad input raises before any work.

    However it ends (complete, a signal, a lost cluster, records that cannot be written, a live
    stream that is lost), the manifest gets the final status: a sweep is ``complete`` only when
    every task has a row and every record was written."""
    if workers is not None and scheduler is not None:
        raise PipelineError("--workers starts a local cluster; with --scheduler the cluster has its own workers")
    if rerun not in ("save", "connect", "off"):
        raise PipelineError(f"--rerun must be save, connect or off for a sweep (got '{rerun}')")
    if not (math.isfinite(worker_timeout) and worker_timeout > 0):
        raise PipelineError(f"--worker-timeout must be a positive number of seconds (got {worker_timeout})")
    check_destination(rerun, rerun_url)
    if scheduler is not None:
        check_scheduler(scheduler)
    spec, sweep_dir, sweep_id = open_sweep_dir(spec, out, resume, logs)
    assert spec.sweep is not None
    with _one_session(sweep_dir):
        return _session(
            spec,
            sweep_dir,
            sweep_id,
            resume=resume,
            scheduler=scheduler,
            workers=workers,
            rerun=rerun,
            rerun_url=rerun_url,
            worker_timeout=worker_timeout,
            progress=progress,
            bar=bar,
        )


def _session(
    spec: Spec,
    sweep_dir: Path,
    sweep_id: str,
    *,
    resume: Path | None,
    scheduler: str | None,
    workers: int | None,
    rerun: str,
    rerun_url: str | None,
    worker_timeout: float,
    progress: Callable[[str], None],
    bar: Callable[[str], None] | None,
) -> SweepOutcome:
    """One session of a sweep whose directory this process holds."""
    assert spec.sweep is not None
    if _status(sweep_dir) == "complete":
        progress(f"the sweep in {sweep_dir} is complete ({spec.sweep.count} tasks); nothing to run")
        return SweepOutcome(sweep_dir, "complete", spec.sweep.count, 0, EXIT_COMPLETE, 0.0, 0.0, 0)
    sweep = _Sweep(spec, sweep_dir, sweep_id, progress)
    sweep.open(resume, scheduler)
    started = time.perf_counter()
    live = None
    try:
        with signals_end_the_run():
            pending = sweep.pending(bar)
            live = LiveAtlas(spec, sweep_id, rerun, rerun_url) if rerun == "connect" else None
            sweep.compute(pending, workers, scheduler, live, worker_timeout=worker_timeout)
            sweep.records(rrd=rerun != "off")
    except (RunInterrupted, KeyboardInterrupt) as exc:
        sweep.ended("interrupted", exc.exit_code if isinstance(exc, RunInterrupted) else EXIT_INTERRUPTED)
    except Exception as exc:  # a record that cannot be written (a full disk, a file-size limit), or a bug
        sweep.ended("failed", EXIT_FAILED_RUN, write_error(exc) if isinstance(exc, OSError) else f"{exc}")
    finally:
        if live is not None:
            try:
                live.close()
            except PipelineError as exc:  # the viewer went away: the rows and records are kept, the stream is not
                if sweep.status == "complete":
                    sweep.ended("failed", EXIT_FAILED_RUN, f"the live atlas: {exc}")
    return sweep.finish(time.perf_counter() - started)


def _status(sweep_dir: Path) -> str | None:
    """The status a sweep directory's manifest records (None for a new one)."""
    return _read_manifest(sweep_dir).get("status") if (sweep_dir / MANIFEST).exists() else None


class _Sweep:
    """One session of a sweep: its manifest, the tasks it runs, the cluster, and how it ends."""

    def __init__(self, spec: Spec, folder: Path, sweep_id: str, progress: Callable[[str], None]):
        assert spec.sweep is not None
        self.spec, self.plan, self.folder, self.sweep_id, self.progress = spec, spec.sweep, folder, sweep_id, progress
        self.manifest: dict[str, Any] = {}
        self.session: dict[str, Any] = {}
        self.status, self.code, self.task_seconds, self.workers = "interrupted", EXIT_INTERRUPTED, 0.0, 0
        self.rows = 0
        self.writer = RowWriter(folder)
        self.bar = Progress(self.plan.count, 0, None)

    def open(self, resume: Path | None, scheduler: str | None) -> None:
        """The manifest with this session in it, ``running``; spec.toml for a new sweep."""
        path = self.folder / MANIFEST
        if resume is None:
            (self.folder / "spec.toml").write_text(self.spec.as_run())
            self.manifest = {"kind": "sweep", "sweep_id": self.sweep_id, "experiment": self.spec.name, "sessions": []}
        else:
            self.manifest = json.loads(path.read_text())
        self.session = {"started": _now(), "status": "running", "scheduler": scheduler or "local"}
        self.manifest["sessions"].append(self.session)
        self.manifest.update(status="running", tasks=self.plan.count)
        path.write_text(json.dumps(self.manifest, indent=2) + "\n")

    def pending(self, bar: Callable[[str], None] | None) -> list[tuple[int, dict[str, Any]]]:
        """The tasks no readable part holds yet (a damaged part set aside first: its tasks run again)."""
        for part in set_aside_damaged(self.folder, self.plan.count):
            self.progress(f"{part}: cannot be read as the plan's rows; set aside as {DAMAGED}, its tasks run again")
        done = done_tasks(self.folder)
        pending = [(i, v) for i, v in self.plan.tasks() if i not in done]
        count, name = self.plan.count, self.spec.name
        self.progress(f"sweep {self.sweep_id}: {name}, {count} tasks ({len(done)} done before) → {self.folder}")
        self.bar = Progress(self.plan.count, len(done), bar)
        return pending

    def compute(
        self,
        pending: list[tuple[int, dict[str, Any]]],
        workers: int | None,
        scheduler: str | None,
        live: Any,
        *,
        worker_timeout: float,
    ) -> None:
        """The pending tasks on the cluster, each batch's rows written as it finishes; a lost cluster ends
        it interrupted (signals and write errors are raised)."""
        client = cluster = scratch = None
        try:
            if pending:
                client, cluster, scratch = _client(workers, scheduler)
                self.workers = len(client.scheduler_info()["workers"]) or 1
                size = batch_size(len(pending), self.workers)
                self.session.update(workers=self.workers, batch=size)
                base, path = self.spec.replace({}).as_run(), str(self.spec.path)  # without [sweep], paths absolute
                watch = _Watch(client, worker_timeout, self.progress)
                self.task_seconds = _compute(
                    client,
                    base,
                    path,
                    pending,
                    size=size,
                    plan=self.plan,
                    writer=self.writer,
                    bar=self.bar,
                    live=live,
                    watch=watch,
                )
            self.status, self.code = "complete", EXIT_COMPLETE
        except ClusterLost as exc:
            self.ended("interrupted", EXIT_INTERRUPTED, str(exc))
            self.progress(f"{exc}; the tasks it held have no rows")
        finally:
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)

    def records(self, rrd: bool) -> None:
        """The table (kept if an earlier session wrote it whole) and the sweep's records, once every task
        has a row."""
        if self.status != "complete":
            return
        whole = (self.folder / TABLE).exists()
        self.rows = table_rows(self.folder) if whole else write_table(self.folder, self.plan.column_names)
        write_sweep_records(self.spec, self.folder, self.sweep_id, rrd=rrd)

    def ended(self, status: str, code: int, error: str | None = None) -> None:
        self.status, self.code = status, code
        if error is not None:
            self.session.update(error=error)

    def finish(self, wall: float) -> SweepOutcome:
        """The manifest's final status (ending signals held off while it is written) and what is said."""
        self.session.update(ended=_now(), status=self.status, wall_seconds=wall, task_seconds=self.task_seconds)
        self.manifest.update(status=self.status)
        received: list[int] = []
        with signals_deferred(received):
            (self.folder / MANIFEST).write_text(json.dumps(self.manifest, indent=2) + "\n")
        if self.status == "complete":
            self.progress(f"complete: {self.folder} ({self.rows} rows, {self.bar.failed} failed this session)")
        elif self.status == "failed":
            self.progress(
                f"failed: {self.session.get('error')} — the rows are kept in {self.folder}; free the room or fix "
                f"the cause, then `--resume {self.folder}` writes the records"
            )
        else:
            self.progress(
                f"interrupted: {self.folder} — the rows written so far are kept; `--resume {self.folder}` runs the rest"
            )
        return SweepOutcome(
            self.folder, self.status, self.plan.count, self.bar.failed, self.code, wall, self.task_seconds, self.workers
        )


class _Watch:
    """Whether a cluster that finishes no batch still has a worker; one without any for ``timeout``
    seconds is lost (said once when it starts waiting)."""

    def __init__(self, client: Any, timeout: float, progress: Callable[[str], None]):
        self.client, self.timeout, self.progress = client, timeout, progress
        self.since: float | None = None

    def idle(self) -> None:
        """Called when no batch finished within :data:`POLL` seconds; raises :class:`ClusterLost`."""
        if self.client.scheduler_info().get("workers"):
            self.since = None
            return
        now = time.monotonic()
        if self.since is None:
            self.since = now
            self.progress(f"the cluster has no worker; waiting up to {self.timeout:g} s for one (--worker-timeout)")
        elif now - self.since >= self.timeout:
            raise ClusterLost(f"the cluster had no worker for {self.timeout:g} s")


#: the reason Dask gives for the futures of a client whose scheduler went away
LOST = "scheduler-connection-lost"


class ClusterLost(Exception):
    """The cluster went away mid-sweep: its lost tasks are no answers (no rows), and ``--resume`` runs them."""


def _compute(
    client: Any,
    base: str,
    path: str,
    pending: list[tuple[int, dict[str, Any]]],
    *,
    size: int,
    plan: Any,
    writer: RowWriter,
    bar: Progress,
    live: Any,
    watch: _Watch,
) -> float:
    """Submit the batches, write each one's rows as it finishes; the seconds spent inside tasks."""
    from distributed import wait
    from distributed.client import FuturesCancelledError

    batches = {}
    for k in range(0, len(pending), size):
        chunk = pending[k : k + size]
        key = f"sweep-batch-{chunk[0][0]}-{writer.session}"
        batches[client.submit(run_batch, base, path, chunk, plan.stages, pure=False, key=key)] = chunk
    seconds = 0.0
    while batches:
        try:
            finished = wait(list(batches), timeout=POLL, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            watch.idle()
            continue
        except FuturesCancelledError as exc:  # the scheduler went away (or cancelled a batch: failed rows)
            if any(group.reason == LOST for group in exc.error_groups):
                raise ClusterLost(f"the Dask scheduler's connection was lost ({LOST})") from None
            finished = {future for future in batches if future.cancelled()}
        for future in finished:
            seconds += _take(future, batches.pop(future), plan=plan, writer=writer, bar=bar, live=live)
    return seconds


def _take(
    future: Any, chunk: list[tuple[int, dict[str, Any]]], *, plan: Any, writer: RowWriter, bar: Progress, live: Any
) -> float:
    """A finished batch's rows written (failed rows where the batch itself could not run); its seconds.
    A result that cannot be fetched because the connection is gone is no answer: :class:`ClusterLost`."""
    from distributed.comm.core import CommClosedError

    seconds = 0.0
    try:
        result: BatchResult = future.result()
        rows, seconds = result.rows, result.seconds
    except Exception as exc:  # the batch itself could not run (a worker died too often), or the cluster is gone
        if getattr(exc, "reason", None) == LOST or isinstance(exc, (CommClosedError, OSError)):
            raise ClusterLost(f"the Dask scheduler's connection was lost ({type(exc).__name__}: {exc})") from None
        rows = [{"task": i, "status": "failed", "error": f"{type(exc).__name__}: {exc}"} for i, _ in chunk]
    rows = [{**row, **plan.columns(row["task"])} for row in rows]
    writer.write(rows)
    if live is not None:
        live.add(rows)
    bar.update(len(rows), sum(r["status"] == "failed" for r in rows))
    future.release()
    return seconds
