"""Results as plain data, over pipes to the run's worker processes (figures, recorders).

A worker receives length-prefixed pickles. What it receives is :func:`plain`: the stage result
objects become namespaces of their fields and properties, so that unpickling them imports neither
scipy nor Pinocchio (about 1.6 s per process), only numpy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import pickle
import struct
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
