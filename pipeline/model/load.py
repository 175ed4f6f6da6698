"""Loading an arm in the model its URDF (or the spec) asks for: the one door from a file to an
:class:`~pipeline.model.arm.Arm`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from .arm import Arm
from .planar import PlanarArm
from .spatial import SpatialArm
from .urdf import describe_urdf


def load_arm(
    urdf: str | Path,
    end_effector: str | Sequence[str] = "end_effector",
    *,
    model: str = "auto",
    locked: Mapping[str, float] | None = None,
    task: str = "position",
) -> Arm:
    """The arm of ``urdf`` in ``model`` ("auto": the planar model where every joint turns about ±z and every
    origin lies in the plane, :func:`~pipeline.model.urdf.is_planar`; else the spatial one), with the
    ``locked`` joints frozen; ``task`` (the spatial model's margin rows) is "position" or "pose"."""
    kind = describe_urdf(urdf, model=model, locked=locked).model
    if kind == "planar":
        return PlanarArm(urdf, end_effector, locked=locked)
    return SpatialArm(urdf, end_effector, locked=locked, task=task)
