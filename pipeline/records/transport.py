"""Results over pipes to the run's worker processes (figures, recorders), and the CPU those processes used.

A worker receives length-prefixed pickles of the stages' own result objects and record items: they
live in :mod:`pipeline.results` and :mod:`pipeline.records.base`, which import numpy and the loop
families only, so unpickling them imports neither scipy nor Pinocchio (about 1.6 s per process).
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import time
from typing import IO, Any

_HEADER = struct.Struct("<Q")


def send(stream: IO[bytes], obj: Any) -> None:
    """Write ``obj`` as one length-prefixed pickle and flush."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def receive(stream: IO[bytes]) -> Any:
    """The next object :func:`send` wrote; EOFError when the stream ends (or ends part-way)."""
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        raise EOFError
    (size,) = _HEADER.unpack(header)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError
    return pickle.loads(data)


def wait_with_cpu(proc: subprocess.Popen[bytes], timeout: float | None = None) -> tuple[int, float | None]:
    """Wait for ``proc`` to end (at most ``timeout`` seconds: ``subprocess.TimeoutExpired``); its exit
    status and the CPU seconds it used, user + system, with those of its own children that it waited
    for (a figure worker's forked copies). The CPU is None if the process was already waited for."""
    if proc.returncode is not None:
        return proc.returncode, None
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        try:
            pid, status, usage = os.wait4(proc.pid, 0 if deadline is None else os.WNOHANG)
        except ChildProcessError:  # waited for elsewhere
            return proc.wait(), None
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return proc.returncode, usage.ru_utime + usage.ru_stime
        if deadline is not None and time.monotonic() > deadline:
            raise subprocess.TimeoutExpired(proc.args, timeout or 0.0)
        time.sleep(0.002)
