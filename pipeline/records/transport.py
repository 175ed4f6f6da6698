"""Results as plain data, over pipes to the run's worker processes (figures, recorders), and the
CPU those processes used.

A worker receives length-prefixed pickles. What it receives is :func:`plain`: the stage result
objects become namespaces of their fields and properties, so that unpickling them imports neither
scipy nor Pinocchio (about 1.6 s per process), only numpy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
import struct
import subprocess
import time
from types import SimpleNamespace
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


#: modules whose result objects :func:`plain` turns into namespaces (they import scipy or Pinocchio)
_COMPUTING = ("pipeline.run.experiment", "pipeline.stages.", "pipeline.model.")


def plain(obj: Any) -> Any:
    """``obj`` as a worker reads it, picklable without the computing modules: each dataclass of a stage
    result (:data:`_COMPUTING`) becomes a ``SimpleNamespace`` of its fields and of its properties'
    values, the other dataclasses (the record items) are rebuilt from plain fields, lists, tuples and
    dicts are copied through, the arm models (not dataclasses) are dropped, and the rest (numbers,
    arrays, the spec, loops) is kept as it is."""
    cls = type(obj)
    if cls.__module__.startswith(_COMPUTING):
        if not dataclasses.is_dataclass(obj):
            return None  # FreeFloatingArm: no worker reads the model
        out = SimpleNamespace(**{f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)})
        for name in {n for k in cls.__mro__ for n, v in vars(k).items() if isinstance(v, property)}:
            with contextlib.suppress(Exception):  # a property that cannot be read is left out
                setattr(out, name, plain(getattr(obj, name)))
        return out
    if cls.__module__.startswith("pipeline.records.") and dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.replace(obj, **{f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)})
    if cls in (list, tuple):
        return cls(plain(x) for x in obj)
    if cls is dict:
        return {k: plain(v) for k, v in obj.items()}
    return obj
