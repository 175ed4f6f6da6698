"""The model layer: a URDF checked as a planar arm, loaded into Pinocchio on a planar root joint.

The only layer that talks to Pinocchio. Everything above works on numpy arrays of joint angles.
The arm's names (:mod:`pipeline.model.arm`) are imported on first use, so that the URDF's checks
(:mod:`pipeline.model.urdf`) can run before Pinocchio is imported.
"""

from typing import TYPE_CHECKING, Any

from .singularity import SINGULAR_THRESHOLD, crosses_singularity, singularity_margin
from .urdf import ArmDescription, TreeJoint, describe_urdf

if TYPE_CHECKING:
    from .arm import Body, FreeFloatingArm, Kinematics, rotation

_ARM = ("Body", "FreeFloatingArm", "Kinematics", "rotation")


def __getattr__(name: str) -> Any:
    if name in _ARM:
        from . import arm

        return getattr(arm, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "SINGULAR_THRESHOLD",
    "ArmDescription",
    "Body",
    "FreeFloatingArm",
    "Kinematics",
    "TreeJoint",
    "crosses_singularity",
    "describe_urdf",
    "rotation",
    "singularity_margin",
]
