"""One sweep task, and a batch of them as one unit of Dask work: a spec in, a table row out.

A task runs the same stage functions as ``python -m pipeline run`` on its spec and flattens the
same results.json document (:meth:`pipeline.run.experiment.ExperimentResult.results`) into one row:
nested keys joined with dots (``loop_search.converged.clearance``), lists as JSON text. A task
whose search finds no loop to run (``loop_search.outcome`` ``no_root`` or ``singular``) is an
answer: a ``complete`` row with that outcome and null loop values. A task that fails (an exception,
a bad value) is a row with ``status = "failed"`` and its whole ``error``, and what its stages produced.
Rows carry no times, so the same sweep gives the same table wherever and however often it runs.
"""

from __future__ import annotations

import functools
import json
import threading
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import NoLoopFound, PipelineError
from ..run.spec import Spec, parse_spec


def flatten(document: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as dotted keys; lists as JSON text (a column holds one type)."""
    out: dict[str, Any] = {}
    for k, v in document.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        elif isinstance(v, list):
            out[name] = json.dumps(v, allow_nan=False)
        else:
            out[name] = v
    return out


@functools.lru_cache(maxsize=8)
def _arm(urdf: Path, end_effector: tuple[str, ...], content: bytes, thread: int) -> Any:
    """The arm of a URDF as it reads now (``content``: its bytes, so that an edited file is loaded
    again), loaded once per worker thread rather than once per task (a tenth of an atlas task). One
    per thread: a worker with several threads runs tasks side by side, and an arm's Pinocchio data is
    scratch space."""
    from ..model.arm import FreeFloatingArm

    return FreeFloatingArm(urdf, end_effector)


def task_arm(spec: Spec) -> Any:
    """The spec's arm, shared by the tasks of this worker thread."""
    return _arm(spec.urdf, spec.robot.end_effectors, spec.urdf.read_bytes(), threading.get_ident())


def task_row(spec: Spec, stages: Sequence[str], searched: Any = None, arm: Any = None) -> dict[str, Any]:
    """The flattened results.json of ``spec`` run through ``stages`` (names of ``[sweep] stages``).

    ``searched``: what a block computed for this spec's search stage
    (:class:`~pipeline.results.search.Searched`, :mod:`pipeline.sweep.block`; ``stages`` is then the
    search alone), with the block's ``arm`` (the spec's)."""
    from ..records.results import check_finite
    from ..run.experiment import build, run_stages, stage_search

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
        check_finite(document)
        return flatten(document)
    except ValueError as exc:  # a non-finite number: not a row to keep as if it were fine
        return {"status": "failed", "error": f"results: {exc}"}


@dataclass(frozen=True)
class BatchResult:
    """What a worker returns for a batch: the rows and the seconds spent computing them."""

    rows: list[dict[str, Any]]
    seconds: float  #: wall seconds inside the tasks (the rest of a batch's time is scheduling)


@functools.lru_cache(maxsize=4)
def _base(spec_toml: str, spec_path: str) -> Spec:
    return parse_spec(tomllib.loads(spec_toml), Path(spec_path))


def run_batch(
    spec_toml: str,
    spec_path: str,
    tasks: Sequence[tuple[int, dict[str, Any]]],
    stages: Sequence[str],
    blocks: bool = True,
) -> BatchResult:
    """Run tasks (index, {spec key: value}) of the base spec ``spec_toml`` (a sweep-less TOML
    document, URDF paths absolute); each row gets its ``task`` index. An atlas's tasks (the search
    alone, see :func:`pipeline.sweep.block.block_rows`) are searched together as one block unless
    ``blocks`` is False (one by one: the same rows)."""
    from .block import block_rows

    base = _base(spec_toml, spec_path)
    start = time.perf_counter()
    specs = [base.replace(values) for _, values in tasks]
    rows = block_rows(specs, stages) if blocks else None
    if rows is None:
        rows = [task_row(spec, stages) for spec in specs]
    return BatchResult([{"task": index, **row} for (index, _), row in zip(tasks, rows)], time.perf_counter() - start)
