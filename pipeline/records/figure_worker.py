"""The run's figures, drawn in a second process while the run goes on.

Drawing a figure costs more than most stages (matplotlib's import, text layout and PNG encoding:
about 3.5 s for the paper run on two cores), and none of it is needed until the report is written.
So a run starts two workers, ``python -m pipeline.records.figure_worker``, which import matplotlib
while the stages run. After each stage, every figure whose inputs are final
(:attr:`~pipeline.records.figures.FigureKind.needs`) is sent to it with a pickled copy of the
results as plain data (:func:`plain`: without the arm's Pinocchio model, and with the stages' result
objects as namespaces of their fields and properties, so that the worker imports neither scipy nor
Pinocchio to read them); :meth:`FigureWorker.finish` waits for the worker's figures.

The worker is a plain subprocess fed through its stdin (length-prefixed pickles; a writer thread,
so a stage never waits for the worker to read), not a ``multiprocessing`` child: those import the
caller's ``__main__`` again, which would run again a researcher's script that calls the runner
without a ``__main__`` guard. It ignores SIGINT (Ctrl-C reaches the whole process group; the run
decides what an interruption means, and the figures of finished stages are still drawn) and ends
when its stdin closes. If it cannot start or dies, its figures are drawn in the run's own process
(which would first have to import matplotlib: so while the worker lives, it draws every figure).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
import queue
import signal
import struct
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..run.experiment import ExperimentResult

_HEADER = struct.Struct("<Q")


def _send(stream: IO[bytes], obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _receive(stream: IO[bytes]) -> Any:
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        raise EOFError
    (size,) = _HEADER.unpack(header)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError
    return pickle.loads(data)


#: modules whose result objects :func:`plain` turns into namespaces (they import scipy or Pinocchio)
_COMPUTING = ("pipeline.run.experiment", "pipeline.stages.", "pipeline.model.")


def plain(obj: Any) -> Any:
    """``obj`` as the figures read it, picklable without the computing modules: each dataclass of a stage
    result (:data:`_COMPUTING`) becomes a ``SimpleNamespace`` of its fields and of its properties'
    values, lists, tuples and dicts are copied through, the arm models (not dataclasses) are dropped,
    and the rest (numbers, arrays, the spec, loops) is kept as it is."""
    cls = type(obj)
    if cls.__module__.startswith(_COMPUTING):
        if not dataclasses.is_dataclass(obj):
            return None  # FreeFloatingArm: no figure draws from the model
        out = SimpleNamespace(**{f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)})
        for name in {n for k in cls.__mro__ for n, v in vars(k).items() if isinstance(v, property)}:
            with contextlib.suppress(Exception):  # a property that cannot be read is left out
                setattr(out, name, plain(getattr(obj, name)))
        return out
    if cls in (list, tuple):
        return cls(plain(x) for x in obj)
    if cls is dict:
        return {k: plain(v) for k, v in obj.items()}
    return obj


def _draw(res: ExperimentResult, folder: Path, names: list[str]) -> list[Path]:
    if not names:
        return []  # without matplotlib's import
    from .figures import draw_figures

    return draw_figures(res, folder, names)


def serve(jobs: IO[bytes], replies: IO[bytes]) -> None:
    """The worker's loop: each job (results, folder, names) is drawn and answered with ("ok", paths) or
    ("error", message), until its input ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(10)  # the run's own process comes first; the workers take the idle cores
    from . import figures  # noqa: F401  (matplotlib's import, while the run's stages go on)

    while True:
        try:
            res, folder, names = _receive(jobs)
        except EOFError:
            return
        try:
            reply: tuple[str, Any] = ("ok", _draw(res, folder, names))
        except Exception as exc:
            reply = ("error", f"{type(exc).__name__}: {exc}" if not isinstance(exc, OSError) else exc)
        _send(replies, reply)


class _Process:
    """One worker process and the thread that feeds it jobs from the shared queue."""

    def __init__(self, jobs: queue.Queue[Any]):
        self.jobs = jobs
        self.submitted: list[str] = []  #: figures it received, in order (one reply each)
        self.lost: list[str] = []  #: figures it could not receive
        try:
            self.proc: subprocess.Popen[bytes] | None = subprocess.Popen(
                [sys.executable, "-m", "pipeline.records.figure_worker"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
            )
        except OSError:
            self.proc = None
        self.writer = threading.Thread(target=self._write, daemon=True)
        self.writer.start()

    def _write(self) -> None:
        """Hand jobs over until the end (None); a process that is gone takes no more (the others do)."""
        proc = self.proc
        if proc is None or proc.stdin is None:
            return
        while (job := self.jobs.get()) is not None:
            try:
                _send(proc.stdin, job)  # returns once the process has read most of it: it is free
                self.submitted.append(job[2][0])
            except (OSError, ValueError):  # the process is gone: finish() draws this one
                self.lost.append(job[2][0])
                return
        with contextlib.suppress(OSError):
            proc.stdin.close()

    def replies(self) -> tuple[set[Path], BaseException | None]:
        """The figures it wrote and its first error, once its input is closed; what it never answered
        goes to :attr:`lost`."""
        self.writer.join()
        written: set[Path] = set()
        error: BaseException | None = None
        for name in self.submitted:
            try:
                assert self.proc is not None and self.proc.stdout is not None
                status, value = _receive(self.proc.stdout)
            except (EOFError, OSError, AssertionError, pickle.UnpicklingError):  # the process died
                self.lost.append(name)
                continue
            if status == "ok":
                written.update(value)
            else:
                error = error or (value if isinstance(value, BaseException) else RuntimeError(value))
        return written, error

    def close(self, finished: bool) -> None:
        if self.writer.is_alive():
            if not finished and self.proc is not None:
                self.proc.kill()  # a writer blocked on a full pipe ends with it
            self.writer.join(timeout=60)
        if self.proc is not None:
            if not finished:
                self.proc.kill()
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            if self.proc.stdout is not None:
                self.proc.stdout.close()
            self.proc = None


class FigureWorker:
    """Draws the figures of one run in ``processes`` worker processes, each figure as soon as its stages
    are final.

    One job per figure, in one queue; each process has a thread that takes the next job when the process
    is free and hands it over (a job is larger than a pipe's buffer, and a stage must not wait for a
    worker to read it). The workers run at a lower priority (``nice`` +10): they use the cores the run
    leaves idle, and slow its stages little while they import matplotlib. Two processes by default: at
    the end of a run, the last stage's figures are drawn side by side."""

    def __init__(self, folder: Path | None = None, processes: int = 2):
        self.folder = folder if folder is not None else Path("figures")  #: where the figures go (set per run)
        self.sent: set[str] = set()
        self.pending: list[str] = []  #: figures to draw in the run's own process (no worker), at the end
        self.finished = False
        self._queue: queue.Queue[Any] = queue.Queue()
        self.processes = [p for p in (_Process(self._queue) for _ in range(processes)) if p.proc is not None]

    @property
    def submitted(self) -> list[str]:
        """The figures the workers received."""
        return [name for p in self.processes for name in p.submitted]

    @property
    def lost(self) -> list[str]:
        """The figures no worker could receive or answer (drawn in the run's own process at the end)."""
        return [name for p in self.processes for name in p.lost]

    def update(self, res: ExperimentResult, final: bool = False) -> None:
        """Send every figure whose inputs are all in ``res`` (or, when ``final``, every figure it allows)."""
        from .figure_kinds import FIGURES

        names = [
            k.name
            for k in FIGURES
            if k.name not in self.sent
            and k.ready(res)
            and (final or all(getattr(res, field) is not None for field in k.needs))
        ]
        if not names:
            return
        self.sent.update(names)
        if not self.processes:
            self.pending += names
            return
        snapshot = plain(res)
        for name in names:
            self._queue.put((snapshot, self.folder, [name]))

    def finish(self, res: ExperimentResult) -> list[Path]:
        """Send what is left, collect the workers' figures (drawing here only those they could not), and
        return every figure written, in the report's order.

        A figure that failed raises its error here, after the others are finished."""
        from .figure_kinds import FIGURES

        self.update(res, final=True)
        for _ in self.processes:
            self._queue.put(None)  # one end for each writer
        error: BaseException | None = None
        written: set[Path] = set()
        try:
            written.update(_draw(res, self.folder, self.pending))
        except Exception as exc:  # a full disk: the workers' figures are still collected
            error = exc
        for p in self.processes:
            drawn, failed = p.replies()
            written.update(drawn)
            error = error or failed
        left: list[str] = []  # jobs no worker took: every one of them had died
        while not self._queue.empty():
            job = self._queue.get_nowait()
            left += job[2] if job is not None else []
        try:
            written.update(_draw(res, self.folder, self.lost + left))
        except Exception as exc:
            error = error or exc
        self.finished = True
        self.close()
        if error is not None:
            raise error
        return [self.folder / k.name for k in FIGURES if self.folder / k.name in written]

    def close(self) -> None:
        """End the workers: after :meth:`finish` they have answered every job and end as their input closes;
        before (a run that ended early), nothing they draw is wanted and they are killed."""
        for _ in self.processes:
            self._queue.put(None)  # for a writer still waiting for jobs
        for p in self.processes:
            p.close(self.finished)


if __name__ == "__main__":
    replies = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not reach the replies
    serve(sys.stdin.buffer, replies)
    replies.flush()
    os._exit(0)  # every figure is written and answered: matplotlib's teardown would only delay the run
