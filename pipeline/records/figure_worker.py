"""The run's figures, drawn in a second process while the run goes on.

Drawing a figure costs more than most stages (matplotlib's import, text layout and PNG encoding:
about 3.5 s for the paper run on two cores), and none of it is needed until the report is written.
So a run starts one worker, ``python -m pipeline.records.figure_worker``, which imports matplotlib
while the stages run. After each stage, every figure whose inputs are final
(:attr:`~pipeline.records.figures.FigureKind.needs`) is sent to it with a pickled copy of the
results (without the arm's Pinocchio model, which no figure draws from); :meth:`FigureWorker.finish`
draws what is left in the run's own process and collects the worker's figures.

The worker is a plain subprocess fed through its stdin (length-prefixed pickles; a writer thread,
so a stage never waits for the worker to read), not a ``multiprocessing`` child: those import the
caller's ``__main__`` again, which would run again a researcher's script that calls the runner
without a ``__main__`` guard. It ignores SIGINT (Ctrl-C reaches the whole process group; the run
decides what an interruption means, and the figures of finished stages are still drawn) and ends
when its stdin closes. If it cannot start or dies, its figures are drawn in the run's own process.
"""

from __future__ import annotations

import contextlib
import pickle
import queue
import signal
import struct
import subprocess
import sys
import threading
from dataclasses import replace
from pathlib import Path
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


def _draw(res: ExperimentResult, folder: Path, names: list[str]) -> list[Path]:
    from .figures import draw_figures

    return draw_figures(res, folder, names)


def serve(jobs: IO[bytes], replies: IO[bytes]) -> None:
    """The worker's loop: each job (results, folder, names) is drawn and answered with ("ok", paths) or
    ("error", message), until its input ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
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


class FigureWorker:
    """Draws the figures of one run in a worker process, each as soon as its stages are final.

    One job per figure. The writer thread hands a job over only once the worker has started to read
    it (a job is larger than a pipe's buffer), so at :meth:`finish` the jobs still queued are drawn by
    the run's own process while the worker draws the ones it has: the two share the last figures."""

    def __init__(self, folder: Path | None = None):
        self.folder = folder if folder is not None else Path("figures")  #: where the figures go (set per run)
        self.sent: set[str] = set()
        self.pending: list[str] = []  #: figures to draw in the run's own process, at the end
        self.submitted: list[str] = []  #: figures the worker received, in order (one reply each)
        self.lost: list[str] = []  #: figures the worker could not receive
        self.finished = False
        self._queue: queue.Queue[Any] = queue.Queue()
        try:
            self.proc: subprocess.Popen[bytes] | None = subprocess.Popen(
                [sys.executable, "-m", "pipeline.records.figure_worker"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
            )
        except OSError:
            self.proc = None
        self._writer = threading.Thread(target=self._write, daemon=True)
        self._writer.start()

    def _write(self) -> None:
        proc = self.proc
        while (job := self._queue.get()) is not None:
            if proc is None or proc.stdin is None:
                self.lost.append(job[2][0])
                continue
            try:
                _send(proc.stdin, job)
                self.submitted.append(job[2][0])
            except (OSError, ValueError):  # the worker is gone: finish() draws its share
                self.lost.append(job[2][0])
                proc = None
        if proc is not None and proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()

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
        if self.proc is None or final:
            self.pending += names
            return
        snapshot = replace(res, arm=None, plant=None)  # type: ignore[arg-type]
        for name in names:
            self._queue.put((snapshot, self.folder, [name]))

    def finish(self, res: ExperimentResult) -> list[Path]:
        """Draw what is left, collect the worker's figures, and return every figure written, in the report's order.

        A figure that failed raises its error here, after the others are finished."""
        from .figure_kinds import FIGURES

        self.update(res, final=True)
        while True:  # what the worker has not started on, this process draws
            try:
                job = self._queue.get_nowait()
            except queue.Empty:
                break
            self.pending += job[2]
        self._queue.put(None)
        error: BaseException | None = None
        written: set[Path] = set()
        try:
            written.update(_draw(res, self.folder, self.pending))
        except Exception as exc:  # a full disk: the worker's figures are still collected
            error = exc
        self._writer.join()
        for name in self.submitted:
            try:
                assert self.proc is not None and self.proc.stdout is not None
                status, value = _receive(self.proc.stdout)
            except (EOFError, OSError, AssertionError, pickle.UnpicklingError):  # the worker died
                self.lost.append(name)
                continue
            if status == "ok":
                written.update(value)
            else:
                error = error or (value if isinstance(value, BaseException) else RuntimeError(value))
        try:
            written.update(_draw(res, self.folder, self.lost))
        except Exception as exc:
            error = error or exc
        self.finished = True
        self.close()
        if error is not None:
            raise error
        return [self.folder / k.name for k in FIGURES if self.folder / k.name in written]

    def close(self) -> None:
        """End the worker: after :meth:`finish` it has answered every job and ends as its input closes;
        before (a run that ended early), nothing it draws is wanted and it is killed."""
        if self._writer.is_alive():
            self._queue.put(None)
            if not self.finished and self.proc is not None:
                self.proc.kill()  # a writer blocked on a full pipe ends with it
            self._writer.join(timeout=60)
        if self.proc is not None:
            if not self.finished:
                self.proc.kill()
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            if self.proc.stdout is not None:
                self.proc.stdout.close()
            self.proc = None


if __name__ == "__main__":
    replies = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not reach the replies
    serve(sys.stdin.buffer, replies)
