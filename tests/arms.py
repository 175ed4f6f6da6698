"""Planar test arms: a URDF writer and an independent closed-form model (no Pinocchio).

The closed form works with barycentric vectors: with ρ_i = r_i − c the CoM of body i seen from
the system CoM (base frame, base at the origin), zero angular momentum about the CoM reads

    θ̇0 [Σ I_i + m_i |ρ_i|²] + Σ_j θ̇_j [Σ_{i≥j} I_i + Σ_i m_i ρ_i × ∂_j ρ_i] = 0,

so g_j = −(Σ_{i≥j} I_i + Σ_i m_i ρ_i × ∂_j ρ_i) / (Σ_i I_i + m_i |ρ_i|²). The end effector is
x_E = c + R(θ0) ρ_E, so J_G = R(θ0) [ẑ × ρ_E gᵀ + ∂ρ_E/∂θ]. Everything is analytic in θ,
so complex-step differentiation gives F to machine precision.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from hypothesis import strategies as st


@dataclass
class ArmParameters:
    masses: list  # base, link 1, ..., link n  [kg]
    izz: list  # about each CoM [kg m^2]
    coms: list  # CoM of each body in its own frame (x, y) [m]
    joints: list  # joint i origin in the frame of body i-1 (x, y) [m]
    tip: tuple  # end effector in the last link's frame
    name: str = "test_arm"
    extra_joint_xml: str = ""
    joint_types: list = field(default_factory=list)

    @property
    def n(self):
        return len(self.joints)


def write_urdf(arm: ArmParameters, path, *, joint_axis="0 0 1", joint_rpy="0 0 0", break_mass=None, break_izz=None):
    links, joints = [], []
    names = ["base"] + [f"link{i}" for i in range(1, arm.n + 1)]
    for k, name in enumerate(names):
        m = arm.masses[k] if break_mass is None or k != break_mass[0] else break_mass[1]
        izz = arm.izz[k] if break_izz is None or k != break_izz[0] else break_izz[1]
        cx, cy = arm.coms[k]
        links.append(
            f'<link name="{name}"><inertial><origin xyz="{cx} {cy} 0" rpy="0 0 0"/><mass value="{m}"/>'
            f'<inertia ixx="{izz / 2}" ixy="0" ixz="0" iyy="{izz / 2}" iyz="0" izz="{izz}"/></inertial>'
            f'<visual><geometry><box size="0.2 0.05 0.05"/></geometry></visual></link>'
        )
    for i in range(1, arm.n + 1):
        x, y = arm.joints[i - 1]
        jtype = arm.joint_types[i - 1] if arm.joint_types else "revolute"
        joints.append(
            f'<joint name="joint{i}" type="{jtype}"><parent link="{names[i - 1]}"/><child link="{names[i]}"/>'
            f'<origin xyz="{x} {y} 0" rpy="{joint_rpy if i == 1 else "0 0 0"}"/>'
            f'<axis xyz="{joint_axis if i == 1 else "0 0 1"}"/>'
            f'<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>'
        )
    tx, ty = arm.tip
    joints.append(
        f'<joint name="end_effector_joint" type="fixed"><parent link="{names[-1]}"/>'
        f'<child link="end_effector"/><origin xyz="{tx} {ty} 0" rpy="0 0 0"/></joint>'
    )
    text = (
        f'<?xml version="1.0"?>\n<robot name="{arm.name}">\n'
        + "\n".join(links)
        + '\n<link name="end_effector"/>\n'
        + "\n".join(joints)
        + arm.extra_joint_xml
        + "\n</robot>\n"
    )
    path.write_text(text)
    return path


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def _zcross(v):
    return np.array([-v[1], v[0]])


def closed_form(arm: ArmParameters, theta):
    """(g, J_G at θ0 = 0) of the arm at joint angles θ (real or complex)."""
    theta = np.asarray(theta)
    n = arm.n
    dtype = theta.dtype
    # body frames: origin and angle of each body, joint positions
    origins = [np.zeros(2, dtype)]
    angles = [0.0 * theta[0]]
    for i in range(1, n + 1):
        origins.append(origins[i - 1] + _rot(angles[i - 1]) @ np.array(arm.joints[i - 1]))
        angles.append(angles[i - 1] + theta[i - 1])
    r = [origins[k] + _rot(angles[k]) @ np.array(arm.coms[k]) for k in range(n + 1)]
    tip = origins[n] + _rot(angles[n]) @ np.array(arm.tip)
    m = np.array(arm.masses, float)
    total = m.sum()
    c = sum(m[k] * r[k] for k in range(n + 1)) / total

    def d_point(p, body, j):  # ∂p/∂θ_j for a point rigidly attached to `body`
        return _zcross(p - origins[j]) if body >= j else np.zeros(2, dtype)

    d_r = [[d_point(r[k], k, j) for j in range(1, n + 1)] for k in range(n + 1)]
    d_c = [sum(m[k] * d_r[k][j] for k in range(n + 1)) / total for j in range(n)]
    rho = [r[k] - c for k in range(n + 1)]
    denominator = sum(arm.izz[k] + m[k] * (rho[k] @ rho[k]) for k in range(n + 1))
    g = []
    for j in range(n):
        num = sum(arm.izz[k] for k in range(j + 1, n + 1))
        num = num + sum(m[k] * _cross(rho[k], d_r[k][j] - d_c[j]) for k in range(n + 1))
        g.append(-num / denominator)
    g = np.array(g)
    rho_e = tip - c
    d_rho_e = np.stack([d_point(tip, n, j + 1) - d_c[j] for j in range(n)], axis=1)
    j_g = np.outer(_zcross(rho_e), g) + d_rho_e
    return g, j_g


def closed_form_locked_inertia(arm: ArmParameters, theta) -> float:
    """Σ_i I_i + m_i |ρ_i|² [kg·m²]: the system's inertia about its CoM with the joints locked (the denominator
    of g in the closed form)."""
    theta = np.asarray(theta, float)
    origins, angles = [np.zeros(2)], [0.0]
    for i in range(1, arm.n + 1):
        origins.append(origins[i - 1] + _rot(angles[i - 1]) @ np.array(arm.joints[i - 1]))
        angles.append(angles[i - 1] + theta[i - 1])
    r = [origins[k] + _rot(angles[k]) @ np.array(arm.coms[k]) for k in range(arm.n + 1)]
    m = np.array(arm.masses, float)
    c = sum(m[k] * r[k] for k in range(arm.n + 1)) / m.sum()
    return float(sum(arm.izz[k] + m[k] * (r[k] - c) @ (r[k] - c) for k in range(arm.n + 1)))


def closed_form_curvature(arm: ArmParameters, theta, h=1e-20):
    """F_ij = ∂g_j/∂θ_i − ∂g_i/∂θ_j by complex-step differentiation of the closed-form g."""
    n = arm.n
    dg = np.empty((n, n))  # dg[i, j] = ∂g_j/∂θ_i
    for i in range(n):
        step = np.zeros(n, complex)
        step[i] = 1j * h
        dg[i] = closed_form(arm, np.asarray(theta, complex) + step)[0].imag / h
    return dg - dg.T


def closed_form_zeta(params: ArmParameters, loop, nodes: int = 128) -> float:
    """ζ of a loop by the trapezoid rule on the closed-form g (the line integral of Eq. 9)."""
    t = np.arange(nodes) / nodes
    return float(np.mean([closed_form(params, th)[0] @ tan for th, tan in zip(loop.points(t), loop.tangent(t))]))


def plant_params(path, like: ArmParameters | None = None) -> ArmParameters:
    """Read a plant URDF written by the test arms' writer (perturbed masses, izz, CoMs) back into closed-form
    parameters; its joints and tip are those of ``like`` (default: the paper's arm)."""
    import xml.etree.ElementTree as ET

    like = like or PAPER
    root = ET.parse(path).getroot()
    masses, izz, coms = [], [], []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        masses.append(float(inertial.find("mass").get("value")))
        izz.append(float(inertial.find("inertia").get("izz")))
        x, y, _ = (float(v) for v in inertial.find("origin").get("xyz").split())
        coms.append((x, y))
    return ArmParameters(masses=masses, izz=izz, coms=coms, joints=like.joints, tip=like.tip, name="plant")


PAPER = ArmParameters(
    masses=[173.43281, 20.0, 10.0],
    izz=[47.026535, 1.6666666667, 0.8333333333],
    coms=[(0.0, 0.0), (0.5, 0.0), (0.5, 0.0)],
    joints=[(0.6377515, 0.0), (1.0, 0.0)],
    tip=(1.0, 0.0),
    name="paper_2link",
)
OFFSET = ArmParameters(
    masses=[120.0, 15.0, 25.0],
    izz=[30.0, 1.2, 2.5],
    coms=[(0.05, -0.08), (0.55, 0.07), (0.35, -0.06)],
    joints=[(0.6, 0.2), (1.1, 0.1)],
    tip=(0.9, 0.05),
    name="offset_2link",
)
THREE = ArmParameters(
    masses=[150.0, 12.0, 8.0, 4.0],
    izz=[40.0, 1.0, 0.6, 0.2],
    coms=[(0.0, 0.0), (0.4, 0.0), (0.35, 0.0), (0.25, 0.0)],
    joints=[(0.6, 0.0), (0.8, 0.0), (0.7, 0.0)],
    tip=(0.5, 0.0),
    name="three_link",
)


def planar_arms(max_links: int = 3):
    """Random planar arms: 2 to ``max_links`` links, CoMs and joints off the link axes, any mass ratio."""
    pos = st.floats(0.05, 1.5)
    off = st.floats(-0.3, 0.3)
    link = st.tuples(st.floats(0.5, 40.0), st.floats(0.02, 5.0), st.tuples(pos, off), st.tuples(pos, off))
    return st.builds(
        lambda base_m, base_i, links, tip: ArmParameters(
            masses=[base_m] + [k[0] for k in links],
            izz=[base_i] + [k[1] for k in links],
            coms=[(0.0, 0.0)] + [k[2] for k in links],
            joints=[k[3] for k in links],
            tip=tip,
            name="random",
        ),
        st.floats(20.0, 400.0),
        st.floats(1.0, 100.0),
        st.lists(link, min_size=2, max_size=max_links),
        st.tuples(pos, off),
    )
