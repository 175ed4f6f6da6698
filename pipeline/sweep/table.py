"""The sweep's table on disk: rows written as tasks finish, never lost, never overwritten.

Each finished batch becomes one Parquet file ``rows/part-<session>-<n>.parquet``, written to a
temporary name and renamed into place, so a killed client leaves whole parts or none. The rows
already on disk are what ``--resume`` skips; a part that cannot be read (a disk that filled, a copy
cut short) is renamed ``*.damaged`` and its tasks run again. When every task has a row, the parts are gathered
into ``sweep.parquet``, sorted by task, columns in a fixed order (task, swept values, status,
error, then the results' keys alphabetically): the same table whatever order the rows arrived in
and however many sessions wrote them.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

ROWS = "rows"
TABLE = "sweep.parquet"


def to_table(rows: Sequence[dict[str, Any]]) -> pa.Table:
    """Rows with different keys (a failed task has fewer) as one table: the union of the columns,
    missing values null; a column whose values mix kinds is kept as text."""
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            columns[name] = pa.array([None if v is None else str(v) for v in values])
    return pa.table(columns)


class RowWriter:
    """Writes the rows of one sweep session as parts under ``<dir>/rows``."""

    def __init__(self, sweep_dir: Path):
        self.folder = sweep_dir / ROWS
        self.folder.mkdir(exist_ok=True)
        self.session = uuid.uuid4().hex[:8]
        self.parts = 0

    def write(self, rows: Sequence[dict[str, Any]]) -> Path:
        path = self.folder / f"part-{self.session}-{self.parts:06d}.parquet"
        partial = path.with_suffix(".partial")
        # plain pages: a part is read once, and this takes 40 % less time to write than Parquet's defaults
        pq.write_table(to_table(rows), partial, compression="none", use_dictionary=False, write_statistics=False)
        os.replace(partial, path)
        self.parts += 1
        return path


DAMAGED = ".damaged"  #: the suffix a part that cannot be read is renamed with (kept, never read again)


def _check_tasks(table: pa.Table, tasks: int) -> None:
    """ValueError unless the part's ``task`` column is the plan's: integers from 0 to ``tasks`` − 1, none null."""
    if "task" not in table.column_names:
        raise ValueError("it has no task column")
    column = table.column("task")
    if not pa.types.is_integer(column.type) or column.null_count:
        raise ValueError(f"its task column holds {column.type} values{' and nulls' if column.null_count else ''}")
    values = column.to_numpy()
    if len(values) and (values.min() < 0 or values.max() >= tasks):
        raise ValueError(f"its tasks run from {values.min()} to {values.max()}, and the plan's from 0 to {tasks - 1}")


def set_aside_damaged(sweep_dir: Path, tasks: int) -> list[str]:
    """Rename every part under ``rows/`` that Parquet cannot read (truncated, empty, not Parquet), or whose task
    column is not the plan's (``tasks`` tasks: integers 0 … tasks − 1), to ``<name>.damaged``, so that its tasks
    count as not done and run again; returns what was set aside, with the reason."""
    folder = sweep_dir / ROWS
    damaged = []
    for part in sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []:
        try:
            _check_tasks(pq.ParquetFile(part).read(), tasks)
        except (pa.ArrowException, OSError, ValueError) as exc:
            os.replace(part, part.with_name(part.name + DAMAGED))
            damaged.append(f"{ROWS}/{part.name} ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})")
    return damaged


def _parts(sweep_dir: Path) -> list[Path]:
    folder = sweep_dir / ROWS
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def _kept(parts: Sequence[Path]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(part, row, task) of the row kept for each task, sorted by task: the last one written of a task
    written twice. Only the parts' task columns are read."""
    tasks = [pq.ParquetFile(p).read(columns=["task"]).column("task").to_numpy() for p in parts]
    if not tasks:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, int)
    task = np.concatenate(tasks)
    part = np.concatenate([np.full(len(t), k) for k, t in enumerate(tasks)])
    row = np.concatenate([np.arange(len(t)) for t in tasks])
    order = np.lexsort((np.arange(len(task)), task))  # by task, then as written
    keep = order[np.append(task[order][1:] != task[order][:-1], True)]  # the last row written of each task
    return part[keep], row[keep], task[keep]


def done_tasks(sweep_dir: Path) -> set[int]:
    """The tasks with a row on disk."""
    return {int(t) for t in _kept(_parts(sweep_dir))[2]}


def ordered(names: Sequence[str], swept: Sequence[str]) -> list[str]:
    """Column names in the table's fixed order."""
    first = ["task", *swept, "status", "error"]
    return [c for c in first if c in names] + sorted(c for c in names if c not in first)


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """The table with the schema's columns, in its order and types (null where it has no such column)."""
    have = dict(zip(table.column_names, table.columns))
    columns = []
    for f in schema:
        column = have.get(f.name)
        if column is None:
            columns.append(pa.nulls(len(table), f.type))
        else:
            columns.append(column if column.type == f.type else column.cast(f.type))
    return pa.Table.from_arrays(columns, schema=schema)


ROWS_AT_ONCE = 2048  #: rows gathered at a time into sweep.parquet (a 256 × 256 atlas's whole table would be GBs)


def table_rows(sweep_dir: Path) -> int:
    """How many rows a sweep's ``sweep.parquet`` holds (from its footer; it is only ever written whole)."""
    return int(pq.ParquetFile(sweep_dir / TABLE).metadata.num_rows)


def write_table(sweep_dir: Path, swept: Sequence[str]) -> int:
    """Gather the parts into ``sweep.parquet`` (a new file: refuses to replace one), a few thousand rows
    at a time in task order; returns how many rows it holds."""
    parts = _parts(sweep_dir)
    assert parts
    unified = pa.unify_schemas([pq.read_schema(p) for p in parts], promote_options="permissive")
    schema = pa.schema([unified.field(name) for name in ordered(unified.names, swept)])
    part, row, _ = _kept(parts)
    path = sweep_dir / TABLE
    partial = path.with_suffix(".partial")
    with pq.ParquetWriter(partial, schema) as writer:
        for start in range(0, len(part), ROWS_AT_ONCE):
            p, r = part[start : start + ROWS_AT_ONCE], row[start : start + ROWS_AT_ONCE]
            cuts = np.flatnonzero(np.diff(p)) + 1  # runs of rows from one part, in task order
            read: dict[int, pa.Table] = {}
            pieces = []
            for run_p, run_r in zip(np.split(p, cuts), np.split(r, cuts)):
                k = int(run_p[0])
                if k not in read:
                    read[k] = pq.ParquetFile(parts[k]).read()  # (half the time of pq.read_table)
                pieces.append(_conform(read[k].take(run_r), schema))
            writer.write_table(pa.concat_tables(pieces))
    if path.exists():
        partial.unlink()
        raise FileExistsError(f"{path} exists already")
    os.replace(partial, path)
    return len(part)
