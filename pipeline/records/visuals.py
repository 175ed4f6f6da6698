"""The URDF's visual geometry, per body of the arm, for recorders that draw the arm themselves (MCAP).

Each ``<visual>`` of a link becomes a :class:`Visual` in the frame of the *body* that carries it: the
link itself when it is one of the arm's bodies (the base and each revolute joint's child), else the
body it is fixed to, through the chain of fixed joints between them (the end effector's link, a
camera mount). Boxes, cylinders and spheres are kept; meshes are not (a recorder falls back to its
own shape for a body without a visual it can draw). Colours come from the visual's material, inline
or named at the robot's top level.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SHAPES = ("box", "cylinder", "sphere")


@dataclass(frozen=True)
class Visual:
    """One primitive, posed in its body's frame."""

    shape: str  #: "box", "cylinder" (axis along its z) or "sphere"
    size: tuple[float, float, float]  #: extents along its x, y, z, m (a cylinder: 2r, 2r, length)
    position: tuple[float, float, float]  #: m, in the body frame
    quaternion: tuple[float, float, float, float]  #: x, y, z, w: the primitive's axes in the body frame
    rgba: tuple[float, float, float, float] | None  #: None: the URDF gives no colour


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(x) for x in (text or default).split()])


def _rotation(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(element: ET.Element | None) -> np.ndarray:
    """The 4×4 transform of an ``<origin>`` (identity when absent)."""
    out = np.eye(4)
    if element is not None:
        out[:3, :3] = _rotation(_floats(element.get("rpy"), "0 0 0"))
        out[:3, 3] = _floats(element.get("xyz"), "0 0 0")
    return out


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """x, y, z, w of a rotation matrix (Shepperd's method, the largest of the four first)."""
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2
    x = float(np.copysign(x, r[2, 1] - r[1, 2]))
    y = float(np.copysign(y, r[0, 2] - r[2, 0]))
    z = float(np.copysign(z, r[1, 0] - r[0, 1]))
    return x, y, z, float(w)


def _size(geometry: ET.Element) -> tuple[str, tuple[float, float, float]] | None:
    for shape in SHAPES:
        g = geometry.find(shape)
        if g is None:
            continue
        if shape == "box":
            x, y, z = _floats(g.get("size"), "0 0 0")
            return shape, (float(x), float(y), float(z))
        r = float(g.get("radius", "0"))
        if shape == "cylinder":
            return shape, (2 * r, 2 * r, float(g.get("length", "0")))
        return shape, (2 * r, 2 * r, 2 * r)
    return None


def urdf_visuals(path: str | Path, body_names: Sequence[str]) -> dict[str, list[Visual]]:
    """Every drawable visual of the URDF at ``path``, by the name of the body that carries it."""
    root = ET.parse(path).getroot()
    colors = {
        m.get("name"): tuple(_floats(c.get("rgba"), "0 0 0 1"))
        for m in root.findall("material")
        if (c := m.find("color")) is not None
    }
    parent_of: dict[str, tuple[str, str, np.ndarray]] = {}
    for joint in root.findall("joint"):
        child, parent = joint.find("child"), joint.find("parent")
        if child is not None and parent is not None:
            parent_of[child.get("link", "")] = (
                parent.get("link", ""),
                joint.get("type", ""),
                _origin(joint.find("origin")),
            )

    def carrier(link: str) -> tuple[str, np.ndarray] | None:
        """The body that carries ``link`` and the link's pose in that body's frame."""
        pose = np.eye(4)
        while link not in body_names:
            if link not in parent_of or parent_of[link][1] != "fixed":
                return None
            parent, _, origin = parent_of[link]
            pose, link = origin @ pose, parent
        return link, pose

    out: dict[str, list[Visual]] = {name: [] for name in body_names}
    for link in root.findall("link"):
        found = carrier(link.get("name", ""))
        if found is None:
            continue
        body, pose = found
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            shaped = _size(geometry) if geometry is not None else None
            if shaped is None:
                continue
            at = pose @ _origin(visual.find("origin"))
            material = visual.find("material")
            rgba = None
            if material is not None:
                inline = material.find("color")
                rgba = (
                    tuple(_floats(inline.get("rgba"), "0 0 0 1"))
                    if inline is not None
                    else colors.get(material.get("name"))
                )
            out[body].append(
                Visual(
                    shaped[0],
                    shaped[1],
                    (float(at[0, 3]), float(at[1, 3]), float(at[2, 3])),
                    _quaternion(at[:3, :3]),
                    None if rgba is None else tuple(float(c) for c in rgba),  # type: ignore[arg-type]
                )
            )
    return out


__all__ = ["Visual", "urdf_visuals"]


def child_offsets(frames: np.ndarray, parents: Sequence[int], carriers: Sequence[int]) -> list[list[np.ndarray]]:
    """Per body, the positions [m] in its own frame of the frames it carries: its child bodies', then its end
    effectors' (``frames`` (B + k, 7) of one sample, each in its parent's frame)."""
    bodies = len(parents)
    out: list[list[np.ndarray]] = [[] for _ in range(bodies)]
    for c, parent in enumerate(parents):
        if parent >= 0:
            out[parent].append(frames[c, :3])
    for e, body in enumerate(carriers):
        out[body].append(frames[bodies + e, :3])
    return out
