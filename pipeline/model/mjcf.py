r"""The arm as a MuJoCo model (MJCF), built from the same planar tree as the Pinocchio model.

The free-floating base is a body on three joints, slide x, slide y and hinge z (qpos = (x0, y0,
θ0): the base frame's pose, as Pinocchio's planar root joint has it); each arm joint is a hinge
about ±z at its placement (x, y, yaw) in its parent body, with the URDF's limits; every body
carries its mass at its CoM. Gravity is zero and the integrator RK4.

Planar motion sees only izz. MuJoCo's compiler refuses principal moments that break the triangle
inequality (A + B ≥ C), which planar URDFs' placeholder ixx and iyy often do; the generated model
gives every body ixx = iyy = izz, which a rigid body can have and which changes nothing in the
plane (every rotation is about z). A body without mass (a massless link of a chain) gets 1e-9 kg
and 1e-12 kg·m², below anything the dynamics resolve, because MuJoCo needs a positive mass on a
body with joints.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from .planar import PlanarArm

TINY_MASS, TINY_INERTIA = 1e-9, 1e-12  #: kg, kg·m²: a massless moving body in MuJoCo's terms


def number(x: float) -> str:
    return repr(float(x))


def option(timestep: float) -> str:
    """The MJCF ``<option>`` of every generated model: zero gravity, RK4 at ``timestep`` [s], and the constraint
    solver (a joint's frictionloss, its limits) run to convergence (``tolerance="0"``): an early stop leaves an
    acceleration that is not M⁻¹Jᵀf, a force that is not internal, and the floating base's momentum drifts
    (1e-7 kg·m²/s a 10 s cycle with friction at MuJoCo's default 1e-8; 1e-11 here)."""
    return f'  <option gravity="0 0 0" timestep="{number(timestep)}" integrator="RK4" tolerance="0"/>\n'


def mjcf_xml(arm: PlanarArm, timestep: float = 1e-3, *, joint_damping: float = 0.0, friction: float = 0.0) -> str:
    """The MJCF document of ``arm``: ``timestep`` [s] of the RK4 integrator, and each arm joint's
    viscous ``joint_damping`` [N·m·s/rad] and Coulomb ``friction`` (MuJoCo's frictionloss) [N·m]."""
    return _PlanarMjcf(arm, joint_damping, friction).document(timestep)


class _PlanarMjcf:
    """The MJCF of a planar arm, body by body from its planar tree."""

    def __init__(self, arm: PlanarArm, joint_damping: float, friction: float):
        self.arm, self.tree, self.damping, self.friction = arm, arm.tree, joint_damping, friction
        self.children: dict[int, list[int]] = {}
        for k, (parent, _, _, _) in enumerate(self.tree.chain):
            self.children.setdefault(parent, []).append(k + 1)
        self.bodies = {pose: (mass, cx, cy, izz) for pose, mass, cx, cy, izz in self.tree.bodies}

    def inertial(self, pose: int, indent: str) -> str:
        mass, cx, cy, izz = self.bodies.get(pose, (0.0, 0.0, 0.0, 0.0))
        mass, izz = max(mass, TINY_MASS), max(izz, TINY_INERTIA)
        return (
            f'{indent}<inertial pos="{number(cx)} {number(cy)} 0" mass="{number(mass)}" '
            f'diaginertia="{number(izz)} {number(izz)} {number(izz)}"/>\n'
        )

    def site(self, pose: int, indent: str) -> str:
        return "".join(
            f'{indent}<site name={quoteattr(name)} pos="{number(ex)} {number(ey)} 0" size="0.01"/>\n'
            for name, (at, (ex, ey, _)) in zip(self.arm.end_effectors, self.tree.end_effectors)
            if at == pose
        )

    def body(self, pose: int, depth: int) -> str:
        """The body of joint pose ``pose`` (its hinge, inertial and sites) and, nested, those below it."""
        arm, indent = self.arm, "  " * (depth + 2)
        _, (x, y, yaw), column, sign = self.tree.chain[pose - 1]
        lo, hi = arm.joint_limits[column]
        limit = f' range="{number(lo)} {number(hi)}"' if math.isfinite(lo) and math.isfinite(hi) else ""
        out = (
            f'{indent}<body name={quoteattr(arm.body_names[1 + column])} pos="{number(x)} {number(y)} 0" '
            f'euler="0 0 {number(yaw)}">\n'
            f'{indent}  <joint name={quoteattr(arm.joint_names[column])} type="hinge" axis="0 0 {int(sign)}"'
            f'{limit} damping="{number(self.damping)}" frictionloss="{number(self.friction)}"/>\n'
        )
        out += self.inertial(pose, indent + "  ") + self.site(pose, indent + "  ")
        for child in self.children.get(pose, []):
            out += self.body(child, depth + 1)
        return out + f"{indent}</body>\n"

    def document(self, timestep: float) -> str:
        base = (
            f'    <body name={quoteattr(self.arm.body_names[0])} pos="0 0 0">\n'
            '      <joint name="base_x" type="slide" axis="1 0 0"/>\n'
            '      <joint name="base_y" type="slide" axis="0 1 0"/>\n'
            '      <joint name="base_yaw" type="hinge" axis="0 0 1"/>\n'
            + self.inertial(0, "      ")
            + self.site(0, "      ")
            + "".join(self.body(child, 1) for child in self.children.get(0, []))
            + "    </body>\n"
        )
        return (
            f"<mujoco model={quoteattr(self.arm.description.robot_name)}>\n"
            "  <!-- generated from the URDF by pipeline.model.mjcf: a planar free-floating base (slide x, slide y,\n"
            "       hinge z), zero gravity; ixx = iyy = izz on every body (planar motion sees izz only) -->\n"
            '  <compiler angle="radian" autolimits="true"/>\n'
            + option(timestep)
            + "  <worldbody>\n"
            + base
            + "  </worldbody>\n</mujoco>\n"
        )
