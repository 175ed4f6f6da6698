"""Spatial trees for tests: a random spatial-arm URDF writer, and an independent model of any URDF tree
(its own XML reading and kinematics, complex joint values; no Pinocchio, no pipeline).

The model:

- positions by the tree walk: a link's frame is its parent's, then the joint's origin (xyz, and rpy as
  R = R_z(yaw) R_y(pitch) R_x(roll), URDF's convention), then the joint's motion (Rodrigues' formula about
  the axis, or a slide along it); a locked joint is its origin and motion at its value;
- a link's CoM velocity and angular velocity per joint rate by complex step (:data:`STEP`) of the walked
  CoM and rotation: ṙ = Im r(θ + ih e_k)/h, [ω]× = Ṙ Rᵀ;
- zero momentum by the textbook sums about the system CoM c, the base at the origin with the identity
  attitude: a base twist (v, ω) and joint rates θ̇ give P = M v + M ω × c + Σ_b m_b ṙ_b θ̇ and
  L = I_lock ω + Σ_b [m_b (r_b − c) × ṙ_b + I_b ω_b] θ̇ with I_lock = Σ_b I_b + m_b(|d_b|² 1 − d_b d_bᵀ); so
  𝒜 = −I_lock⁻¹ L_θ, and the tool's velocity −(x_e − c) × 𝒜 − P_θ/M + ∂x_e/∂θ.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STEP = 1e-30  #: complex step


def _floats(text: str | None, count: int) -> np.ndarray:
    return np.zeros(count) if text is None else np.array([float(x) for x in text.split()])


def rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def rodrigues(axis: np.ndarray, angle: complex) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rotation: np.ndarray
    axis: np.ndarray


@dataclass
class Link:
    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  #: about the CoM, in the link frame


class TreeModel:
    """An independent model of a URDF tree (module doc)."""

    def __init__(self, path: Path, locked: dict[str, float] | None = None):
        root = ET.fromstring(Path(path).read_text())
        self.links: dict[str, Link] = {}
        for el in root.findall("link"):
            link = Link(el.get("name"))
            inertial = el.find("inertial")
            if inertial is not None:
                origin = inertial.find("origin")
                link.mass = float(inertial.find("mass").get("value"))
                link.com = _floats(origin.get("xyz") if origin is not None else None, 3)
                rot = rpy_matrix(_floats(origin.get("rpy") if origin is not None else None, 3))
                i = inertial.find("inertia")
                v = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                tensor = np.array(
                    [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
                )
                link.inertia = rot @ tensor @ rot.T
            self.links[link.name] = link
        self.joints: list[Joint] = []
        for el in root.findall("joint"):
            origin, axis = el.find("origin"), el.find("axis")
            a = _floats(axis.get("xyz") if axis is not None else "1 0 0", 3)
            self.joints.append(
                Joint(
                    el.get("name"),
                    el.get("type"),
                    el.find("parent").get("link"),
                    el.find("child").get("link"),
                    _floats(origin.get("xyz") if origin is not None else None, 3),
                    rpy_matrix(_floats(origin.get("rpy") if origin is not None else None, 3)),
                    a / np.linalg.norm(a),
                )
            )
        self.locked = dict(locked or {})
        children = {j.child for j in self.joints}
        self.root = next(name for name in self.links if name not in children)
        self.moving = [j.name for j in self._depth_first() if j.type != "fixed" and j.name not in self.locked]

    def _depth_first(self) -> list[Joint]:
        out, stack = [], [j for j in reversed(self.joints) if j.parent == self.root]
        while stack:
            j = stack.pop()
            out.append(j)
            stack += [c for c in reversed(self.joints) if c.parent == j.child]
        return out

    def walk(self, values: dict[str, complex]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every link's frame (R, p), the root at the origin."""
        frames = {self.root: (np.eye(3, dtype=complex), np.zeros(3, complex))}
        for j in self._depth_first():
            rot, pos = frames[j.parent]
            placed, at = rot @ j.rotation, pos + rot @ j.xyz
            value = values.get(j.name, self.locked.get(j.name, 0.0))
            if j.type in ("revolute", "continuous"):
                frames[j.child] = (placed @ rodrigues(j.axis, value), at)
            elif j.type == "prismatic":
                frames[j.child] = (placed, at + placed @ j.axis * value)
            else:
                frames[j.child] = (placed, at)
        return frames

    def _state(self, theta, bumped: int | None = None):
        values = {
            name: complex(v) + (1j * STEP if k == bumped else 0) for k, (name, v) in enumerate(zip(self.moving, theta))
        }
        frames = self.walk(values)
        coms = {name: frames[name][1] + frames[name][0] @ link.com for name, link in self.links.items()}
        return frames, coms

    def momentum_rows(self, theta):
        """(𝒜 (3, n), P_θ (3, n), the CoM (3,), I_lock (3, 3), frames, and each column's link rates)."""
        frames, coms = self._state(theta)
        masses = {n: link.mass for n, link in self.links.items()}
        total = sum(masses.values())
        c = sum(masses[n] * coms[n] for n in self.links).real / total
        locked = np.zeros((3, 3))
        for n, link in self.links.items():
            rot = frames[n][0].real
            d = coms[n].real - c
            locked += rot @ link.inertia @ rot.T + link.mass * (d @ d * np.eye(3) - np.outer(d, d))
        rows_l, rows_p, rates = [], [], []
        for k in range(len(self.moving)):
            frames_k, coms_k = self._state(theta, k)
            l_k, p_k = np.zeros(3), np.zeros(3)
            rate = {}
            for n, link in self.links.items():
                v = coms_k[n].imag / STEP
                rot = frames[n][0].real
                spin = (frames_k[n][0].imag / STEP) @ rot.T
                w = np.array([spin[2, 1], spin[0, 2], spin[1, 0]])
                rate[n] = (frames_k[n][1].imag / STEP, frames_k[n][0].imag / STEP)
                p_k += link.mass * v
                l_k += link.mass * np.cross(coms[n].real - c, v) + rot @ link.inertia @ rot.T @ w
            rows_l.append(l_k)
            rows_p.append(p_k)
            rates.append(rate)
        l_theta, p_theta = np.array(rows_l).T, np.array(rows_p).T
        return -np.linalg.solve(locked, l_theta), p_theta, c, locked, frames, rates

    def connection(self, theta) -> np.ndarray:
        """𝒜(θ) (3, n) by the textbook sums."""
        return self.momentum_rows(theta)[0]

    def jacobian(self, theta, frame: str, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
        """J_G (6, n) of the point ``offset`` in link ``frame``: velocity, then angular velocity (base coordinates)."""
        a, p_theta, c, _, frames, rates = self.momentum_rows(theta)
        rot, pos = (m.real for m in frames[frame])
        x = pos + rot @ np.asarray(offset)
        total = sum(link.mass for link in self.links.values())
        count = len(self.moving)
        moved = np.array([rates[k][frame][0] + rates[k][frame][1] @ np.asarray(offset) for k in range(count)]).T
        spin = [rates[k][frame][1] @ rot.T for k in range(len(self.moving))]
        turned = np.array([[s[2, 1], s[0, 2], s[1, 0]] for s in spin]).T
        lin = -np.cross(x - c, a.T).T - p_theta / total + moved
        return np.vstack([lin, a + turned])


def _tensor(rng, scale: float) -> np.ndarray:
    """A random inertia tensor [kg·m²]: principal moments that keep the triangle inequality, turned."""
    a, b = rng.uniform(0.3, 1.0, 2) * scale
    c = rng.uniform(abs(a - b) + 0.05 * scale, a + b)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q @ np.diag([a, b, c]) @ q.T


def write_random_tree(path: Path, seed: int, joints: int = 5) -> dict:
    """A random spatial tree URDF: joints about any axes (revolute, continuous, prismatic), rpy origins,
    off-axis CoMs, full tensors, a massive link and a massless frame on fixed joints, a tool frame on the
    last body. Returns what it wrote (the tool's link name and the moving joints in file order)."""
    rng = np.random.default_rng(seed)
    links = ["base"]
    lines = ['<?xml version="1.0"?>', f'<robot name="random_{seed}">']

    def link(name: str, mass: float, scale: float) -> str:
        t = _tensor(rng, scale)
        com = " ".join(repr(float(x)) for x in rng.uniform(-0.2, 0.2, 3))
        rpy = " ".join(repr(float(x)) for x in rng.uniform(-1, 1, 3))
        return (
            f'<link name="{name}"><inertial><origin xyz="{com}" rpy="{rpy}"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{t[0, 0]:.17g}" ixy="{t[0, 1]:.17g}" ixz="{t[0, 2]:.17g}" iyy="{t[1, 1]:.17g}" '
            f'iyz="{t[1, 2]:.17g}" izz="{t[2, 2]:.17g}"/></inertial></link>'
        )

    lines.append(link("base", 50.0, 8.0))
    moving = []
    for k in range(1, joints + 1):
        parent = links[int(rng.integers(0, len(links)))] if k > 1 else "base"
        name = f"link{k}"
        kind = ["revolute", "continuous", "prismatic"][int(rng.integers(0, 3))] if k > 1 else "revolute"
        axis = rng.normal(size=3)
        xyz = " ".join(repr(float(x)) for x in rng.uniform(-0.6, 0.6, 3))
        rpy = " ".join(repr(float(x)) for x in rng.uniform(-np.pi, np.pi, 3))
        limit = {
            "revolute": '<limit lower="-3" upper="3" effort="1" velocity="1"/>',
            "prismatic": '<limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>',
            "continuous": "",
        }[kind]
        lines.append(link(name, float(rng.uniform(1, 15)), float(rng.uniform(0.05, 1.0))))
        lines.append(
            f'<joint name="joint{k}" type="{kind}"><parent link="{parent}"/><child link="{name}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{" ".join(repr(float(a)) for a in axis)}"/>{limit}</joint>'
        )
        links.append(name)
        moving.append(f"joint{k}")
    # a massive link and a massless frame on fixed joints, and the tool
    lines.append(link("payload", 3.0, 0.2))
    lines.append(
        f'<joint name="payload_mount" type="fixed"><parent link="{links[2]}"/><child link="payload"/>'
        '<origin xyz="0.1 -0.2 0.3" rpy="0.4 -0.3 0.2"/></joint>'
    )
    zero = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    lines.append(f'<link name="frame"><inertial><mass value="0"/>{zero}</inertial></link>')
    lines.append(f'<joint name="frame_mount" type="fixed"><parent link="{links[1]}"/><child link="frame"/></joint>')
    lines.append('<link name="tool"/>')
    lines.append(
        f'<joint name="tool_mount" type="fixed"><parent link="{links[-1]}"/><child link="tool"/>'
        '<origin xyz="0.2 0.1 -0.1" rpy="0.3 0.2 0.1"/></joint>'
    )
    lines.append("</robot>")
    Path(path).write_text("\n".join(lines) + "\n")
    return {"tool": "tool", "joints": moving}


def ode_net_rotation(connection, loop, tol: float = 1e-13) -> np.ndarray:
    """R_net's rotation vector [rad] of a loop by scipy's DOP853 on the attitude's unit quaternion
    (q′ = ½ q ⊗ (0, ξ), ξ = 𝒜(θ(s)) θ′(s)), for any ``connection`` θ (n,) ↦ 𝒜 (3, n)."""
    from scipy.integrate import solve_ivp
    from scipy.spatial.transform import Rotation

    def rhs(s, q):
        xi = connection(loop.points(s)) @ loop.tangent(s)
        w, x, y, z = q
        return 0.5 * np.array(
            [
                -x * xi[0] - y * xi[1] - z * xi[2],
                w * xi[0] + y * xi[2] - z * xi[1],
                w * xi[1] + z * xi[0] - x * xi[2],
                w * xi[2] + x * xi[1] - y * xi[0],
            ]
        )

    sol = solve_ivp(rhs, (0.0, 1.0), [1.0, 0.0, 0.0, 0.0], method="DOP853", rtol=tol, atol=tol)
    w, x, y, z = sol.y[:, -1] / np.linalg.norm(sol.y[:, -1])
    return Rotation.from_quat([x, y, z, w]).as_rotvec()
