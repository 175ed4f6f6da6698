"""Counts and distances in words for the messages people read: ``counted(1, "line")`` is "1 line",
``counted(3, "line")`` "3 lines"; ``distance(0.05)`` "0.05 rad"."""

import math

#: what a clearance without a value says: the loop's plane holds no singular configuration
NO_SINGULAR = "no singular configuration in its plane"


def distance(x: float, spec: str = ".3g") -> str:
    """A clearance [rad] in words: ``x`` formatted by ``spec`` with its unit, or "unbounded" and
    :data:`NO_SINGULAR` where there is no distance (inf)."""
    return f"{x:{spec}} rad" if math.isfinite(x) else f"unbounded ({NO_SINGULAR})"


def finite(x: float | None) -> float | None:
    """``x`` where it is a number, None (results.json's null) where it is none (inf, NaN or None)."""
    return x if x is not None and math.isfinite(x) else None


def counted(n: int, word: str, plural: str | None = None) -> str:
    """``n`` and ``word``, in the plural (``plural``, else ``word`` + "es" after s/sh/ch/x, else + "s")
    unless n is 1."""
    if n == 1:
        return f"1 {word}"
    if plural is None:
        plural = word + ("es" if word.endswith(("s", "sh", "ch", "x")) else "s")
    return f"{n} {plural}"
