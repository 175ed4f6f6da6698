"""Validation of a URDF as a planar tree on a free-floating base.

Pinocchio parses any URDF; this module checks, before Pinocchio sees the file, that the
robot is what the momentum equations of the note assume:

- one root link (the spacecraft base) and a tree of joints below it: one arm, several arms on
  the base (a dual-arm spacecraft), or branches further out; joints are ordered depth-first from
  the base, a link's children in file order (the order of θ's entries everywhere);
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
- every inertia tensor is positive semi-definite, and its principal moments should obey the
  triangle inequality. Planar motion reads only izz (about the world z axis), so a tensor that
  breaks the inequality with a positive izz (the common placeholder ixx = iyy = 0, or 1) is a
  warning naming the link (:attr:`ArmDescription.warnings`), not a refusal;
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
class TreeJoint:
    """One joint of the tree, in depth-first order from the base."""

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
    """What the URDF declares: the base link and the tree of joints below it, depth-first."""

    path: Path
    robot_name: str
    base_link: str
    joints: tuple[TreeJoint, ...]
    warnings: tuple[str, ...] = ()  #: what the file does that planar motion ignores (placeholder ixx, iyy)

    @property
    def revolute_joints(self) -> tuple[TreeJoint, ...]:
        return tuple(j for j in self.joints if j.type in _REVOLUTE)

    @property
    def base_fixed(self) -> tuple[str, ...]:
        """The links and joints fixed to the base (the base link and what fixed joints carry before
        the first revolute joint): no joint moves them, so none can be an end effector."""
        names, fixed = [self.base_link], {self.base_link}
        for j in self.joints:  # depth-first: a parent comes before its children
            if j.type == "fixed" and j.parent in fixed:
                fixed.add(j.child)
                names += [j.name, j.child]
        return tuple(names)

    def link_joint(self, link: str) -> str | None:
        """The revolute joint that moves ``link`` (the nearest one above it), None on the base's body."""
        parents = {j.child: j for j in self.joints}
        while link in parents:
            joint = parents[link]
            if joint.type in _REVOLUTE:
                return joint.name
            link = joint.parent
        return None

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


def _check_link(link: ET.Element, where: str) -> str | None:
    """Refuse a link planar motion cannot use; return a warning for what it ignores (or None)."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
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
    moments = ", ".join(f"{e:.4g}" for e in eigen)
    if eigen[0] < -_TOL * max(1.0, abs(eigen[-1])):
        raise UrdfError(
            f"{where}: the inertia tensor is not positive semi-definite (principal moments {moments} kg·m²)"
        )
    warning = None
    if eigen[0] + eigen[1] < eigen[2] * (1 - 1e-9) - _TOL:
        warning = f"the principal moments {moments} kg·m² break the triangle inequality"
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
    if warning is None:
        return None
    return (
        f"{where}: {warning}: no rigid body has them, but planar motion reads only izz = {izz_world:g} kg·m², "
        "so the arm is loaded as it is (for a flat body give ixx = iyy = izz/2)"
    )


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


def _check_joint(joint: ET.Element, where: str) -> TreeJoint:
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
    elif jtype == "prismatic":
        raise UrdfError(
            f"{where}: a prismatic joint is not supported (the connection and J_G here are per radian of revolute "
            'joints about z); fix it at one length (type="fixed") or model the slide as a revolute pair'
        )
    else:
        raise UrdfError(
            f"{where}: type '{jtype}' is not allowed; a planar arm has only revolute (or continuous) joints about "
            "z and fixed joints"
        )
    return TreeJoint(name, jtype, parent_link, child_link, sign, limits)


def describe_urdf(path: str | Path) -> ArmDescription:
    """Parse and validate ``path``; return its base link and joint tree, or raise UrdfError."""
    path = Path(path)
    root = _robot_element(path)
    links, warnings = _links(root, path)
    joints = _joints(root, path)
    base, tree = _tree(path, links, joints)
    _check_bodies(path, links, base, tree)
    description = ArmDescription(path, root.get("name", path.stem), base, tuple(tree), tuple(warnings))
    if len(description.revolute_joints) < 2:
        raise UrdfError(
            f"{path}: found {len(description.revolute_joints)} revolute joint(s); a planar arm needs at least 2"
        )
    return description


def _robot_element(path: Path) -> ET.Element:
    """The file's ``<robot>`` element: a file of bounded size, without a DTD, of well-formed XML."""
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
    return root


def _links(root: ET.Element, path: Path) -> tuple[dict[str, ET.Element], list[str]]:
    """Every link by name, each checked (:func:`_check_link`), and the warnings of those loaded as they are."""
    links, warnings = {}, []
    for link_el in root.findall("link"):
        lname = link_el.get("name")
        if not lname:
            raise UrdfError(f"{path}: a <link> has no name")
        if lname in links:
            raise UrdfError(f"{path}: link '{lname}' is declared twice")
        warning = _check_link(link_el, f"{path}: link '{lname}'")
        if warning is not None:
            warnings.append(warning)
        links[lname] = link_el
    if not links:
        raise UrdfError(f"{path}: no <link> elements")
    return links, warnings


def _joints(root: ET.Element, path: Path) -> list[TreeJoint]:
    """Every joint, in file order, each checked (:func:`_check_joint`)."""
    joints: list[TreeJoint] = []
    for k, joint_el in enumerate(root.findall("joint"), 1):
        jname = joint_el.get("name")
        if not jname:
            raise UrdfError(f"{path}: joint number {k} (<joint> element {k} in the file) has no name")
        if any(j.name == jname for j in joints):
            raise UrdfError(f"{path}: joint '{jname}' is declared twice")
        joints.append(_check_joint(joint_el, f"{path}: joint '{jname}'"))
    return joints


def _tree(path: Path, links: dict[str, ET.Element], joints: list[TreeJoint]) -> tuple[str, list[TreeJoint]]:
    """The one root link (the base) and the joints depth-first from it, a link's children in file order."""
    children_of: dict[str, list[TreeJoint]] = {}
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
    tree: list[TreeJoint] = []
    below = list(reversed(children_of.get(base, [])))
    while below:
        joint = below.pop()
        tree.append(joint)
        below += reversed(children_of.get(joint.child, []))
    if len(tree) != len(joints):
        raise UrdfError(f"{path}: some joints are not connected to the base '{base}'")
    return base, tree


def _check_bodies(path: Path, links: dict[str, ET.Element], base: str, tree: list[TreeJoint]) -> None:
    """Every body a revolute joint moves (its link and what fixed joints carry with it) has a mass."""
    body_of: dict[str, str | None] = {base: None}  # link → the revolute joint moving it (None: the base's)
    bodies: dict[str, list[str]] = {}  # revolute joint → the links of the rigid body it moves
    for j in tree:
        if j.type in _REVOLUTE:
            body_of[j.child] = j.name
            bodies[j.name] = [j.child]
        else:
            mover = body_of[j.child] = body_of[j.parent]
            if mover is not None:
                bodies[mover].append(j.child)
    for mover, body in bodies.items():
        if all(links[name].find("inertial") is None for name in body):
            names = ", ".join(f"'{name}'" for name in body)
            raise UrdfError(
                f"{path}: link {names} moves with joint '{mover}' but has no <inertial>: a moving body needs a "
                "mass (as an explicit zero mass is refused, so is a missing one); give it an <inertial>"
            )
