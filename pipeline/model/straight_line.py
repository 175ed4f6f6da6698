r"""The centroidal rows at one configuration as straight-line Python, written once per arm.

An ODE right-hand side asks for g, G's linear rows and J_G at one configuration thousands of times.
The formulas are those of :mod:`pipeline.model.centroidal` (walked from the base pose
(0, 0, θ0), so every vector is in the inertial frame); here they are unrolled over the arm's tree
into one function of plain float arithmetic, with the placements, masses and lever arms as
literals and the terms that multiply an exact zero left out. That is what the loops over the tree
would compute, without their list building and indexing: about three times faster for the
note's arm.

For body b (CoM :math:`p_b`, mass :math:`m_b`), joint k (origin :math:`o_k`, column k of
:math:`s_{kb} = \pm 1` or 0), system CoM c, total mass M, izz sum :math:`I` and end effector e:

.. math:: D = I + \sum_b m_b |p_b - c|^2, \quad
          N_k = \sum_b I_b s_{kb} + \sum_b m_b s_{kb} (p_b - c)\cdot(p_b - o_k), \quad g_k = -N_k / D,

.. math:: \partial_k c = \sum_b m_b s_{kb} (p_b - o_k)^\perp / M, \quad
          G_{xy,k} = -(c^\perp g_k + \partial_k c), \quad
          J_{G,k} = (e - c)^\perp g_k + s_{ke} (e - o_k)^\perp - \partial_k c

for each end effector e (two rows each, in order).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .tree import PlanarTree

#: g, G's x row, G's y row (n floats each, rad/rad and m/rad) and J_G's rows (2k lists of n floats, m/rad:
#: x and y of each end effector in order)
Rows = tuple[list[float], list[float], list[float], list[list[float]]]


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


def _placed(x: str, y: str, c: str, s: str, *, px: float, py: float) -> tuple[str, str]:
    """The expressions of (x, y) + R(c, s)(px, py), without the terms of a zero offset."""
    ex, ey = [x], [y]
    if px != 0.0:
        ex.append(f"+ {c} * {px!r}")
        ey.append(f"+ {s} * {px!r}")
    if py != 0.0:
        ex.append(f"- {s} * {py!r}")
        ey.append(f"+ {c} * {py!r}")
    return " ".join(ex), " ".join(ey)


def rows_source(tree: PlanarTree) -> str:
    """The source of ``rows_at(theta, theta0) -> Rows`` for ``tree`` (theta: n floats [rad], theta0 [rad])."""
    n = tree.n
    bodies = [(int(p), float(m), float(lx), float(ly)) for p, m, lx, ly, _ in tree.bodies]
    total = sum(m for _, m, _, _ in bodies)
    code = _walk_lines(tree) + _com_lines(tree, bodies, total)
    moves = tree.moves()
    pose_of = {column: k for k, (_, _, column, _) in enumerate(tree.chain, 1)}
    for k in range(n):
        code += _column_lines(tree, k, pose_of[k], moves, bodies=bodies)

    def row(name: str) -> str:
        return "[" + ", ".join(f"{name}{k}" for k in range(n)) + "]"

    jacobian = ", ".join(row(f"j{axis}{e}_") for e in range(len(tree.end_effectors)) for axis in "xy")
    code.append(f"    return {row('g')}, {row('gx')}, {row('gy')}, [{jacobian}]")
    return "\n".join(code) + "\n"


def _walk_lines(tree: PlanarTree) -> list[str]:
    """The function's head and the walk of the joint poses: x_k, y_k, a_k and its cosine and sine."""
    code = [
        "def rows_at(theta, theta0):",
        f"    {', '.join(f'q{k}' for k in range(tree.n))} = theta",  # n ≥ 2
        "    x0 = 0.0",
        "    y0 = 0.0",
        "    a0 = theta0",
        "    c0 = cos(a0)",
        "    s0 = sin(a0)",
    ]
    for k, (parent, (px, py, pa), column, sign) in enumerate(tree.chain, 1):
        x, y = _placed(f"x{parent}", f"y{parent}", f"c{parent}", f"s{parent}", px=float(px), py=float(py))
        turn = f" + {float(pa)!r}" if pa != 0.0 else ""
        code += [
            f"    x{k} = {x}",
            f"    y{k} = {y}",
            f"    a{k} = a{parent}{turn} {'+' if sign > 0 else '-'} q{column}",
            f"    c{k} = cos(a{k})",
            f"    s{k} = sin(a{k})",
        ]
    return code


def _com_lines(tree: PlanarTree, bodies: list[tuple[int, float, float, float]], total: float) -> list[str]:
    """The bodies' CoMs, the system's CoM c, ρ_b = p_b − c, the locked inertia D and the end effectors."""
    code = []
    for b, (pose, _, lx, ly) in enumerate(bodies):
        x, y = _placed(f"x{pose}", f"y{pose}", f"c{pose}", f"s{pose}", px=lx, py=ly)
        code += [f"    bx{b} = {x}", f"    by{b} = {y}"]
    izz = float(sum(float(b[4]) for b in tree.bodies))
    code += [
        f"    cx = ({_sum([f'{m!r} * bx{b}' for b, (_, m, _, _) in enumerate(bodies)])}) / {total!r}",
        f"    cy = ({_sum([f'{m!r} * by{b}' for b, (_, m, _, _) in enumerate(bodies)])}) / {total!r}",
    ]
    for b in range(len(bodies)):
        code += [f"    rx{b} = bx{b} - cx", f"    ry{b} = by{b} - cy"]
    inertia = [f"{m!r} * (rx{b} * rx{b} + ry{b} * ry{b})" for b, (_, m, _, _) in enumerate(bodies)]
    code.append(f"    d = {_sum([repr(izz), *inertia])}")
    for e, (ee_pose, (ex_off, ey_off, _)) in enumerate(tree.end_effectors):
        x, y = _placed(f"x{ee_pose}", f"y{ee_pose}", f"c{ee_pose}", f"s{ee_pose}", px=float(ex_off), py=float(ey_off))
        code += [f"    ex{e} = {x}", f"    ey{e} = {y}", f"    erx{e} = ex{e} - cx", f"    ery{e} = ey{e} - cy"]
    return code


def _column_lines(
    tree: PlanarTree, k: int, pose: int, moves: np.ndarray, *, bodies: list[tuple[int, float, float, float]]
) -> list[str]:
    """Joint column k (its pose ``pose``): g_k, the base's linear rows and every end effector's J_G rows."""
    total = sum(m for _, m, _, _ in bodies)
    moved = [(b, m * float(moves[k, p])) for b, (p, m, _, _) in enumerate(bodies) if moves[k, p] != 0.0]
    izz_k = float(sum(float(moves[k, int(b[0])]) * float(b[4]) for b in tree.bodies))
    code, num, sx, sy = [], [repr(izz_k)], [], []
    for b, ms in moved:
        code += [f"    ux = bx{b} - x{pose}", f"    uy = by{b} - y{pose}"]
        code += [f"    n{k}_{b} = {ms!r} * (rx{b} * ux + ry{b} * uy)", f"    sx{k}_{b} = {ms!r} * ux"]
        code.append(f"    sy{k}_{b} = {ms!r} * uy")
        num.append(f"n{k}_{b}")
        sx.append(f"sx{k}_{b}")
        sy.append(f"sy{k}_{b}")
    code += [
        f"    g{k} = -({_sum(num)}) / d",
        f"    dcx{k} = -({_sum(sy)}) / {total!r}",
        f"    dcy{k} = ({_sum(sx)}) / {total!r}",
        f"    gx{k} = cy * g{k} - dcx{k}",
        f"    gy{k} = -cx * g{k} - dcy{k}",
    ]
    for e, (ee_pose, _) in enumerate(tree.end_effectors):
        ee_sign = float(moves[k, ee_pose])
        own_x = f" {'-' if ee_sign > 0 else '+'} (ey{e} - y{pose})" if ee_sign else ""
        own_y = f" {'+' if ee_sign > 0 else '-'} (ex{e} - x{pose})" if ee_sign else ""
        code += [
            f"    jx{e}_{k} = -ery{e} * g{k}{own_x} - dcx{k}",
            f"    jy{e}_{k} = erx{e} * g{k}{own_y} - dcy{k}",
        ]
    return code


def straight_line_rows(tree: PlanarTree) -> Callable[[Sequence[float], float], Rows]:
    """``rows_at(theta, theta0)`` for ``tree``, compiled from :func:`rows_source`."""
    namespace: dict[str, object] = {"cos": math.cos, "sin": math.sin}
    exec(compile(rows_source(tree), f"<centroidal rows of a {tree.n}-joint arm>", "exec"), namespace)
    return namespace["rows_at"]  # type: ignore[return-value]
