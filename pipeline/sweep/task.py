"""One sweep task, and a batch of them as one unit of Dask work: a spec in, a table row out.

A task runs the same stage functions as ``python -m pipeline run`` on its spec and flattens the
same results.json document (:meth:`pipeline.run.experiment.ExperimentResult.results`) into one row:
nested keys joined with dots (``loop_search.converged.clearance``), lists as compact JSON text. A task
whose search finds no loop to run (``loop_search.outcome`` ``no_root`` or ``singular``) is an
answer: a ``complete`` row with that outcome and null loop values. A task that fails (an exception,
a bad value) is a row with ``status = "failed"`` and its whole ``error``, and what its stages produced.
Rows carry no times, so the same sweep gives the same table wherever and however often it runs.
"""

from __future__ import annotations

import functools
import json
import math
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from ..errors import NoLoopFound, PipelineError
from ..model.load import load_arm
from ..records.results_json import check_finite
from ..run.experiment import build, run_stages
from ..run.spec import Spec
from ..run.stage_runs import stage_search


def flatten(document: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as dotted keys; lists as JSON text (:func:`list_text`: a column holds one type)."""
    out: dict[str, Any] = {}
    for k, v in document.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        elif isinstance(v, list):
            out[name] = list_text(v)
        else:
            out[name] = v
    return out


def list_text(value: list[Any]) -> str:
    """A list as compact JSON text (``[1.0,{"a":null}]``, UTF-8 as it is), or a ValueError where a number
    in it is not finite. orjson writes it (a twentieth of ``json.dumps``'s time on a traced set's points)
    and writes NaN and ±inf as null, so a list whose text holds a null is written again by the standard
    library, which refuses them; what orjson has no form for (a key that is not a string, an integer
    past 64 bits) is written by the standard library in the same compact form. numpy's arrays and
    numbers are written as lists and numbers either way."""
    try:
        text = orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY)
    except TypeError:
        return json.dumps(value, allow_nan=False, separators=(",", ":"), ensure_ascii=False, default=_numbers)
    if b"null" in text:
        json.dumps(value, allow_nan=False, default=_numbers)  # the ValueError of a NaN or an infinity
    return text.decode()


def _numbers(value: Any) -> Any:
    """numpy's arrays and numbers as Python's lists and numbers (``json.dumps``'s ``default``)."""
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} has no JSON form")


@functools.lru_cache(maxsize=8)
def _arm(urdf: Path, robot: tuple[Any, ...], content: bytes, thread: int) -> Any:
    """The arm of a URDF as it reads now (``content``: its bytes, so that an edited file is loaded
    again) with ``robot`` = (end effectors, model, locked joints, task), loaded once per worker thread
    rather than once per task (a tenth of an atlas task). One per thread: a worker with several threads
    runs tasks side by side, and an arm's Pinocchio data is scratch space."""
    end_effectors, model, locked, task = robot
    return load_arm(urdf, end_effectors, model=model, locked=dict(locked), task=task)


def robot_key(spec: Spec) -> tuple[Any, ...]:
    """What loads the spec's arm besides its URDF: (end effectors, model, locked joints, task), hashable."""
    r = spec.robot
    return (r.end_effectors, r.model, tuple(sorted(r.locked.items())), r.task)


def task_arm(spec: Spec) -> Any:
    """The spec's arm, shared by the tasks of this worker thread."""
    return _arm(spec.urdf, robot_key(spec), spec.urdf.read_bytes(), threading.get_ident())


def task_row(spec: Spec, stages: Sequence[str], searched: Any = None, arm: Any = None) -> dict[str, Any]:
    """The flattened results.json of ``spec`` run through ``stages`` (names of ``[sweep] stages``).

    ``searched``: what a block computed for this spec's search stage
    (:class:`~pipeline.results.search.Searched`, :mod:`pipeline.sweep.block`; ``stages`` is then the
    search alone), with the block's ``arm`` (the spec's)."""

    try:
        res = build(spec, arm if arm is not None else task_arm(spec))
    except PipelineError as exc:
        return {"status": "failed", "error": str(exc)}
    except OSError as exc:  # the URDF went away after the sweep started
        return {"status": "failed", "error": f"cannot read {spec.urdf}: {exc.strerror or exc}"}
    status, error = "complete", None
    try:
        if searched is None:
            run_stages(res, progress=lambda _: None, only=stages)
        else:
            out = stage_search(spec, res.arm, res.initial_loop, searched)
            res.search = out.result
            if out.failure is not None:
                raise out.failure
    except NoLoopFound:  # an answer (the outcome says which), not an error: the later stages had nothing to run
        pass
    except PipelineError as exc:
        status, error = "failed", str(exc)
    except Exception as exc:  # a task that raises is a failed row, never the end of the sweep
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    document = res.results(status, error)
    try:
        return finite_row(document)
    except ValueError as exc:  # a non-finite number: not a row to keep as if it were fine
        return {"status": "failed", "error": f"results: {exc}"}


def finite_row(document: dict[str, Any]) -> dict[str, Any]:
    """:func:`flatten` of a results document whose every number is finite; else the ValueError of
    :func:`~pipeline.records.results_json.check_finite`, which names the first one that is not. (The
    lists' JSON text refuses NaN as it is written, :func:`list_text`; the other numbers are looked at
    in the row.)"""

    try:
        row = flatten(document)
        if all(math.isfinite(v) for v in row.values() if isinstance(v, float)):
            return row
    except ValueError:
        pass
    check_finite(document)  # names the number
    raise ValueError("results: a number that is not finite")
