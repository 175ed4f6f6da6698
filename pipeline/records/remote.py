"""A recorder in a process of its own, so that recording one stage overlaps the next.

Writing run.mcap and run.rrd costs the run's own process about as much as the stages it records
(the Rerun SDK's import alone is about 1 s, MCAP's Python writer about 0.7 s for the paper run).
So the runner builds each recorder in a child process, ``python -m pipeline.records.remote``, and
sends it the record items (numpy-only dataclasses: :mod:`pipeline.records.base`) through a
pipe, in order; a writer thread does the sending, so a stage never waits for the child to read.

The child imports only the recorder's module (neither scipy nor Pinocchio), runs at ``nice`` +10
in a process group of its own and ignores SIGINT: the run decides what an interruption means. It
closes its recorder when told to or when its input ends (the run's process died), so the file is
finished either way. The first error of a call (a full disk) comes back at once; the next call
here raises it, so the run stops at the next stage. After an error the child drops what it is
sent but still closes its recorder. :meth:`RemoteRecorder.close` waits for the child and raises
the first error, or says that the child died before its file was finished; a child that has not
finished within :data:`CLOSE_TIMEOUT` is killed (and kills itself by an alarm, should the run's
process be gone), so that no recorder outlives its run.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import pickle
import queue
import signal
import subprocess
import sys
import threading
import time
from typing import IO, Any

from ..errors import PipelineError
from .transport import receive, send, wait_with_cpu

CLOSE_TIMEOUT = 180.0  #: seconds a recorder process may take to finish its file once told to close


class RemoteRecorder:
    """A :class:`~pipeline.records.base.Recorder` built as ``factory(*args, **kwargs)`` in a child
    process; ``factory`` names what builds it as ``"module:attribute"`` (a class, or ``Class.from_context``).
    ``name`` (the file it writes)
    is what a message about a child that died names."""

    def __init__(self, name: str, factory: str, *args: Any, **kwargs: Any):
        self.name = name
        self._calls: queue.Queue[tuple[Any, ...] | None] = queue.Queue()
        self._error: BaseException | None = None  #: the first error the child reported
        self._finished = False  #: the child answered close: its recorder is closed
        self.cpu_s: float | None = None  #: the child's CPU seconds (user + system), once it has ended
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "pipeline.records.remote"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            process_group=0,
            # the SDKs' own log lines (Rerun's file writer failing) say again what the run reports once
            env={**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "off")},
        )
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self._writer = threading.Thread(target=self._write, args=(self.proc.stdin,), daemon=True)
        self._reader = threading.Thread(target=self._read, args=(self.proc.stdout,), daemon=True)
        self._writer.start()
        self._reader.start()
        self._calls.put(("build", factory, args, kwargs))

    def _write(self, stream: IO[bytes]) -> None:
        while (message := self._calls.get()) is not None:
            try:
                send(stream, message)
            except (OSError, ValueError):  # the child is gone: close() says so
                break
        with contextlib.suppress(OSError):
            stream.close()

    def _read(self, stream: IO[bytes]) -> None:
        while True:
            try:
                kind, value = receive(stream)
            except (EOFError, OSError, pickle.UnpicklingError):
                return
            if kind == "error":
                self._error = self._error or value
            else:
                self._finished = True

    def call(self, method: str, *args: Any) -> None:
        """The recorder's ``method(*args)``, after everything sent before; first raises the error the
        child reported, if any."""
        if self._error is not None:
            raise self._error
        self._calls.put(("call", method, args))

    def record(self, item: Any, t0: float) -> None:
        self.call("record", item, t0)

    def close(self, timeout: float | None = None) -> None:
        """Wait until the child has recorded everything and closed its recorder; raise its first error.
        A child that has not finished ``timeout`` seconds (default :data:`CLOSE_TIMEOUT`) after the close
        was sent (stuck in a library, a disk that blocks) is killed with its process group, and the
        error names its file."""
        timeout = CLOSE_TIMEOUT if timeout is None else timeout
        self._calls.put(("close",))
        self._calls.put(None)
        deadline = time.monotonic() + timeout
        self._writer.join(timeout)
        self._reader.join(max(0.0, deadline - time.monotonic()))  # the child answers close, then its output ends
        if self._reader.is_alive():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            wait_with_cpu(self.proc)
            raise PipelineError(
                f"the process writing {self.name} had not finished the file {timeout:g} s after the run's last "
                "record; it was stopped, and the file may be incomplete"
            )
        code, self.cpu_s = wait_with_cpu(self.proc)
        if self._error is not None:
            raise self._error
        if not self._finished:
            raise PipelineError(
                f"the process writing {self.name} ended (exit status {code}) before the file was finished"
            )


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling (OSError keeps its file name and reason), else a RuntimeError
    that says the same."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def serve(calls: IO[bytes], replies: IO[bytes]) -> Any:
    """The child's loop: build the recorder, make its calls in order, close it at ("close",) or at the
    end of the input; answer the first error at once and ("closed", None) at the end. Returns the
    recorder, for the caller to keep until the process ends (a Rerun stream whose sink failed blocks
    in its finalizer)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(10)  # the run's own process comes first

    def reply(kind: str, value: Any) -> None:
        with contextlib.suppress(OSError):  # the run's process is gone: the file is still finished
            send(replies, (kind, value))

    recorder: Any = None
    failed = False
    while True:
        try:
            message = receive(calls)
        except EOFError:
            message = ("close",)
        if message[0] == "close":
            signal.alarm(int(CLOSE_TIMEOUT))  # a close stuck in a library ends this process, run or no run
            try:
                if recorder is not None:
                    recorder.close()
            except Exception as exc:
                if not failed:
                    reply("error", _portable(exc))
            reply("closed", None)
            return recorder
        if failed:
            continue
        try:
            if message[0] == "build":
                _, factory, args, kwargs = message
                module, name = factory.split(":")
                build: Any = functools.reduce(getattr, name.split("."), importlib.import_module(module))
                recorder = build(*args, **kwargs)
            else:
                _, method, args = message
                getattr(recorder, method)(*args)
        except Exception as exc:
            failed = True
            reply("error", _portable(exc))


if __name__ == "__main__":
    answers = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not reach the replies
    kept = serve(sys.stdin.buffer, answers)  # never finalized: the process ends below
    answers.flush()
    os._exit(0)  # the file is closed and answered: the SDKs' teardown would only delay the run
