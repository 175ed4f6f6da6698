"""The ``[sweep]`` section: which stages each task runs and which spec keys vary, expanded to tasks.

.. code-block:: toml

    [sweep]
    stages = ["search"]                      # maps, search, simulation, tracking, robustness

    [[sweep.vary]]                           # tables multiply: the tasks are their product
    key = "start.theta"                      # any numeric spec key, or robot.urdf
    range = [[-3.14159, 3.14159, 64], [-3.14159, 3.14159, 64]]   # per element [start, stop, count]
    endpoint = false                         # a periodic axis: stop itself is not a value

    [[sweep.vary]]
    key = ["plant.mass", "plant.izz"]        # several keys at once take the same value
    values = [0.01, 0.05, 0.1]               # or samples = { count = 50, low = 0, high = 1, seed = 3 }

A task is the base spec (without ``[sweep]``) with its keys replaced; it is validated as a whole
before any work (:func:`parse_sweep`), and its index in the product (first table slowest) names it.
A vector key's values are columns per element: ``start.theta.0``, ``start.theta.1``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SpecError

#: the stages a task may run, by their [sweep] names, and the stage each one needs before it
STAGES = ("maps", "search", "simulation", "tracking", "robustness")
NEEDS_SEARCH = ("simulation", "tracking", "robustness")
MAX_TASKS = 1_000_000  #: a sweep larger than this cannot finish on any cluster we know of
#: numbers one ``samples`` table may draw (count × elements of the key): about 0.5 GB as the plan's values
MAX_SAMPLED_NUMBERS = 10_000_000
VARY_KEYS = ("key", "values", "range", "samples", "endpoint")
SAMPLE_KEYS = ("count", "low", "high", "seed")


@dataclass(frozen=True)
class Vary:
    """One ``[[sweep.vary]]`` table, expanded: its keys and the values they take in turn."""

    keys: tuple[str, ...]
    values: tuple[Any, ...]  #: a float, int, string or tuple of floats per value
    axes: tuple[np.ndarray, ...] | None = None  #: for a vector range: the values of each element

    def columns(self, value: Any) -> dict[str, Any]:
        """Table columns of one value: the key itself, or ``key.k`` per element of a vector."""
        out: dict[str, Any] = {}
        for name in self.keys:
            if isinstance(value, tuple):
                out.update({f"{name}.{k}": v for k, v in enumerate(value)})
            else:
                out[name] = value
        return out


@dataclass(frozen=True)
class SweepPlan:
    """A validated ``[sweep]`` section."""

    stages: tuple[str, ...]
    varies: tuple[Vary, ...]

    @property
    def count(self) -> int:
        return math.prod(len(v.values) for v in self.varies)

    def tasks(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """(index, {spec key: value}) of every task, in product order."""
        for index, combo in enumerate(itertools.product(*(v.values for v in self.varies))):
            yield index, {key: value for vary, value in zip(self.varies, combo) for key in vary.keys}

    def columns(self, index: int) -> dict[str, Any]:
        """The swept values of task ``index`` as table columns."""
        out: dict[str, Any] = {}
        for vary, value in zip(self.varies, self._combo(index)):
            out.update(vary.columns(value))
        return out

    def _combo(self, index: int) -> list[Any]:
        combo = []
        for vary in reversed(self.varies):
            index, k = divmod(index, len(vary.values))
            combo.append(vary.values[k])
        return combo[::-1]

    @property
    def column_names(self) -> list[str]:
        return list(self.columns(0))


def numeric_keys(sections: dict[str, type], own_tables: list[tuple[str, type]]) -> dict[str, Any]:
    """Every spec key a sweep may vary, with its type: numbers and vectors of numbers, of the sections'
    tables and of the tables of their own that sit in a section ((section, table): a loop family's, a
    tracking law's)."""
    out: dict[str, Any] = {}
    tables = [(s, cls) for s, cls in sections.items()] + list(own_tables)
    for section, cls in tables:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            kind = _kind(hints[f.name])
            if kind is not None:
                out[f"{section}.{f.name}"] = kind
    return out


def _kind(annotation: Any) -> Any:
    """int, float or tuple (a vector of floats) for a numeric annotation, else None."""
    inner = annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        inner = next(a for a in typing.get_args(annotation) if a is not type(None))
    if inner in (int, float):
        return inner
    if typing.get_origin(inner) is tuple and typing.get_args(inner)[0] in (int, float):
        return tuple
    return None


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(f"{where} must be a finite number (got {value!r})")
    return float(value)


def _as_kind(value: float, kind: Any, where: str) -> Any:
    if kind is int:
        if value != round(value):
            raise SpecError(f"{where}: {value!r} is not an integer, and the key takes integers")
        return round(value)
    return value


def _range(triple: Any, endpoint: bool, where: str) -> np.ndarray:
    if not isinstance(triple, list) or len(triple) != 3:
        raise SpecError(f"{where} must be [start, stop, count] (got {triple!r})")
    start, stop = _number(triple[0], f"{where}[0]"), _number(triple[1], f"{where}[1]")
    count = triple[2]
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise SpecError(f"{where}[2] (count) must be an integer ≥ 1 (got {count!r})")
    if count > MAX_TASKS:
        raise SpecError(f"{where}[2] = {count} values; a sweep takes at most {MAX_TASKS} tasks")
    return np.linspace(start, stop, count, endpoint=endpoint)


def _vary(table: Any, where: str, keys_known: dict[str, Any]) -> Vary:
    """One ``[[sweep.vary]]`` table: its keys, of one kind, and their values (given, a range or samples)."""
    raw_keys, kind = _vary_keys(table, where, keys_known)
    given = [g for g in ("values", "range", "samples") if g in table]
    if len(given) != 1:
        raise SpecError(f"{where} needs exactly one of values, range or samples (got {', '.join(given) or 'none'})")
    how = given[0]
    endpoint = table.get("endpoint", True)
    if not isinstance(endpoint, bool):
        raise SpecError(f"{where}.endpoint must be true or false (got {endpoint!r})")
    if "endpoint" in table and how != "range":
        raise SpecError(f"{where}.endpoint applies to range only")
    if how == "values":
        return Vary(tuple(raw_keys), tuple(_given_values(table["values"], kind, raw_keys[0], where)), None)
    if kind is str:
        raise SpecError(f"{where}: robot.urdf takes values = [list of URDF paths], not {how}")
    if how == "range":
        values, axes = _range_values(table["range"], kind, raw_keys[0], endpoint, where=where)
        return Vary(tuple(raw_keys), tuple(values), axes)
    return Vary(tuple(raw_keys), tuple(_sampled_values(table["samples"], kind, where)), None)


def _vary_keys(table: Any, where: str, keys_known: dict[str, Any]) -> tuple[list[str], Any]:
    """The keys a vary table names, each a numeric spec key (or robot.urdf), all of one kind; and that kind."""
    if not isinstance(table, dict):
        raise SpecError(f"{where} must be a table [[sweep.vary]] (got {table!r})")
    for name in table:
        if name not in VARY_KEYS:
            raise SpecError(f"unknown key {where}.{name} (known: {', '.join(VARY_KEYS)})")
    if "key" not in table:
        raise SpecError(f"missing required key {where}.key")
    raw_keys = table["key"] if isinstance(table["key"], list) else [table["key"]]
    if not raw_keys or not all(isinstance(k, str) for k in raw_keys):
        raise SpecError(f"{where}.key must be a spec key or a list of them (got {table['key']!r})")
    for k in raw_keys:
        if k != "robot.urdf" and k not in keys_known:
            raise SpecError(
                f"{where}.key '{k}' is not a numeric spec key (nor robot.urdf); `python -m pipeline keys` lists them"
            )
    kinds = {keys_known.get(k, str) for k in raw_keys}
    if len(kinds) != 1:
        raise SpecError(f"{where}.key: {', '.join(raw_keys)} take different kinds of value; use one table each")
    return raw_keys, kinds.pop()


def _given_values(raw: Any, kind: Any, first: str, where: str) -> list[Any]:
    """``values``: URDF paths, vectors or numbers, each checked."""
    if not isinstance(raw, list) or not raw:
        raise SpecError(f"{where}.values must be a non-empty list (got {raw!r})")
    if kind is str:
        if not all(isinstance(v, str) and v for v in raw):
            raise SpecError(f"{where}.values must be URDF paths (strings) for robot.urdf")
        return list(raw)
    if kind is tuple:
        values = []
        for i, v in enumerate(raw):
            if not isinstance(v, list) or not v:
                raise SpecError(f"{where}.values[{i}] must be a vector (a list of numbers) for {first}")
            values.append(tuple(_number(x, f"{where}.values[{i}][{j}]") for j, x in enumerate(v)))
        return values
    return [_as_kind(_number(v, f"{where}.values[{i}]"), kind, f"{where}.values[{i}]") for i, v in enumerate(raw)]


def _range_values(
    raw: Any, kind: Any, first: str, endpoint: bool, *, where: str
) -> tuple[list[Any], tuple[np.ndarray, ...] | None]:
    """``range``: [start, stop, count] (one per element of a vector: the product of the axes), and the axes."""
    if kind is not tuple:
        return [_as_kind(float(x), kind, f"{where}.range") for x in _range(raw, endpoint, f"{where}.range")], None
    if not isinstance(raw, list) or not raw or not all(isinstance(t, list) for t in raw):
        raise SpecError(f"{where}.range for the vector {first} must be one [start, stop, count] per element")
    axes = tuple(_range(t, endpoint, f"{where}.range[{i}]") for i, t in enumerate(raw))
    if math.prod(len(a) for a in axes) > MAX_TASKS:
        raise SpecError(f"{where}.range gives {math.prod(len(a) for a in axes)} values; at most {MAX_TASKS}")
    return [tuple(float(x) for x in combo) for combo in itertools.product(*axes)], axes


def _sampled_values(raw: Any, kind: Any, where: str) -> list[Any]:
    """``samples``: count uniform draws between low and high (vectors element by element), seeded."""
    if not isinstance(raw, dict):
        raise SpecError(f"{where}.samples must be a table {{ count, low, high, seed }} (got {raw!r})")
    for name in raw:
        if name not in SAMPLE_KEYS:
            raise SpecError(f"unknown key {where}.samples.{name} (known: {', '.join(SAMPLE_KEYS)})")
    missing = [k for k in SAMPLE_KEYS if k not in raw]
    if missing:
        raise SpecError(f"{where}.samples needs {', '.join(missing)}")
    count, seed = raw["count"], raw["seed"]
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_TASKS:
        raise SpecError(f"{where}.samples.count must be an integer in [1, {MAX_TASKS}] (got {count!r})")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f"{where}.samples.seed must be an integer ≥ 0 (got {seed!r})")
    vector = kind is tuple

    def bound(name: str) -> np.ndarray:
        where_b = f"{where}.samples.{name}"
        return np.array([_number(x, where_b) for x in raw[name]] if vector else _number(raw[name], where_b))

    low, high = bound("low"), bound("high")
    if low.shape != high.shape or not np.all(low <= high):
        raise SpecError(f"{where}.samples: low must not exceed high, element by element")
    if count * max(low.size, 1) > MAX_SAMPLED_NUMBERS:
        raise SpecError(
            f"{where}.samples: {count} draws of {low.size} numbers are {count * low.size} numbers; at most "
            f"{MAX_SAMPLED_NUMBERS} fit the plan (lower samples.count, or give fewer elements)"
        )
    draws = np.random.default_rng(seed).uniform(low, high, (count,) + low.shape)
    if kind is int:
        draws = np.floor(draws)
    return [tuple(float(x) for x in d) if vector else _as_kind(float(d), kind, f"{where}.samples") for d in draws]


def parse_sweep(table: Any, keys_known: dict[str, Any]) -> SweepPlan:
    """Validate a ``[sweep]`` table (the tasks' own specs are validated by the caller)."""
    if not isinstance(table, dict):
        raise SpecError("sweep must be a table [sweep]")
    for name in table:
        if name not in ("stages", "vary"):
            raise SpecError(f"unknown key sweep.{name} (known: stages, vary)")
    stages = table.get("stages", ["search"])
    if not isinstance(stages, list) or not stages or not all(isinstance(s, str) for s in stages):
        raise SpecError(f"sweep.stages must be a non-empty list of stage names (got {stages!r})")
    for s in stages:
        if s not in STAGES:
            raise SpecError(f"sweep.stages: unknown stage '{s}' (known: {', '.join(STAGES)})")
    if len(set(stages)) != len(stages):
        raise SpecError(f"sweep.stages names a stage twice ({stages})")
    for s in stages:
        if s in NEEDS_SEARCH and "search" not in stages:
            raise SpecError(f"sweep.stages: '{s}' runs on the searched loop, so it needs 'search' too")
    raw = table.get("vary")
    if not isinstance(raw, list) or not raw:
        raise SpecError("sweep needs at least one [[sweep.vary]] table (key and values, range or samples)")
    varies = tuple(_vary(t, f"sweep.vary[{i}]", keys_known) for i, t in enumerate(raw))
    seen: set[str] = set()
    for v in varies:
        twice = seen.intersection(v.keys)
        if twice:
            raise SpecError(f"sweep.vary: {', '.join(sorted(twice))} is varied by two tables")
        seen.update(v.keys)
    plan = SweepPlan(tuple(s for s in STAGES if s in stages), varies)
    if plan.count > MAX_TASKS:
        raise SpecError(f"the sweep has {plan.count} tasks; at most {MAX_TASKS} (lower a count or a table's values)")
    return plan
