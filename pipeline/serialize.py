"""results.json from result objects: one serializer, :func:`to_json`, for every result.

A result class lists what results.json holds of it in its ``JSON`` class attribute, in order. An
entry is an attribute's name (a field or a property; the key is the name) or a pair (key, how),
``how`` an attribute's name or a function of the result. An entry whose value is :data:`OMIT` is
left out: a key that only some results have (the angular momentum's parts, a multi-frame arm's
task). The key :data:`SPREAD` writes a dict's (or a result's) keys in its place (a loop's
parameters, named by its family). :func:`present` writes an optional attribute only where it is not
None. Values are written one way everywhere (:func:`plain`): a result by its own entries, numpy
arrays, tuples and lists as lists, dicts key by key, numpy numbers as Python numbers (float64, a
float subclass, as it is), None as null.

Counts follow scipy's ``OptimizeResult`` in the objects (``nit`` iterations, ``nfev`` evaluations
of the function, ``njev`` of its gradient) and keep their documented results.json keys
(``iterations``, ``zeta_evaluations``, ``gradient_evaluations``), mapped in the entries.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Callable
from typing import Any

import numpy as np


class _Omit:
    def __repr__(self) -> str:
        return "OMIT"


OMIT = _Omit()  #: an entry's value that leaves its key out
SPREAD = "**"  #: an entry's key that writes its value's keys (a dict) in its place

#: an entry of a class's ``JSON``: an attribute's name, or (key, attribute's name or function of the result)
Entry = str | tuple[str, str | Callable[[Any], Any]]


def to_json(result: Any) -> dict[str, Any]:
    """The results.json fragment of a result: its class's ``JSON`` entries, in order."""
    keys, fetch, entries = _compiled(type(result))  # type: ignore[arg-type]
    if fetch is not None:  # attributes only: one fetch, and values that are JSON's own need nothing
        values = fetch(result)
        if len(keys) == 1:
            values = (values,)
        if _AS_THEY_ARE.issuperset(map(type, values)):
            return dict(zip(keys, values))
    out: dict[str, Any] = {}
    for key, get in entries:
        value = get(result)
        if type(value) in _AS_THEY_ARE:
            out[key] = value
        elif value is OMIT:
            continue
        elif key == SPREAD:
            out.update(plain(value))
        else:
            out[key] = plain(value)
    return out


@functools.cache
def _compiled(
    cls: type,
) -> tuple[tuple[str, ...], Callable[[Any], Any] | None, tuple[tuple[str, Callable[[Any], Any]], ...]]:
    """A class's ``JSON`` entries read once: their keys, one getter of every attribute where every
    entry names one (else None), and each entry as (key, getter)."""
    pairs = [(entry, entry) if isinstance(entry, str) else entry for entry in cls.JSON]  # type: ignore[attr-defined]
    keys = tuple(key for key, _ in pairs)
    names = [how for _, how in pairs if isinstance(how, str)]
    fetch = operator.attrgetter(*names) if len(names) == len(pairs) and SPREAD not in keys else None
    getters = tuple((key, operator.attrgetter(how) if isinstance(how, str) else how) for key, how in pairs)
    return keys, fetch, getters


def present(name: str) -> Callable[[Any], Any]:
    """An entry's ``how`` for an optional attribute: its value, or :data:`OMIT` where it is None."""

    def value(result: Any) -> Any:
        v = getattr(result, name)
        return OMIT if v is None else v

    return value


def plain(value: Any) -> Any:
    """A value as JSON holds it (see the module doc)."""
    kind = type(value)
    if kind in _AS_THEY_ARE:
        return value
    if kind is list or kind is tuple:
        return [v if type(v) in _AS_THEY_ARE else plain(v) for v in value]
    if hasattr(kind, "JSON"):
        return to_json(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


#: written as they are: JSON's own types, and numpy's float64 (a float, and written as one)
_AS_THEY_ARE = frozenset({float, int, str, bool, type(None), np.float64})
