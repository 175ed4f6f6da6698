r"""A spatial arm as a MuJoCo model (MJCF): a free joint base and the arm's tree, zero gravity, RK4.

Built from the rigid bodies Pinocchio makes of the URDF (:class:`~pipeline.model.spatial_tree.SpatialTree`:
fixed links merged into the body they ride on, locked joints frozen at their values): one MuJoCo body
per joint pose. The base is a body on a ``free`` joint, so MuJoCo's coordinates are

- ``qpos`` = (p0 [m], quaternion w, x, y, z, joints…) and ``qvel`` = (v0 [m/s] in the **inertial** frame,
  ω0 [rad/s] in the **base** frame, joint rates…);

Pinocchio's free-flyer has the base origin's velocity in base coordinates instead (v_pin = R0ᵀ v0), and the
mass matrices agree under that map (tested against ``pin.crba`` to 1e-10). Every arm joint is a ``hinge``
or ``slide`` about its axis at its placement (position and quaternion in the parent body), with the URDF's
limits; every body carries its mass at its CoM with its full tensor (``fullinertia``, about the CoM, in
the body's frame). A body named ``world`` (a published URDF's root) is ``world_`` (MuJoCo's own worldbody is
``world``). A body without mass gets 1e-9 kg and 1e-12 kg·m² (MuJoCo needs a positive mass on a
body with joints), below anything the dynamics resolve. An end effector is a ``site``.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import UrdfError
from .arm import Arm
from .mjcf import TINY_INERTIA, TINY_MASS, mjcf_xml, number, option
from .planar import PlanarArm
from .spatial import SpatialArm


def _vector(values: np.ndarray) -> str:
    return " ".join(number(v) for v in values)


def _quat(rotation: np.ndarray) -> str:
    """MuJoCo's quaternion (w, x, y, z) of a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return _vector(np.array([w, x, y, z]))


def spatial_mjcf_xml(
    arm: SpatialArm, timestep: float = 1e-3, *, joint_damping: float = 0.0, friction: float = 0.0
) -> str:
    """The MJCF document of the spatial ``arm`` (module doc): ``timestep`` [s] of RK4, and each arm joint's viscous
    ``joint_damping`` [N·m·s/rad] and Coulomb ``friction`` (MuJoCo's frictionloss) [N·m]."""
    return _SpatialMjcf(arm, joint_damping, friction).document(timestep)


def arm_mjcf_xml(arm: Arm, timestep: float = 1e-3, *, joint_damping: float = 0.0, friction: float = 0.0) -> str:
    """The MJCF document of any arm: :func:`spatial_mjcf_xml` for a spatial arm, :func:`~pipeline.model.mjcf.mjcf_xml`
    (planar base joints) for a planar one."""
    if isinstance(arm, SpatialArm):
        return spatial_mjcf_xml(arm, timestep, joint_damping=joint_damping, friction=friction)
    if isinstance(arm, PlanarArm):
        return mjcf_xml(arm, timestep, joint_damping=joint_damping, friction=friction)
    raise TypeError(f"no MJCF for an arm of kind {arm.kind!r}")


class _SpatialMjcf:
    """The MJCF of a spatial arm, body by body from its spatial tree."""

    def __init__(self, arm: SpatialArm, joint_damping: float, friction: float):
        self.arm, self.tree, self.damping, self.friction = arm, arm.tree, joint_damping, friction
        self.children: dict[int, list[int]] = {}
        for k, parent in enumerate(self.tree.parents):
            self.children.setdefault(int(parent), []).append(k + 1)
        #: the name of each pose's body: the body of the URDF that its joint moves (the base for pose 0)
        self.names: dict[int, str] = {}
        for pose in range(len(self.tree.parents) + 1):
            name = arm.body_names[0 if pose == 0 else 1 + int(self.tree.columns[pose - 1])]
            while name in ("world", *self.names.values()):  # MuJoCo's worldbody is "world"
                name += "_"
            self.names[pose] = name

    def inertial(self, pose: int, indent: str) -> str:
        tree = self.tree
        mass, tensor = float(tree.masses[pose]), np.array(tree.inertias[pose], float)
        if mass <= TINY_MASS:
            mass, tensor = TINY_MASS, np.eye(3) * TINY_INERTIA
        moments = np.linalg.eigvalsh(tensor)
        if moments[0] <= 0.0 or 2.0 * moments[-1] > moments.sum() * (1.0 + 1e-9):
            raise UrdfError(
                f"{self.arm.urdf_path}: body {self.names[pose]!r} has the principal moments "
                f"{', '.join(f'{m:.4g}' for m in moments)} kg·m², which no rigid body has (each must be positive and "
                "at most the sum of the other two): MuJoCo's compiler refuses them; give the link a physical tensor"
            )
        full = (tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2])
        return (
            f'{indent}<inertial pos="{_vector(tree.levers[pose])}" mass="{number(mass)}" '
            f'fullinertia="{_vector(np.array(full))}"/>\n'
        )

    def sites(self, pose: int, indent: str) -> str:
        ends = self.arm.end_effector_frames
        return "".join(
            f'{indent}<site name={quoteattr(name)} pos="{_vector(ends.translations[k])}" '
            f'quat="{_quat(ends.rotations[k])}" size="0.01"/>\n'
            for k, name in enumerate(self.arm.end_effectors)
            if int(ends.poses[k]) == pose
        )

    def body(self, pose: int, depth: int) -> str:
        """The body of joint pose ``pose`` (its joint, inertial and sites) and, nested, those below it."""
        arm, tree, indent, k = self.arm, self.tree, "  " * (depth + 2), pose - 1
        column = int(tree.columns[k])
        lo, hi = arm.joint_limits[column]
        limit = f' range="{number(lo)} {number(hi)}"' if math.isfinite(lo) and math.isfinite(hi) else ""
        kind = "slide" if tree.prismatic[k] else "hinge"
        out = (
            f'{indent}<body name={quoteattr(self.names[pose])} pos="{_vector(tree.translations[k])}" '
            f'quat="{_quat(tree.rotations[k])}">\n'
            f'{indent}  <joint name={quoteattr(arm.joint_names[column])} type="{kind}" '
            f'axis="{_vector(tree.axes[k])}"{limit} damping="{number(self.damping)}" '
            f'frictionloss="{number(self.friction)}"/>\n'
        )
        out += self.inertial(pose, indent + "  ") + self.sites(pose, indent + "  ")
        for child in self.children.get(pose, []):
            out += self.body(child, depth + 1)
        return out + f"{indent}</body>\n"

    def document(self, timestep: float) -> str:
        base = (
            f"    <body name={quoteattr(self.names[0])}>\n"
            '      <freejoint name="base"/>\n'
            + self.inertial(0, "      ")
            + self.sites(0, "      ")
            + "".join(self.body(child, 1) for child in self.children.get(0, []))
            + "    </body>\n"
        )
        return (
            f"<mujoco model={quoteattr(self.arm.description.robot_name)}>\n"
            "  <!-- generated from the URDF by pipeline.model.mjcf_spatial: a free-floating base (free joint), zero\n"
            "       gravity, one body per joint (fixed links merged), full inertia tensors -->\n"
            '  <compiler angle="radian" autolimits="true"/>\n'
            + option(timestep)
            + "  <worldbody>\n"
            + base
            + "  </worldbody>\n</mujoco>\n"
        )
