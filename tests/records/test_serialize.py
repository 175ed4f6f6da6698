"""The one results serializer: entries in order, optional keys, spread keys, values as JSON holds them."""

import json
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pipeline.serialize import OMIT, SPREAD, present, to_json


@dataclass
class Inner:
    nit: int
    theta: tuple[float, ...]

    JSON: ClassVar = (("iterations", "nit"), "theta")


@dataclass
class Outer:
    name: str
    values: np.ndarray
    inner: Inner
    extra: float | None = None
    parts: dict | None = None

    @property
    def count(self):
        return len(self.values)

    JSON: ClassVar = (
        "name",
        "count",
        ("values", "values"),
        ("first", lambda o: np.float64(o.values[0])),
        "inner",
        ("extra", present("extra")),
        ("never", lambda o: OMIT),
        (SPREAD, lambda o: o.parts or {}),
        ("inners", lambda o: [o.inner, o.inner]),
    )


def test_entries_in_order_with_optional_and_spread_keys():
    inner = Inner(3, (0.5, 1.5))
    got = to_json(Outer("a", np.array([1.0, 2.0]), inner, None, {"p": np.int64(4), "q": (1, 2)}))
    expected = {
        "name": "a",
        "count": 2,
        "values": [1.0, 2.0],
        "first": 1.0,
        "inner": {"iterations": 3, "theta": [0.5, 1.5]},
        "p": 4,
        "q": [1, 2],
        "inners": [{"iterations": 3, "theta": [0.5, 1.5]}] * 2,
    }
    assert got == expected
    assert list(got) == list(expected)  # results.json keeps the entries' order
    assert json.dumps(got) == json.dumps(expected)  # plain Python values only: the same text
    with_extra = to_json(Outer("b", np.array([3.0]), inner, 0.25))
    assert list(with_extra) == ["name", "count", "values", "first", "inner", "extra", "inners"]
    assert isinstance(with_extra["first"], float) and type(got["p"]) is int  # numpy's int64 is no JSON number
