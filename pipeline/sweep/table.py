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
        pq.write_table(to_table(rows), partial)
        os.replace(partial, path)
        self.parts += 1
        return path


DAMAGED = ".damaged"  #: the suffix a part that cannot be read is renamed with (kept, never read again)


def set_aside_damaged(sweep_dir: Path) -> list[str]:
    """Rename every part under ``rows/`` that Parquet cannot read (truncated, empty, not Parquet) to
    ``<name>.damaged``, so that its tasks count as not done and run again; returns what was set aside,
    with the reason."""
    folder = sweep_dir / ROWS
    damaged = []
    for part in sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []:
        try:
            table = pq.read_table(part)
            if "task" not in table.column_names:
                raise ValueError("it has no task column")
        except (pa.ArrowException, OSError, ValueError) as exc:
            os.replace(part, part.with_name(part.name + DAMAGED))
            damaged.append(f"{ROWS}/{part.name} ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})")
    return damaged


def read_rows(sweep_dir: Path) -> pa.Table | None:
    """Every row written so far (None if there are none); a task written twice keeps one row."""
    parts = sorted((sweep_dir / ROWS).glob("part-*.parquet")) if (sweep_dir / ROWS).is_dir() else []
    if not parts:
        return None
    table = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="permissive")
    unique = {row["task"]: row for row in table.to_pylist()}
    return pa.Table.from_pylist([unique[k] for k in sorted(unique)], schema=table.schema)


def done_tasks(sweep_dir: Path) -> set[int]:
    table = read_rows(sweep_dir)
    return set() if table is None else set(table.column("task").to_pylist())


def ordered(table: pa.Table, swept: Sequence[str]) -> pa.Table:
    """Columns in the table's fixed order."""
    first = ["task", *swept, "status", "error"]
    rest = sorted(c for c in table.column_names if c not in first)
    return table.select([c for c in first if c in table.column_names] + rest)


def write_table(sweep_dir: Path, swept: Sequence[str]) -> pa.Table:
    """Gather the parts into ``sweep.parquet`` (a new file: refuses to replace one)."""
    table = read_rows(sweep_dir)
    assert table is not None
    table = ordered(table, swept)
    path = sweep_dir / TABLE
    partial = path.with_suffix(".partial")
    pq.write_table(table, partial)
    if path.exists():
        partial.unlink()
        raise FileExistsError(f"{path} exists already")
    os.replace(partial, path)
    return table
