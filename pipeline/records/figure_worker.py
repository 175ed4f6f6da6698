"""The run's figures, drawn by worker processes while the run goes on.

Drawing a figure costs more than most stages (matplotlib's import, text layout and PNG encoding:
about 3.5 s for the paper run on two cores), and none of it is needed until the report is written.
So a run starts a worker, ``python -m pipeline.records.figure_worker``, which imports matplotlib
while the stages run and then forks one copy of itself (two workers, one import). After each stage,
every figure whose inputs are final (:attr:`~pipeline.records.figure_kinds.FigureKind.needs`) is
queued for them with a pickled copy of the results (:class:`~pipeline.results.StageResults`: the
stages' own result objects, without the arm's Pinocchio model; their modules import neither scipy
nor Pinocchio, so neither does a worker that reads them); whichever worker is free takes the next
figure.
:meth:`FigureWorker.finish` waits for them.

The workers run at a lower priority (``nice`` +10), so they take the cores the run leaves idle, and
in a process group of their own. The worker is a plain subprocess fed through pipes (length-prefixed
pickles; a writer thread per worker, so a stage never waits for a worker to read), not a
``multiprocessing`` child: those import the caller's ``__main__`` again, which would run again a
researcher's script that calls the runner without a ``__main__`` guard. Workers ignore SIGINT (the
run decides what an interruption means, and the figures of finished stages are still drawn) and end
when their input closes. If they cannot start or die, their figures are drawn in the run's own
process (which would first have to import matplotlib: so while a worker lives, it draws every
figure).
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path
from pickle import UnpicklingError
from typing import IO, Any

from ..results import StageResults
from .transport import receive, send, wait_with_cpu


def _draw(res: StageResults, folder: Path, names: list[str]) -> list[Path]:
    if not names:
        return []  # without matplotlib's import
    from .figures import draw_figures

    return draw_figures(res, folder, names)


def serve(jobs: IO[bytes], replies: IO[bytes]) -> None:
    """One worker's loop: each job (results, folder, names) is drawn and answered with ("ok", paths) or
    ("error", message), until its input ends."""
    while True:
        try:
            res, folder, names = receive(jobs)
        except EOFError:
            return
        try:
            reply: tuple[str, Any] = ("ok", _draw(res, folder, names))
        except Exception as exc:
            reply = ("error", f"{type(exc).__name__}: {exc}" if not isinstance(exc, OSError) else exc)
        send(replies, reply)


def serve_all(jobs: IO[bytes], replies: IO[bytes], more: list[tuple[int, int]]) -> None:
    """The worker process: import matplotlib once, then fork a copy for each further (jobs, replies)
    pair of file descriptors, so that no copy pays for the import again; each serves its own pair, and
    this process waits for its copies before it returns."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(10)  # the run's own process comes first; the workers take the idle cores
    from . import figures  # noqa: F401  (matplotlib's import, while the run's stages go on)

    copies = []
    for k, (jobs_fd, replies_fd) in enumerate(more):
        pid = os.fork()
        if pid == 0:  # the copy: its own pipes only, so that each pipe ends with the process that holds it
            try:
                for fd in (jobs.fileno(), replies.fileno(), *(f for pair in more[k + 1 :] for f in pair)):
                    os.close(fd)
                with open(jobs_fd, "rb") as own_jobs, open(replies_fd, "wb") as own_replies:
                    serve(own_jobs, own_replies)
            finally:
                os._exit(0)  # whatever happened, the copy never goes on into its parent's code
        copies.append(pid)
        os.close(jobs_fd)
        os.close(replies_fd)
    serve(jobs, replies)
    replies.flush()
    for pid in copies:
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)


class _Channel:
    """The pipes to one worker (the process itself or one of its copies) and the thread that hands it jobs
    from the shared queue."""

    def __init__(self, jobs: queue.Queue[Any], send: IO[bytes], receive: IO[bytes]):
        self.jobs, self.send, self.receive = jobs, send, receive
        self.submitted: list[str] = []  #: figures it received, in order (one reply each)
        self.lost: list[str] = []  #: figures it could not receive or answer
        self.writer = threading.Thread(target=self._write, daemon=True)
        self.writer.start()

    def _write(self) -> None:
        """Hand jobs over until the end (None); a worker that is gone takes no more (the others do)."""
        while (job := self.jobs.get()) is not None:
            try:
                send(self.send, job)  # returns once the worker has read most of it: it is free
                self.submitted.append(job[2][0])
            except (OSError, ValueError):  # the worker is gone: finish() draws this one
                self.lost.append(job[2][0])
                return
        with contextlib.suppress(OSError):
            self.send.close()

    def replies(self) -> tuple[set[Path], BaseException | None]:
        """The figures it wrote and its first error, once its input is closed; what it never answered
        goes to :attr:`lost`."""
        self.writer.join()
        written: set[Path] = set()
        error: BaseException | None = None
        for name in self.submitted:
            try:
                status, value = receive(self.receive)
            except (EOFError, OSError, UnpicklingError):  # the worker died
                self.lost.append(name)
                continue
            if status == "ok":
                written.update(value)
            else:
                error = error or (value if isinstance(value, BaseException) else RuntimeError(value))
        return written, error

    def close(self) -> None:
        self.writer.join(timeout=60)
        for f in (self.send, self.receive):
            with contextlib.suppress(OSError):
                f.close()


def _spawn(copies: int) -> tuple[subprocess.Popen[bytes] | None, list[tuple[IO[bytes], IO[bytes]]]]:
    """Start the worker process with ``copies`` further pipe pairs; returns it and, per worker, this
    process's ends (jobs to send, replies to read). In its own process group, so that the process and
    its copies are killed together."""
    pairs, theirs = [], []
    for _ in range(copies):
        jobs_r, jobs_w = os.pipe()
        replies_r, replies_w = os.pipe()
        pairs.append((jobs_w, replies_r))
        theirs += [jobs_r, replies_w]
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "pipeline.records.figure_worker", *map(str, theirs)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            pass_fds=theirs,
            process_group=0,
        )
    except OSError:
        proc = None
    finally:
        for fd in theirs:
            os.close(fd)
    ends = [(os.fdopen(w, "wb"), os.fdopen(r, "rb")) for w, r in pairs]
    if proc is None:
        for w, r in ends:
            w.close()
            r.close()
        return None, []
    assert proc.stdin is not None and proc.stdout is not None
    return proc, [(proc.stdin, proc.stdout), *ends]


class FigureWorker:
    """Draws the figures of one run in ``processes`` workers (one process and its forked copies), each
    figure as soon as its stages are final: at the end of a run, the last stage's figures are drawn
    side by side."""

    def __init__(self, folder: Path | None = None, processes: int = 2):
        self.folder = folder if folder is not None else Path("figures")  #: where the figures go (set per run)
        self.sent: set[str] = set()
        self.pending: list[str] = []  #: figures to draw in the run's own process (no worker), at the end
        self.finished = False
        self.cpu_s: float | None = None  #: the workers' CPU seconds (user + system), once they have ended
        self._queue: queue.Queue[Any] = queue.Queue()
        self.proc, ends = _spawn(processes - 1)
        self.channels = [_Channel(self._queue, send, receive) for send, receive in ends]

    @property
    def submitted(self) -> list[str]:
        """The figures the workers received."""
        return [name for c in self.channels for name in c.submitted]

    @property
    def lost(self) -> list[str]:
        """The figures no worker could receive or answer (drawn in the run's own process at the end)."""
        return [name for c in self.channels for name in c.lost]

    def update(self, res: StageResults, final: bool = False) -> None:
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
        if not self.channels:
            self.pending += names
            return
        for name in names:
            self._queue.put((res, self.folder, [name]))

    def finish(self, res: StageResults) -> list[Path]:
        """Send what is left, collect the workers' figures (drawing here only those they could not), and
        return every figure written, in the report's order.

        A figure that failed raises its error here, after the others are finished."""
        from .figure_kinds import FIGURES

        self.update(res, final=True)
        for _ in self.channels:
            self._queue.put(None)  # one end for each writer
        error: BaseException | None = None
        written: set[Path] = set()
        for c in self.channels:
            drawn, failed = c.replies()
            written.update(drawn)
            error = error or failed
        left: list[str] = []  # jobs no worker took: every one of them had died
        while not self._queue.empty():
            job = self._queue.get_nowait()
            left += job[2] if job is not None else []
        try:  # what no worker drew: with no workers at all, every figure
            written.update(_draw(res, self.folder, self.pending + self.lost + left))
        except Exception as exc:  # a full disk: the workers' figures are still returned with the error
            error = error or exc
        self.finished = True
        self.close()
        if error is not None:
            raise error
        return [self.folder / k.name for k in FIGURES if self.folder / k.name in written]

    def close(self) -> None:
        """End the workers: after :meth:`finish` they have answered every job and end as their input closes;
        before (a run that ended early), nothing they draw is wanted and they are killed."""
        if self.proc is not None and not self.finished:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)  # the process and its copies; blocked writers end
        for _ in self.channels:
            self._queue.put(None)  # for a writer still waiting for jobs
        for c in self.channels:
            c.close()
        if self.proc is not None:
            try:
                _, self.cpu_s = wait_with_cpu(self.proc, timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                _, self.cpu_s = wait_with_cpu(self.proc)
            self.proc = None


if __name__ == "__main__":
    replies = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not reach the replies
    fds = [int(a) for a in sys.argv[1:]]
    serve_all(sys.stdin.buffer, replies, list(zip(fds[::2], fds[1::2])))
    os._exit(0)  # every figure is written and answered: matplotlib's teardown would only delay the run
