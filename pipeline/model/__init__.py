"""The model layer: a URDF checked as a planar arm, loaded into Pinocchio on a planar root joint.

The only layer that talks to Pinocchio. Everything above works on numpy arrays of joint angles.
"""

from .arm import Body, FreeFloatingArm, Kinematics, rotation
from .singularity import SINGULAR_THRESHOLD, crosses_singularity, singularity_margin
from .urdf import ArmDescription, ChainJoint, describe_urdf

__all__ = [
    "SINGULAR_THRESHOLD",
    "ArmDescription",
    "Body",
    "ChainJoint",
    "FreeFloatingArm",
    "Kinematics",
    "crosses_singularity",
    "describe_urdf",
    "rotation",
    "singularity_margin",
]
