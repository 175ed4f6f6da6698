"""Reference numbers from outside the code (tests/data/, with their source in tests/data/README.md)."""

import csv
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"


def loop_curve() -> list[dict]:
    """The rows of loop_curve.csv: kind, a, b, phi, clearance (floats but the kind)."""
    with open(DATA / "loop_curve.csv") as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        return [{k: (v if k == "kind" else float(v)) for k, v in row.items()} for row in rows]


def main_branch() -> dict[float, tuple[float, float]]:
    """The φ ≈ −0.04 branch from a = 0.40 on (the part clear of det J_G = 0): a → (φ, clearance)."""
    return {r["a"]: (r["phi"], r["clearance"]) for r in loop_curve() if r["kind"] == "main" and r["a"] >= 0.4}
