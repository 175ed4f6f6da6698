"""Planar trees for tests: a URDF writer and an independent model of the tree (no Pinocchio, no pipeline).

A tree is a list of bodies, each hanging by a revolute joint from an earlier one (index 0: the base),
written to the file in a shuffled order; the joints' order the pipeline must use is depth-first from
the base, a link's children in file order, and :func:`depth_first` computes it here on its own.

The model works on real 2-vectors and takes complex joint angles, so that complex-step
differentiation gives derivatives to rounding:

- positions by the tree walk (each body frame from its parent's, its joint origin yawed by the
  parent's angle);
- zero angular momentum about the system CoM c, with ρ_b = p_b − c:
  θ̇0 [Σ I_b + m_b |ρ_b|²] + Σ_j θ̇_j [Σ_b I_b s_jb + m_b ρ_b × ∂_j ρ_b] = 0,
  where s_jb = 1 when joint j is an ancestor of body b (found by walking up the parents) and
  ∂_j p = s_j ẑ × (p − o_j) for a point carried below joint j;
- J_G(0, θ) = ẑ × (e − c) gᵀ + ∂(e − c)/∂θ, the last term by complex step of the walked positions;
- F_ij = ∂g_j/∂θ_i − ∂g_i/∂θ_j by complex step of g.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STEP = 1e-30  #: complex step


@dataclass
class TreeBody:
    parent: int  #: index of the body it hangs from (0: the base)
    origin: tuple[float, float, float]  #: joint origin x, y [m], yaw [rad] in the parent's frame
    mass: float
    izz: float
    com: tuple[float, float]  #: in its own frame, m
    sign: float = 1.0  #: joint axis ±z
    continuous: bool = False


@dataclass
class PlanarTreeArm:
    base_mass: float
    base_izz: float
    base_com: tuple[float, float]
    bodies: list[TreeBody]  #: bodies 1..B; bodies[k] is body k + 1
    tools: list[tuple[int, tuple[float, float]]]  #: end effectors: (body, offset in its frame)
    file_order: list[int] = field(default_factory=list)  #: body indices (1-based) in the order they are written

    @property
    def n(self) -> int:
        return len(self.bodies)

    def parent(self, b: int) -> int:
        return self.bodies[b - 1].parent


def depth_first(arm: PlanarTreeArm) -> list[int]:
    """Bodies (1-based) in depth-first order from the base, each body's children in file order."""
    order = arm.file_order or list(range(1, arm.n + 1))
    out: list[int] = []

    def visit(b: int) -> None:
        for child in order:
            if arm.parent(child) == b:
                out.append(child)
                visit(child)

    visit(0)
    return out


def write_tree_urdf(arm: PlanarTreeArm, path, placeholder_inertia: bool = False):
    """The URDF of ``arm``: link ``body<k>``, joint ``joint<k>``, tools ``tool<e>`` on fixed joints."""
    order = arm.file_order or list(range(1, arm.n + 1))

    def inertia(izz: float) -> str:
        flat = f'ixx="{izz / 2!r}" iyy="{izz / 2!r}"' if not placeholder_inertia else 'ixx="0" iyy="0"'
        return f'<inertia {flat} ixy="0" ixz="0" iyz="0" izz="{izz!r}"/>'

    links = [
        f'<link name="body0"><inertial><origin xyz="{arm.base_com[0]!r} {arm.base_com[1]!r} 0"/>'
        f'<mass value="{arm.base_mass!r}"/>{inertia(arm.base_izz)}</inertial></link>'
    ]
    joints = []
    for k in order:
        b = arm.bodies[k - 1]
        links.append(
            f'<link name="body{k}"><inertial><origin xyz="{b.com[0]!r} {b.com[1]!r} 0"/>'
            f'<mass value="{b.mass!r}"/>{inertia(b.izz)}</inertial></link>'
        )
        kind = "continuous" if b.continuous else "revolute"
        limit = "" if b.continuous else '<limit lower="-20" upper="20" effort="1" velocity="1"/>'
        joints.append(
            f'<joint name="joint{k}" type="{kind}"><parent link="body{b.parent}"/><child link="body{k}"/>'
            f'<origin xyz="{b.origin[0]!r} {b.origin[1]!r} 0" rpy="0 0 {b.origin[2]!r}"/>'
            f'<axis xyz="0 0 {int(b.sign)}"/>{limit}</joint>'
        )
    for e, (body, (x, y)) in enumerate(arm.tools, 1):
        links.append(f'<link name="tool{e}"/>')
        joints.append(
            f'<joint name="tool{e}_joint" type="fixed"><parent link="body{body}"/><child link="tool{e}"/>'
            f'<origin xyz="{x!r} {y!r} 0"/></joint>'
        )
    path.write_text('<?xml version="1.0"?>\n<robot name="tree">\n' + "\n".join(links + joints) + "\n</robot>\n")
    return path


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _zcross(v):
    return np.array([-v[1], v[0]])


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def _walk(arm: PlanarTreeArm, angles: dict[int, complex]):
    """Frame origins and yaws of every body (base at the origin), joint angles by body index."""
    origin = {0: np.zeros(2, complex)}
    yaw = {0: 0j}
    for b in range(1, arm.n + 1):  # parents come first in the generator's numbering
        body = arm.bodies[b - 1]
        p = body.parent
        origin[b] = origin[p] + _rot(yaw[p]) @ np.array(body.origin[:2], complex)
        yaw[b] = yaw[p] + body.origin[2] + body.sign * angles[b]
    return origin, yaw


def _points(arm: PlanarTreeArm, angles: dict[int, complex]):
    """CoMs (body 0..B), the system CoM, the tools, and the joint origins."""
    origin, yaw = _walk(arm, angles)
    coms = [np.array(arm.base_com, complex)]
    coms += [origin[b] + _rot(yaw[b]) @ np.array(arm.bodies[b - 1].com, complex) for b in range(1, arm.n + 1)]
    masses = np.array([arm.base_mass] + [b.mass for b in arm.bodies])
    c = sum(m * p for m, p in zip(masses, coms)) / masses.sum()
    tools = [origin[body] + _rot(yaw[body]) @ np.array(off, complex) for body, off in arm.tools]
    return coms, c, tools, origin, masses


def _below(arm: PlanarTreeArm, joint: int, body: int) -> bool:
    """Whether ``joint`` (the joint of body ``joint``) moves ``body``: walk up from body."""
    while body != 0:
        if body == joint:
            return True
        body = arm.parent(body)
    return False


def tree_model(arm: PlanarTreeArm, theta):
    """(g (n,), J_G(0, θ) (2k, n)) with θ in the pipeline's column order (depth-first)."""
    columns = depth_first(arm)
    theta = np.asarray(theta)
    angles = {b: theta[k] for k, b in enumerate(columns)}
    g = _connection(arm, angles, columns)

    def relative(angles: dict[int, complex]) -> np.ndarray:
        _, c, tools, _, _ = _points(arm, angles)
        return np.concatenate([t - c for t in tools])

    rel = relative({b: complex(a) for b, a in angles.items()})
    d_rel = np.empty((2 * len(arm.tools), arm.n))
    for k, b in enumerate(columns):
        bumped = {j: complex(a) + (1j * STEP if j == b else 0) for j, a in angles.items()}
        d_rel[:, k] = relative(bumped).imag / STEP
    spin = np.concatenate([_zcross(rel[2 * e : 2 * e + 2]) for e in range(len(arm.tools))]).real
    return np.real(g), np.outer(spin, np.real(g)) + d_rel


def _connection(arm: PlanarTreeArm, angles: dict[int, complex], columns: list[int]) -> np.ndarray:
    coms, c, _, origin, masses = _points(arm, angles)
    izz = [arm.base_izz] + [b.izz for b in arm.bodies]
    rho = [p - c for p in coms]
    d_p = {
        (j, b): (arm.bodies[j - 1].sign * _zcross(coms[b] - origin[j]) if _below(arm, j, b) else np.zeros(2, complex))
        for j in columns
        for b in range(arm.n + 1)
    }
    d_c = {j: sum(masses[b] * d_p[j, b] for b in range(arm.n + 1)) / masses.sum() for j in columns}
    denominator = sum(izz[b] + masses[b] * (rho[b] @ rho[b]) for b in range(arm.n + 1))
    g = []
    for j in columns:
        sign = arm.bodies[j - 1].sign
        num = sum(izz[b] * sign for b in range(arm.n + 1) if _below(arm, j, b))
        num = num + sum(masses[b] * _cross(rho[b], d_p[j, b] - d_c[j]) for b in range(arm.n + 1))
        g.append(-num / denominator)
    return np.array(g)


def tree_curvature(arm: PlanarTreeArm, theta) -> np.ndarray:
    """F (n, n) by complex step of the connection, θ in column order."""
    columns = depth_first(arm)
    theta = np.asarray(theta, float)
    n = arm.n
    dg = np.empty((n, n))  # dg[i, j] = ∂g_j/∂θ_i
    for i in range(n):
        bumped = theta.astype(complex)
        bumped[i] += 1j * STEP
        dg[i] = _connection(arm, {b: bumped[k] for k, b in enumerate(columns)}, columns).imag / STEP
    return dg - dg.T


def random_tree(rng: np.random.Generator, n: int, tools: int = 2) -> PlanarTreeArm:
    """A random tree of n bodies: each hangs from a random earlier body (so branches at the base and mid-arm
    occur), yawed origins, off-axis CoMs, mixed axis signs and continuous joints, a shuffled file order."""
    bodies = []
    for k in range(1, n + 1):
        parent = int(rng.integers(0, k))
        bodies.append(
            TreeBody(
                parent,
                (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))),
                float(rng.uniform(1, 20)),
                float(rng.uniform(0.05, 2)),
                (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.2, 0.2))),
                float(rng.choice([-1.0, 1.0])),
                bool(rng.uniform() < 0.3),
            )
        )
    carriers = rng.choice(np.arange(1, n + 1), size=tools, replace=False)
    ends = [(int(b), (float(rng.uniform(-1, 1)), float(rng.uniform(-0.3, 0.3)))) for b in carriers]
    order = [int(b) for b in rng.permutation(np.arange(1, n + 1))]
    return PlanarTreeArm(
        float(rng.uniform(20, 200)),
        float(rng.uniform(2, 50)),
        (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.2, 0.2))),
        bodies,
        ends,
        order,
    )
