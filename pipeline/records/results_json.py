"""results.json: the run's numbers as plain JSON (no NaN), assembled from the stage results.

Each stage result gives its own fragment (:func:`~pipeline.serialize.to_json` of its
class's ``JSON`` entries, next to its definition) and its key (``section``); this module only puts
them together.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..model.arm import Arm
from ..results import ArmSummary
from ..serialize import to_json


def robot_json(arm: Arm) -> dict[str, Any]:
    """results.json's ``robot``: the arm's summary (:class:`~pipeline.results.ArmSummary`)."""
    return to_json(ArmSummary.of(arm))


def results_dict(
    status: str,
    error: str | None,
    experiment: str,
    arm: Arm | None = None,
    *,
    stage_results: list[Any] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The results.json document; sections appear as their stages completed."""
    out: dict[str, Any] = {"status": status, "error": error, "experiment": experiment}
    if arm is not None:
        out["robot"] = robot_json(arm)
    for result in stage_results or []:
        out[result.section] = to_json(result)
    out.update(extra or {})
    return out


def check_finite(node: Any, where: str = "results") -> None:
    """A ValueError naming the first number of ``node`` (nested dicts and lists) that is not finite."""
    try:
        json.dumps(node, allow_nan=False)  # every number finite (the common case, at C speed)
        return
    except (ValueError, TypeError):  # a non-finite number, or a value JSON has no form for: look closer
        pass
    _locate_non_finite(node, where)


def _locate_non_finite(node: Any, where: str) -> None:
    if isinstance(node, np.ndarray | np.generic):  # numpy's, as the lists and numbers they hold
        node = node.tolist()
    if isinstance(node, float) and not math.isfinite(node):
        raise ValueError(f"{where} is not a finite number ({node})")
    if isinstance(node, dict):
        for k, v in node.items():
            _locate_non_finite(v, f"{where}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _locate_non_finite(v, f"{where}[{i}]")


def write_results(path: Path, document: dict[str, Any]) -> None:
    """Write results.json whole or not at all (a temporary file renamed into place: a full disk leaves
    the previous version); a non-finite number is an error (ValueError), never written as NaN."""
    check_finite(document)
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    partial = path.with_name(path.name + ".partial")
    try:
        partial.write_text(text)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
