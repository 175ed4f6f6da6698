"""A batch of sweep tasks, the unit of Dask work: the base spec and the tasks' values in, their rows out.

An atlas's tasks are searched a block at a time (:mod:`pipeline.sweep.block`), any other task on its
own (:func:`pipeline.sweep.task.task_row`): the same rows either way.
"""

from __future__ import annotations

import functools
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..run.spec import Spec, parse_spec
from .block import block_rows
from .task import task_row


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
    *,
    blocks: bool = True,
) -> BatchResult:
    """Run tasks (index, {spec key: value}) of the base spec ``spec_toml`` (a sweep-less TOML
    document, URDF paths absolute); each row gets its ``task`` index. An atlas's tasks (the search
    alone, see :func:`pipeline.sweep.block.block_rows`) are searched together as one block unless
    ``blocks`` is False (one by one: the same rows)."""
    base = _base(spec_toml, spec_path)
    start = time.perf_counter()
    specs = [base.replace(values) for _, values in tasks]
    rows = block_rows(specs, stages) if blocks else None
    if rows is None:
        rows = [task_row(spec, stages) for spec in specs]
    return BatchResult([{"task": index, **row} for (index, _), row in zip(tasks, rows)], time.perf_counter() - start)
