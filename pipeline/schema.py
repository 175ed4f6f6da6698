"""Declarative TOML tables: a frozen dataclass per table, validated by one walker.

A table is a frozen dataclass whose fields are declared with :func:`key`: the default (or
:data:`REQUIRED`), the bounds and the choices live there and nowhere else. :func:`parse_table`
walks a parsed TOML table against it and returns the instance, or raises
:class:`~pipeline.errors.SpecError` naming ``section.key``:

- unknown and missing keys;
- the type, from the field's annotation: ``float`` (an int is accepted), ``int``, ``str``,
  ``bool``, ``tuple[float, ...]`` (a list, its ``length`` checked), ``tuple[tuple[float, ...], ...]``
  (a list of lists), ``Mapping[str, float]`` (an inline table ``{name = value}``, each value checked), and
  any of these ``| None``; a union of a scalar and a list
  (``str | tuple[str, ...]``, elements ``int | str``) takes the alternative the value's shape picks;
- every number finite; bounds ``gt``, ``ge``, ``le``, ``lt`` (element by element for lists);
- ``choices`` for strings (a tuple, or a live registry of names: :mod:`pipeline.registry`), ``pattern``
  (a full-match regular expression) for names.

This module imports nothing of the pipeline's numerics, so validating a spec is cheap.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import types
import typing
from collections.abc import Collection, Mapping
from typing import Any

from .errors import SpecError


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()  #: the default of a key that a spec must give


ANGLE_BOUND = 1000.0  #: rad, the largest angle a spec may give (a start, a loop's orientation, a published ζ)
POSITION_BOUND = 1000.0  #: m (rad for θ0), the largest base position or path offset a spec may give
MOMENTUM_BOUND = 1e4  #: kg·m²/s, the largest angular momentum a spec may give
SMALLEST_TOLERANCE = 1e-16  #: rad, the smallest tolerance a spec may ask (below it a residual is rounding)


def key(
    default: Any = REQUIRED,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Collection[str] | None = None,
    length: int | None = None,
    pattern: str | None = None,
    doc: str = "",
) -> Any:
    """A table key: its default, bounds, choices and a one-line description (with units)."""
    meta = {
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "choices": choices,
        "length": length,
        "pattern": pattern,
        "doc": doc,
    }
    return dataclasses.field(default=default, metadata=meta)


def _number(value: Any, where: str, integer: bool, meta: dict) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        raise SpecError(f"{where} must be {'an integer' if integer else 'a number'} (got {value!r})")
    if not math.isfinite(value):
        raise SpecError(f"{where} must be a finite number (got {value!r})")
    for bound, ok, word in (
        ("gt", lambda v, b: v > b, ">"),
        ("ge", lambda v, b: v >= b, ">="),
        ("lt", lambda v, b: v < b, "<"),
        ("le", lambda v, b: v <= b, "<="),
    ):
        limit = meta.get(bound)
        if limit is not None and not ok(value, limit):
            raise SpecError(f"{where} must be {word} {limit:g} (got {value!r})")
    return int(value) if integer else float(value)


def _convert(value: Any, annotation: Any, where: str, meta: dict) -> Any:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in typing.get_args(annotation) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, _alternative(value, inner), where, meta)
    if origin in (dict, Mapping):
        if not isinstance(value, dict) or not value:
            raise SpecError(f"{where} must be a non-empty table {{name = value, …}} (got {value!r})")
        element = typing.get_args(annotation)[1]
        return {str(k): _convert(v, element, f"{where}.{k}", meta) for k, v in value.items()}
    if origin is tuple:
        element = typing.get_args(annotation)[0]
        if not isinstance(value, list) or not value:
            raise SpecError(f"{where} must be a non-empty list (got {value!r})")
        if meta.get("length") is not None and len(value) != meta["length"]:
            raise SpecError(f"{where} must have {meta['length']} values (got {len(value)})")
        inner_meta = {**meta, "length": None}
        return tuple(_convert(x, element, f"{where}[{i}]", inner_meta) for i, x in enumerate(value))
    if annotation is bool:
        if not isinstance(value, bool):
            raise SpecError(f"{where} must be true or false (got {value!r})")
        return value
    if annotation in (int, float):
        return _number(value, where, annotation is int, meta)
    if annotation is str:
        if not isinstance(value, str) or not value:
            raise SpecError(f"{where} must be a non-empty string (got {value!r})")
        if meta.get("choices") and value not in meta["choices"]:
            raise SpecError(f"{where} must be one of {', '.join(meta['choices'])} (got '{value}')")
        if meta.get("pattern") and not re.fullmatch(meta["pattern"], value):
            raise SpecError(f"{where} '{value}' does not match {meta['pattern']}")
        return value
    raise TypeError(f"{where}: unsupported annotation {annotation!r}")  # a programming error


def _alternative(value: Any, alternatives: list[Any]) -> Any:
    """The alternative of a union a value's shape picks: a list the tuple, a string ``str``, else the first."""
    for annotation in alternatives:
        is_list = typing.get_origin(annotation) is tuple
        if (isinstance(value, list) and is_list) or (isinstance(value, str) and annotation is str):
            return annotation
    return next((a for a in alternatives if a is not str and typing.get_origin(a) is not tuple), alternatives[0])


@functools.cache
def table_keys(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


@functools.cache
def _fields(cls: type) -> tuple[tuple[dataclasses.Field, Any], ...]:
    """Each field of a table and its resolved annotation (resolving costs more than the check)."""
    hints = typing.get_type_hints(cls)
    return tuple((f, hints[f.name]) for f in dataclasses.fields(cls))


def parse_table(cls: type, table: Any, section: str, *, ignore: tuple[str, ...] = ()) -> Any:
    """Validate the TOML table ``table`` of ``[section]`` against the dataclass ``cls``.

    Keys in ``ignore`` belong to another dataclass of the same table (a loop family's).
    """
    if not isinstance(table, dict):
        raise SpecError(f"{section} must be a table [{section}] (got {table!r})")
    names = table_keys(cls)
    for name in table:
        if name not in names and name not in ignore:
            raise SpecError(f"unknown key {section}.{name} (known: {', '.join(names + ignore)})")
    values = {}
    for f, annotation in _fields(cls):
        where = f"{section}.{f.name}"
        if f.name not in table:
            if f.default is REQUIRED:
                raise SpecError(f"missing required key {where}")
            continue
        values[f.name] = _convert(table[f.name], annotation, where, dict(f.metadata))
    return cls(**values)


def describe_table(cls: type, section: str) -> list[str]:
    """One line per key: ``section.key = default  (bounds)  doc`` (for ``python -m pipeline keys``)."""
    lines = []
    for f in dataclasses.fields(cls):
        meta = f.metadata
        bounds = [
            f"{word} {meta[b]:g}"
            for b, word in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
            if meta.get(b) is not None
        ]
        if meta.get("choices"):
            bounds.append("one of " + ", ".join(meta["choices"]))
        default = "(required)" if f.default is REQUIRED else repr(f.default)
        extra = f"  [{'; '.join(bounds)}]" if bounds else ""
        lines.append(f"{section}.{f.name} = {default}{extra}  {meta.get('doc', '')}".rstrip())
    return lines


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table ([[sweep.vary]] tables are written as a list of them)
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r}")


def dump_toml(data: dict[str, dict[str, Any]]) -> str:
    """A TOML document of tables of plain values (the inverse of ``tomllib.loads`` for specs)."""
    lines: list[str] = []
    for section, table in data.items():
        lines += ([""] if lines else []) + [f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
