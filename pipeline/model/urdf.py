r"""Validation of a URDF as a tree of joints on a free-floating base, for the planar or the spatial model.

Pinocchio parses any URDF; this module checks, before Pinocchio sees the file, that the robot is
what the momentum equations assume, and says which model it fits (:func:`describe_urdf`):

- one root link and a tree of joints below it (a closed kinematic loop, a link with two parents, is
  refused): one arm, several arms on the base, or branches further out; the moving joints are ordered
  depth-first from the root, a link's children in file order (the order of θ's entries everywhere).
  The base is the root and what fixed joints carry with it: a published arm's massless ``world``
  root fixed to its base link is one body with it;
- joints are revolute, continuous, prismatic or fixed; floating and planar joints are refused (the
  model adds the free-floating root itself), and so is ``<mimic>``; ``<transmission>``, ``<gazebo>``,
  visuals, collisions and mesh references are ignored;
- a link's ``<inertial>`` has a mass of 0 (a massless frame, as published URDFs give their tool and
  sensor frames) or from a milligram to 10⁹ kg, and a positive semi-definite inertia tensor; the
  base body has a mass;
- every revolute or prismatic joint has a ``<limit>`` with lower < upper (continuous joints have none);
- no DTD or entity (Pinocchio's parser and this one would read the file differently), offsets within
  1 km, at least two moving joints.

The **planar model** (``model = "planar"``) also needs every body to move in the xy plane: revolute
(or continuous) joints about ±z only, no roll or pitch in a joint origin, a mass and a positive izz on
every body a joint moves. ``model = "auto"`` picks it where the arm is planar (:func:`is_planar`: every
moving joint about ±z, every joint origin and CoM in the plane z = 0 with no roll or pitch), the
**spatial model** otherwise; ``"spatial"`` takes any arm. Inertia tensors whose principal moments
break the triangle inequality (the placeholder ixx = iyy = 0) are warnings naming the link
(:attr:`ArmDescription.warnings`), not refusals.

``locked`` joints (``robot.locked_joints``) are frozen at a value inside their limits: fixed joints
from then on (a gripper's fingers).

Each failure raises :class:`~pipeline.errors.UrdfError` naming the file and the joint or link.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import UrdfError

_TOL = 1e-9
MAX_URDF_BYTES = 16 << 20  #: the largest URDF read
MAX_LINKS = 256  #: the most links an arm may have (a humanoid has about 60; the batched model grows as links²)
MASS_RANGE = (1e-6, 1e9)  #: kg, a link's mass: a milligram to a million tonnes (or exactly 0: a frame)
MAX_INERTIA = 1e12  #: kg·m², the largest inertia component
MAX_OFFSET = 1e3  #: m, the largest joint origin or CoM offset
MODELS = ("auto", "planar", "spatial")  #: ``robot.model``
TASKS = ("position", "pose")  #: ``robot.task``: the rows of a spatial arm's J_G whose rank the margin watches
_REVOLUTE = ("revolute", "continuous")
_MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class TreeJoint:
    """One joint of the tree, in depth-first order from the base."""

    name: str
    type: str  #: revolute, continuous, prismatic or fixed (a locked joint is fixed)
    parent: str
    child: str
    axis_sign: float  #: +1 for an axis along +z, -1 along -z, 0 otherwise (a fixed joint, a tilted axis)
    limits: tuple[float, float] | None = None  #: (lower, upper) [rad, m for prismatic]; None: continuous or fixed
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  #: the unit axis in the joint's frame
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: the origin's offset in the parent's frame [m]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: the origin's roll, pitch, yaw [rad]
    locked: float | None = None  #: the value a locked joint is frozen at [rad, m]

    @property
    def bounds(self) -> tuple[float, float]:
        """(lower, upper) [rad, m]: the limits, or ±inf for a joint without them (continuous)."""
        return self.limits if self.limits is not None else (-math.inf, math.inf)

    @property
    def moving(self) -> bool:
        return self.type in _MOVING


@dataclass(frozen=True)
class ArmDescription:
    """What the URDF declares: the base link and the tree of joints below it, depth-first."""

    path: Path
    robot_name: str
    base_link: str
    joints: tuple[TreeJoint, ...]
    warnings: tuple[str, ...] = ()  #: what the file gives that the model loads as it is (placeholder tensors)
    model: str = "planar"  #: the model it was checked for: "planar" or "spatial"

    @property
    def arm_joints(self) -> tuple[TreeJoint, ...]:
        """The joints that move (revolute, continuous, prismatic; not locked), in θ's order."""
        return tuple(j for j in self.joints if j.moving)

    @property
    def locked(self) -> dict[str, float]:
        """The locked joints and their values [rad, m]."""
        return {j.name: j.locked for j in self.joints if j.locked is not None}

    @property
    def base_fixed(self) -> tuple[str, ...]:
        """The links and joints fixed to the base (the base link and what fixed joints carry before
        the first moving joint): no joint moves them, so none can be an end effector."""
        names, fixed = [self.base_link], {self.base_link}
        for j in self.joints:  # depth-first: a parent comes before its children
            if j.type == "fixed" and j.parent in fixed:
                fixed.add(j.child)
                names += [j.name, j.child]
        return tuple(names)

    def link_joint(self, link: str) -> str | None:
        """The moving joint that moves ``link`` (the nearest one above it), None on the base's body."""
        parents = {j.child: j for j in self.joints}
        while link in parents:
            joint = parents[link]
            if joint.moving:
                return joint.name
            link = joint.parent
        return None

    def check_end_effector(self, name: str) -> None:
        """Refuse an end effector that is not one of the URDF's links or joints (a frame the model adds, such as
        Pinocchio's ``universe`` or its free-flyer ``root_joint``), that names both a link and a joint, or that
        no joint moves (the base, or a frame fixed to it)."""
        links = {self.base_link} | {j.child for j in self.joints}
        joints = {j.name for j in self.joints}
        if name not in links | joints:
            raise UrdfError(
                f"{self.path}: the end effector '{name}' is not a link or joint of the URDF (links: "
                f"{', '.join(sorted(links))}); name the link that carries the tool (robot.end_effector)"
            )
        if name in links and name in joints:
            raise UrdfError(
                f"{self.path}: the end effector '{name}' names both a link and a joint of the URDF, which are "
                "different frames; rename one of them in the URDF"
            )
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


def _check_visuals(root: ET.Element, path: Path) -> None:
    """Every number of the links' ``<visual>`` elements and the materials (origins, box sizes, cylinder and
    sphere dimensions, colours) finite, as the recorders will read them: refused here, not in a started run."""
    for link in root.findall("link"):
        for k, visual in enumerate(link.findall("visual"), 1):
            where = f"{path}: link '{link.get('name')}' visual {k}"
            origin = visual.find("origin")
            if origin is not None:
                _floats(origin.get("xyz"), 3, f"{where} origin xyz")
                _floats(origin.get("rpy"), 3, f"{where} origin rpy")
            geometry = visual.find("geometry")
            shapes = (("box", ("size",), 3), ("cylinder", ("radius", "length"), 1), ("sphere", ("radius",), 1))
            for shape, attributes, count in shapes:
                element = geometry.find(shape) if geometry is not None else None
                if element is None:
                    continue
                for name in attributes:
                    _floats(element.get(name), count, f"{where} {shape} {name}")
            for color in visual.iter("color"):
                _floats(color.get("rgba"), 4, f"{where} material color rgba")
    for material in root.findall("material"):
        for color in material.iter("color"):
            _floats(color.get("rgba"), 4, f"{path}: material '{material.get('name')}' color rgba")


def _triple(values: np.ndarray) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


@dataclass(frozen=True)
class _Link:
    """A link as read: its element, its mass [kg] (0 without an ``<inertial>``), its CoM offset [m] and
    rpy, its tensor [kg·m²] (in the inertial frame) and the warning of a tensor loaded as it is."""

    element: ET.Element
    mass: float
    com: np.ndarray
    rpy: np.ndarray
    tensor: np.ndarray
    warning: str | None

    @property
    def izz(self) -> float:
        """The moment about the link frame's z axis through the CoM [kg·m²] (what planar motion reads)."""
        if not np.any(self.rpy):
            return float(self.tensor[2, 2])
        from scipy.spatial.transform import Rotation  # only for a tilted inertial frame: specs stay light

        rot = Rotation.from_euler("xyz", self.rpy).as_matrix()
        return float((rot @ self.tensor @ rot.T)[2, 2])


def _read_link(link: ET.Element, where: str) -> _Link:
    """A link's inertia, checked: a mass in :data:`MASS_RANGE` or 0, a positive semi-definite tensor."""
    inertial = link.find("inertial")
    if inertial is None:
        return _Link(link, 0.0, np.zeros(3), np.zeros(3), np.zeros((3, 3)), None)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise UrdfError(f"{where}: <inertial> has no <mass>")
    mass = float(_floats(mass_el.get("value"), 1, f"{where} mass")[0])
    if mass != 0 and not MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
        raise UrdfError(
            f"{where}: mass must be between {MASS_RANGE[0]:g} and {MASS_RANGE[1]:g} kg (got {mass:g} kg; a link "
            'that carries no mass is a frame: <mass value="0"/> or no <inertial>)'
        )
    inertia = inertial.find("inertia")
    if inertia is None:
        raise UrdfError(f"{where}: <inertial> has no <inertia>")
    vals = {}
    for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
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
    return _Link(link, mass, com, rpy, tensor, warning)


def _limits(joint: ET.Element, where: str, unit: str = "rad") -> tuple[float, float]:
    """(lower, upper) of a revolute or prismatic joint's <limit>; such a joint must have one."""
    limit = joint.find("limit")
    if limit is None or limit.get("lower") is None or limit.get("upper") is None:
        kind = "a prismatic" if unit == "m" else "a revolute"
        hint = "" if unit == "m" else ' (use type="continuous" for a joint without limits)'
        raise UrdfError(f"{where}: {kind} joint needs <limit lower=... upper=...> in {unit}{hint}")
    lower = _floats(limit.get("lower"), 1, f"{where} limit lower")[0]
    upper = _floats(limit.get("upper"), 1, f"{where} limit upper")[0]
    if not lower < upper:
        raise UrdfError(f"{where}: limit lower = {lower:g} must be below upper = {upper:g} {unit}")
    return float(lower), float(upper)


def _read_joint(joint: ET.Element, where: str) -> TreeJoint:
    """A joint as read, checked for what both models need: a known type, a tree edge, finite offsets,
    an axis that is not the zero vector, limits."""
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
    origin = joint.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, f"{where} origin xyz")
    if np.max(np.abs(xyz)) > MAX_OFFSET:
        raise UrdfError(
            f"{where}: origin xyz {origin.get('xyz') if origin is not None else ''} is beyond {MAX_OFFSET:g} m"
        )
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, f"{where} origin rpy")
    if jtype in ("floating", "planar"):
        raise UrdfError(
            f"{where}: type '{jtype}' is not allowed; the base is free-floating already (the model adds its own "
            "root joint), and an arm's joints are revolute, continuous, prismatic or fixed"
        )
    if jtype not in (*_MOVING, "fixed"):
        raise UrdfError(f"{where}: type '{jtype}' is not allowed; joints are revolute, continuous, prismatic or fixed")
    if jtype == "fixed":
        return TreeJoint(name, jtype, parent_link, child_link, 0.0, None, (0.0, 0.0, 0.0), _triple(xyz), _triple(rpy))
    axis_el = joint.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0", 3, f"{where} axis")
    norm = np.linalg.norm(axis)
    if norm == 0:
        raise UrdfError(f"{where}: axis is the zero vector")
    axis = axis / norm
    sign = float(np.sign(axis[2])) if abs(abs(axis[2]) - 1.0) <= _TOL else 0.0
    limits = None
    if jtype != "continuous":
        limits = _limits(joint, where, "m" if jtype == "prismatic" else "rad")
    return TreeJoint(name, jtype, parent_link, child_link, sign, limits, _triple(axis), _triple(xyz), _triple(rpy))


def describe_urdf(
    path: str | Path, *, model: str = "planar", locked: Mapping[str, float] | None = None
) -> ArmDescription:
    """Parse and validate ``path`` for ``model`` ("planar", "spatial" or "auto": :func:`is_planar`
    decides), with the ``locked`` joints frozen; return its base link and joint tree, or raise UrdfError."""
    if model not in MODELS:
        raise UrdfError(f"the model must be one of {', '.join(MODELS)} (got {model!r})")
    path = Path(path)
    root = _robot_element(path)
    _check_visuals(root, path)
    if len(root.findall("link")) > MAX_LINKS:
        raise UrdfError(
            f"{path}: {len(root.findall('link'))} links; at most {MAX_LINKS} (the model's batched evaluations grow "
            "with the square of the links): merge fixed links, or drop what the arm does not move"
        )
    links = _links(root, path)
    joints = _joints(root, path)
    base, tree = _tree(path, links, joints)
    if model == "auto":
        model = "planar" if is_planar(tree, links) else "spatial"
    if model == "planar":
        _check_planar(path, tree, links)
    tree = _lock(path, tree, locked or {})
    _check_bodies(path, links, base, tree, planar=model == "planar")
    warnings = [_warning(name, link, model) for name, link in links.items() if link.warning is not None]
    description = ArmDescription(path, root.get("name", path.stem), base, tuple(tree), tuple(warnings), model)
    moving = description.arm_joints
    if len(moving) < 2:
        what = "revolute joint(s); a planar arm" if model == "planar" else "moving joint(s); an arm"
        raise UrdfError(f"{path}: found {len(moving)} {what} needs at least 2")
    return description


def is_planar(joints: list[TreeJoint], links: Mapping[str, _Link]) -> bool:
    """Whether every body moves in the plane z = 0: every moving joint revolute (or continuous) about ±z,
    every joint origin and every CoM in the plane (z = 0) with no roll or pitch."""
    for j in joints:
        if j.moving and (j.type == "prismatic" or j.axis_sign == 0):
            return False
        if abs(j.xyz[2]) > _TOL or abs(j.rpy[0]) > _TOL or abs(j.rpy[1]) > _TOL:
            return False
    return all(abs(link.com[2]) <= _TOL for link in links.values())


def _check_planar(path: Path, joints: list[TreeJoint], links: Mapping[str, _Link]) -> None:
    """What the planar model needs beyond the URDF's own rules: joints about ±z, origins without roll or
    pitch, a positive izz where a link has a mass."""
    for j in joints:
        where = f"{path}: joint '{j.name}'"
        if abs(j.rpy[0]) > _TOL or abs(j.rpy[1]) > _TOL:
            raise UrdfError(
                f"{where}: origin rpy has roll/pitch ({j.rpy[0]:g}, {j.rpy[1]:g}); a planar arm allows only a yaw "
                'rotation (robot.model = "spatial" takes any origin)'
            )
        if j.type == "prismatic":
            raise UrdfError(
                f"{where}: a prismatic joint is not supported by the planar model (the connection and J_G there are "
                'per radian of revolute joints about z); use robot.model = "spatial", fix it at one length '
                '(type="fixed") or model the slide as a revolute pair'
            )
        if j.moving and j.axis_sign == 0:
            given = " ".join(f"{a:g}" for a in j.axis)
            raise UrdfError(
                f"{where}: axis {given} is not along ±z; a planar arm needs revolute joints about z "
                '(robot.model = "spatial" takes any axis)'
            )
    for name, link in links.items():
        if link.mass > 0 and link.izz <= 0:
            raise UrdfError(f"{path}: link '{name}': izz must be > 0 (got {link.izz:g} kg·m²)")


def _warning(name: str, link: _Link, model: str) -> str:
    """The warning of a link whose tensor breaks the triangle inequality (loaded as it is)."""
    where = f"link '{name}': {link.warning}"
    if model == "planar":
        return (
            f"{where}: no rigid body has them, but planar motion reads only izz = {link.izz:g} kg·m², "
            "so the arm is loaded as it is (for a flat body give ixx = iyy = izz/2)"
        )
    return f"{where}: no rigid body has them; the spatial model reads the whole tensor, loaded as it is"


def _lock(path: Path, joints: list[TreeJoint], locked: Mapping[str, float]) -> list[TreeJoint]:
    """The joints with each locked one fixed at its value (inside its limits)."""
    by_name = {j.name: j for j in joints}
    for name, value in locked.items():
        joint = by_name.get(name)
        if joint is None or not joint.moving:
            names = ", ".join(j.name for j in joints if j.moving)
            raise UrdfError(
                f"{path}: robot.locked_joints names '{name}', which is not a moving joint (joints: {names})"
            )
        lo, hi = joint.bounds
        if not (math.isfinite(value) and lo <= value <= hi):
            raise UrdfError(f"{path}: robot.locked_joints.{name} = {value:g} is outside its limits [{lo:g}, {hi:g}]")
    return [replace(j, type="fixed", locked=float(locked[j.name])) if j.name in locked else j for j in joints]


def _robot_element(path: Path) -> ET.Element:
    """The file's ``<robot>`` element: a file of bounded size, without a DTD, of well-formed XML."""
    if not path.is_file():
        raise UrdfError(f"URDF file not found: {path}")
    size = path.stat().st_size
    if size > MAX_URDF_BYTES:
        raise UrdfError(f"{path}: {size} bytes; a URDF of an arm is far smaller (at most {MAX_URDF_BYTES})")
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


def drop_meshes(path: Path) -> None:
    """Write the URDF at ``path`` again without its mesh visuals and collisions (its boxes, cylinders and spheres
    kept): a URDF this project did not write (a replayed file's attachment) may name any file of the machine as a
    mesh, which a viewer would read and embed. Checked as any URDF is read (size, no DTD, well-formed)."""
    root = _robot_element(path)
    for link in root.findall("link"):
        for element in [*link.findall("visual"), *link.findall("collision")]:
            geometry = element.find("geometry")
            if geometry is not None and geometry.find("mesh") is not None:
                link.remove(element)
    path.write_bytes(ET.tostring(root))


def _links(root: ET.Element, path: Path) -> dict[str, _Link]:
    """Every link by name, each read and checked (:func:`_read_link`)."""
    links: dict[str, _Link] = {}
    for link_el in root.findall("link"):
        lname = link_el.get("name")
        if not lname:
            raise UrdfError(f"{path}: a <link> has no name")
        if lname in links:
            raise UrdfError(f"{path}: link '{lname}' is declared twice")
        links[lname] = _read_link(link_el, f"{path}: link '{lname}'")
    if not links:
        raise UrdfError(f"{path}: no <link> elements")
    return links


def _joints(root: ET.Element, path: Path) -> list[TreeJoint]:
    """Every joint (the ``<robot>``'s own, not a transmission's), in file order, each read and checked."""
    joints: list[TreeJoint] = []
    for k, joint_el in enumerate(root.findall("joint"), 1):
        jname = joint_el.get("name")
        if not jname:
            raise UrdfError(f"{path}: joint number {k} (<joint> element {k} in the file) has no name")
        if any(j.name == jname for j in joints):
            raise UrdfError(f"{path}: joint '{jname}' is declared twice")
        joints.append(_read_joint(joint_el, f"{path}: joint '{jname}'"))
    return joints


def _tree(path: Path, links: Mapping[str, _Link], joints: list[TreeJoint]) -> tuple[str, list[TreeJoint]]:
    """The one root link (the base) and the joints depth-first from it, a link's children in file order."""
    children_of: dict[str, list[TreeJoint]] = {}
    parent_of: dict[str, TreeJoint] = {}
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise UrdfError(f"{path}: joint '{j.name}' refers to unknown link '{end}'")
        if j.child in parent_of:
            raise UrdfError(
                f"{path}: link '{j.child}' has more than one parent joint ('{parent_of[j.child].name}' and "
                f"'{j.name}'): a closed kinematic loop, which a URDF tree cannot hold and the model does not take"
            )
        parent_of[j.child] = j
        children_of.setdefault(j.parent, []).append(j)
    roots = [name for name in links if name not in parent_of]
    if not roots:
        raise UrdfError(f"{path}: every link has a parent joint: the joints close a kinematic loop, with no root")
    if len(roots) != 1:
        raise UrdfError(f"{path}: expected one root link (the base), found {roots}")
    base = roots[0]
    tree: list[TreeJoint] = []
    below = list(reversed(children_of.get(base, [])))
    while below:
        joint = below.pop()
        tree.append(joint)
        below += reversed(children_of.get(joint.child, []))
    if len(tree) != len(joints):
        raise UrdfError(
            f"{path}: some joints are not connected to the base '{base}' (a closed kinematic loop among them)"
        )
    return base, tree


def _check_bodies(path: Path, links: Mapping[str, _Link], base: str, tree: list[TreeJoint], *, planar: bool) -> None:
    """The base's body (the root and what fixed joints carry with it) has a mass; for the planar model,
    so does every body a joint moves (its link and what fixed joints carry with it)."""
    body_of: dict[str, str | None] = {base: None}  # link → the moving joint that moves it (None: the base's)
    bodies: dict[str | None, list[str]] = {None: [base]}  # moving joint → the links of its rigid body
    for j in tree:
        if j.moving:
            body_of[j.child] = j.name
            bodies[j.name] = [j.child]
        else:
            mover = body_of[j.child] = body_of[j.parent]
            bodies[mover].append(j.child)
    if all(links[name].mass == 0 for name in bodies[None]):
        names = ", ".join(f"'{name}'" for name in bodies[None])
        raise UrdfError(
            f"{path}: the base link '{base}' has no mass (neither it nor a link fixed to it ({names}) has an "
            "<inertial> with a mass); the base needs a mass"
        )
    if not planar:
        return
    for mover, body in bodies.items():
        if mover is not None and all(links[name].mass == 0 for name in body):
            names = ", ".join(f"'{name}'" for name in body)
            raise UrdfError(
                f"{path}: link {names} moves with joint '{mover}' but has no mass (no <inertial>, or mass 0): a "
                "moving body of a planar arm needs one; give it an <inertial>"
            )
