"""Validation of a URDF as a planar serial arm on a free-floating base.

Pinocchio parses any URDF; this module checks, before Pinocchio sees the file, that the
robot is what the momentum equations of the note assume:

- one root link (the spacecraft base) and a single chain of joints below it (no branching);
- every joint is revolute (or continuous) about ±z, or fixed; no prismatic, floating or
  planar joints, no tilted axis, and no roll or pitch in a joint origin, so that every
  body moves in the xy plane;
- every link that has an ``<inertial>`` has a mass from a milligram to 10⁹ kg and a positive izz
  (the moment of inertia about the world z axis through its CoM, kg·m²); links without one are
  massless frames on fixed joints (the end effector, for instance), and every body a revolute
  joint moves has a mass;
- no DTD or entity (Pinocchio's parser and this one would read the file differently), and
  offsets within 1 km;
- every revolute joint has a ``<limit>`` with lower < upper (continuous joints have none), and no
  joint mimics another;
- every inertia tensor is one a rigid body can have: positive semi-definite, its principal
  moments obeying the triangle inequality;
- at least two revolute joints.

Each failure raises :class:`~pipeline.errors.UrdfError` naming the file and the joint or link.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UrdfError

_TOL = 1e-9
MAX_URDF_BYTES = 16 << 20  #: the largest URDF read
MASS_RANGE = (1e-6, 1e9)  #: kg, a link's mass: a milligram to a million tonnes
MAX_INERTIA = 1e12  #: kg·m², the largest inertia component
MAX_OFFSET = 1e3  #: m, the largest joint origin or CoM offset
_REVOLUTE = ("revolute", "continuous")


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the chain, in order from the base outward."""

    name: str
    type: str
    parent: str
    child: str
    axis_sign: float  #: +1 for an axis along +z, -1 along -z, 0 for a fixed joint
    limits: tuple[float, float] | None = None  #: (lower, upper) of a revolute joint, rad; None: continuous or fixed

    @property
    def bounds(self) -> tuple[float, float]:
        """(lower, upper) [rad]: the limits, or ±inf for a joint without them (continuous)."""
        return self.limits if self.limits is not None else (-math.inf, math.inf)


@dataclass(frozen=True)
class ArmDescription:
    """What the URDF declares: the base link and the chain of joints below it."""

    path: Path
    robot_name: str
    base_link: str
    joints: tuple[ChainJoint, ...]

    @property
    def revolute_joints(self) -> tuple[ChainJoint, ...]:
        return tuple(j for j in self.joints if j.type in _REVOLUTE)

    @property
    def base_fixed(self) -> tuple[str, ...]:
        """The links and joints fixed to the base (the base link and what fixed joints carry before
        the first revolute joint): no joint moves them, so none can be an end effector."""
        names = [self.base_link]
        for j in self.joints:
            if j.type in _REVOLUTE:
                break
            names += [j.name, j.child]
        return tuple(names)

    def check_end_effector(self, name: str) -> None:
        """Refuse an end effector that no joint moves (the base, or a frame fixed to it)."""
        if name in self.base_fixed:
            raise UrdfError(
                f"{self.path}: the end effector '{name}' is fixed to the base '{self.base_link}': no joint moves "
                "it, so it has no generalized Jacobian; name a link the arm carries (robot.end_effector)"
            )


def _floats(text: str | None, count: int, where: str) -> np.ndarray:
    if text is None:
        return np.zeros(count)
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        raise UrdfError(f"{where}: '{text}' is not a list of {count} numbers") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise UrdfError(f"{where}: '{text}' is not a list of {count} finite numbers")
    return values


def _rotation_rpy(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _check_link(link: ET.Element, where: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise UrdfError(f"{where}: <inertial> has no <mass>")
    mass = _floats(mass_el.get("value"), 1, f"{where} mass")[0]
    if not MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
        raise UrdfError(
            f"{where}: mass must be between {MASS_RANGE[0]:g} and {MASS_RANGE[1]:g} kg (got {mass:g} kg; a link "
            "that carries no mass is a frame on a fixed joint)"
        )
    inertia = inertial.find("inertia")
    if inertia is None:
        raise UrdfError(f"{where}: <inertial> has no <inertia>")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {}
    for name in names:
        vals[name] = _floats(inertia.get(name, "0"), 1, f"{where} inertia {name}")[0]
        if abs(vals[name]) > MAX_INERTIA:
            raise UrdfError(f"{where}: inertia {name} = {vals[name]:g} kg·m² is beyond {MAX_INERTIA:g} kg·m²")
    tensor = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    eigen = np.linalg.eigvalsh(tensor)
    if eigen[0] < -_TOL * max(1.0, abs(eigen[-1])):
        raise UrdfError(
            f"{where}: the inertia tensor is not positive semi-definite (principal moments "
            f"{', '.join(f'{e:.4g}' for e in eigen)} kg·m²)"
        )
    if eigen[0] + eigen[1] < eigen[2] * (1 - 1e-9) - _TOL:
        raise UrdfError(
            f"{where}: the principal moments {', '.join(f'{e:.4g}' for e in eigen)} kg·m² break the "
            "triangle inequality (each must be at most the sum of the other two): no rigid body has them. Planar "
            "motion uses izz only; for a flat body give ixx = iyy = izz/2"
        )
    origin = inertial.find("origin")
    com = _floats(origin.get("xyz") if origin is not None else None, 3, f"{where} inertial xyz")
    if np.max(np.abs(com)) > MAX_OFFSET:
        raise UrdfError(
            f"{where}: the CoM offset {origin.get('xyz') if origin is not None else ''} is beyond {MAX_OFFSET:g} m"
        )
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, f"{where} inertial rpy")
    rot = _rotation_rpy(rpy)
    izz_world = (rot @ tensor @ rot.T)[2, 2]
    if izz_world <= 0:
        raise UrdfError(f"{where}: izz must be > 0 (got {izz_world:g} kg·m²)")


def _limits(joint: ET.Element, where: str) -> tuple[float, float]:
    """(lower, upper) of a revolute joint's <limit>, rad; a revolute joint must have one."""
    limit = joint.find("limit")
    if limit is None or limit.get("lower") is None or limit.get("upper") is None:
        raise UrdfError(
            f"{where}: a revolute joint needs <limit lower=... upper=...> in rad "
            '(use type="continuous" for a joint without limits)'
        )
    lower = _floats(limit.get("lower"), 1, f"{where} limit lower")[0]
    upper = _floats(limit.get("upper"), 1, f"{where} limit upper")[0]
    if not lower < upper:
        raise UrdfError(f"{where}: limit lower = {lower:g} must be below upper = {upper:g} rad")
    return float(lower), float(upper)


def _check_joint(joint: ET.Element, where: str) -> ChainJoint:
    jtype = joint.get("type")
    name = joint.get("name") or ""
    parent, child = joint.find("parent"), joint.find("child")
    parent_link = parent.get("link") if parent is not None else None
    child_link = child.get("link") if child is not None else None
    if not parent_link or not child_link:
        raise UrdfError(f"{where}: needs <parent link=...> and <child link=...>")
    if joint.find("mimic") is not None:
        raise UrdfError(
            f"{where}: <mimic> joints are not supported (each joint of the arm moves on its own); "
            "remove the <mimic> element or the joint"
        )
    limits = None
    origin = joint.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, f"{where} origin xyz")
    if np.max(np.abs(xyz)) > MAX_OFFSET:
        raise UrdfError(
            f"{where}: origin xyz {origin.get('xyz') if origin is not None else ''} is beyond {MAX_OFFSET:g} m"
        )
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, f"{where} origin rpy")
    if abs(rpy[0]) > _TOL or abs(rpy[1]) > _TOL:
        raise UrdfError(
            f"{where}: origin rpy has roll/pitch ({rpy[0]:g}, {rpy[1]:g}); a planar arm allows only a yaw rotation"
        )
    if jtype == "fixed":
        sign = 0.0
    elif jtype in _REVOLUTE:
        axis_el = joint.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0", 3, f"{where} axis")
        norm = np.linalg.norm(axis)
        if norm == 0:
            raise UrdfError(f"{where}: axis is the zero vector")
        axis = axis / norm
        if abs(abs(axis[2]) - 1.0) > _TOL:
            raise UrdfError(
                f"{where}: axis {axis_el.get('xyz') if axis_el is not None else '1 0 0 (default)'} "
                "is not along ±z; a planar arm needs revolute joints about z"
            )
        sign = float(np.sign(axis[2]))
        if jtype == "revolute":
            limits = _limits(joint, where)
    else:
        raise UrdfError(
            f"{where}: type '{jtype}' is not allowed; a planar arm has only revolute joints about z and fixed joints"
        )
    return ChainJoint(name, jtype, parent_link, child_link, sign, limits)


def describe_urdf(path: str | Path) -> ArmDescription:
    """Parse and validate ``path``; return its base link and joint chain, or raise UrdfError."""
    path = Path(path)
    if not path.is_file():
        raise UrdfError(f"URDF file not found: {path}")
    size = path.stat().st_size
    if size > MAX_URDF_BYTES:
        raise UrdfError(f"{path}: {size} bytes; a URDF of a planar arm is far smaller (at most {MAX_URDF_BYTES})")
    raw = path.read_bytes()
    if b"<!doctype" in raw.lower() or b"<!entity" in raw.lower():
        raise UrdfError(
            f"{path}: the file has a DTD (<!DOCTYPE …> or <!ENTITY …>); Pinocchio's URDF parser does not read "
            "entities the way this check does (an entity's value is silently dropped), so neither is allowed: "
            "write the values in place"
        )
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise UrdfError(f"{path}: malformed XML ({exc})") from None
    if root.tag != "robot":
        raise UrdfError(f"{path}: the root element is <{root.tag}>, not <robot>")

    links = {}
    for link_el in root.findall("link"):
        lname = link_el.get("name")
        if not lname:
            raise UrdfError(f"{path}: a <link> has no name")
        if lname in links:
            raise UrdfError(f"{path}: link '{lname}' is declared twice")
        _check_link(link_el, f"{path}: link '{lname}'")
        links[lname] = link_el
    if not links:
        raise UrdfError(f"{path}: no <link> elements")

    joints: list[ChainJoint] = []
    for k, joint_el in enumerate(root.findall("joint"), 1):
        jname = joint_el.get("name")
        if not jname:
            raise UrdfError(f"{path}: joint number {k} (<joint> element {k} in the file) has no name")
        if any(j.name == jname for j in joints):
            raise UrdfError(f"{path}: joint '{jname}' is declared twice")
        joints.append(_check_joint(joint_el, f"{path}: joint '{jname}'"))
    children_of: dict[str, list[ChainJoint]] = {}
    child_links = set()
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise UrdfError(f"{path}: joint '{j.name}' refers to unknown link '{end}'")
        if j.child in child_links:
            raise UrdfError(f"{path}: link '{j.child}' has more than one parent joint")
        child_links.add(j.child)
        children_of.setdefault(j.parent, []).append(j)

    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise UrdfError(f"{path}: expected one root link (the base), found {roots}")
    base = roots[0]
    if links[base].find("inertial") is None:
        raise UrdfError(f"{path}: the base link '{base}' has no <inertial>; the base needs a mass")

    chain: list[ChainJoint] = []
    link = base
    while link in children_of:
        below = children_of[link]
        if len(below) > 1:
            raise UrdfError(
                f"{path}: link '{link}' branches into joints "
                f"{[j.name for j in below]}; only serial chains are supported"
            )
        chain.append(below[0])
        link = below[0].child
    if len(chain) != len(joints):
        raise UrdfError(f"{path}: some joints are not connected to the base '{base}'")
    bodies: list[tuple[str, list[str]]] = []  # (revolute joint, the links of the rigid body it moves)
    for j in chain:
        if j.type in _REVOLUTE:
            bodies.append((j.name, [j.child]))
        elif bodies:
            bodies[-1][1].append(j.child)
    for mover, body in bodies:
        if all(links[name].find("inertial") is None for name in body):
            names = ", ".join(f"'{name}'" for name in body)
            raise UrdfError(
                f"{path}: link {names} moves with joint '{mover}' but has no <inertial>: a moving body needs a "
                "mass (as an explicit zero mass is refused, so is a missing one); give it an <inertial>"
            )
    description = ArmDescription(path, root.get("name", path.stem), base, tuple(chain))
    if len(description.revolute_joints) < 2:
        raise UrdfError(
            f"{path}: found {len(description.revolute_joints)} revolute joint(s); a planar arm needs at least 2"
        )
    return description
