"""``python -m pipeline robot``: an arm's bodies and joints, and its connection, curvature and J_G at one
configuration, as text or JSON (the planar model's g and F, the spatial model's 𝒜 and F_ij)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .model.planar import PlanarArm
from .model.singularity import margin_label, margin_unit, singularity_margin
from .model.spatial import SpatialArm


def describe_planar(arm: PlanarArm, theta: np.ndarray, *, as_json: bool, urdf: str | Path) -> str:
    """The planar arm at joint angles θ (n,) [rad]."""
    j_g = arm.generalized_jacobian(theta)
    f = arm.curvature_matrix(theta)
    label, unit = margin_label(arm.n, arm.jacobian_rows), margin_unit(arm.n, arm.jacobian_rows)
    margin = float(singularity_margin(j_g))
    if as_json:
        doc = {
            "model": "planar",
            "joints": list(arm.joint_names),
            "end_effectors": list(arm.end_effectors),
            "theta": theta.tolist(),
            "g": arm.connection(theta).tolist(),
            "F": f.tolist(),
            "J_G": {name: j_g[2 * e : 2 * e + 2].tolist() for e, name in enumerate(arm.end_effectors)},
            "margin": {"quantity": label, "unit": unit, "value": margin},
            "locked_inertia": float(arm.locked_inertia(theta)),
        }
        return json.dumps(doc, indent=2, ensure_ascii=False)
    d = arm.description
    lines = [f"robot '{d.robot_name}' from {urdf}", f"bodies ({len(arm.bodies)}; fixed links merged):"]
    for b, parent in zip(arm.bodies, arm.body_parents):
        on = f"   on {arm.body_names[parent]}" if parent >= 0 else ""
        lines.append(
            f"  {b.name:<16} mass {b.mass:>11.5f} kg   izz {b.izz:>10.6f} kg·m²   "
            f"CoM ({b.com[0]:+.4f}, {b.com[1]:+.4f}) m{on}"
        )
    lines.append(f"total mass {arm.total_mass:.5f} kg")
    lines.append(f"joints ({arm.n} revolute, depth-first from the base; θ's order):")
    for j in d.joints:
        axis = "" if j.axis_sign == 0 else f" about {'+' if j.axis_sign > 0 else '-'}z"
        column = f"θ{arm.joint_names.index(j.name) + 1:<3}" if j.name in arm.joint_names else "    "
        lines.append(f"  {column} {j.name:<20} {j.type}{axis}   {j.parent} → {j.child}")
    lines.append(f"end effector{'s' if len(arm.end_effectors) > 1 else ''}: {', '.join(arm.end_effectors)}")
    g = arm.connection(theta)
    np.set_printoptions(precision=8, suppress=False)
    lines += [
        f"\nat θ = {theta.tolist()} rad (base at the origin, θ0 = 0):",
        f"  connection g (dθ0 = g·dθ)          = {g}",
    ]
    if arm.n == 2:
        lines.append(f"  curvature F = ∂g2/∂θ1 − ∂g1/∂θ2    = {f[0, 1]:.10e} 1/rad")
    else:
        lines.append(f"  curvature F_ij = ∂g_j/∂θ_i − ∂g_i/∂θ_j [1/rad] =\n{f}")
    lines.append(f"  generalized Jacobian J_G [m/rad]   =\n{j_g}")
    if len(arm.end_effectors) > 1:
        lines.append(f"    (rows: {', '.join(f'{name} x, y' for name in arm.end_effectors)})")
    lines.append(f"  {f'{label} [{unit}]':<34} = {margin:.10e}")
    lines.append(f"  {'locked inertia I [kg·m²]':<34} = {float(arm.locked_inertia(theta)):.10e}")
    return "\n".join(lines)


def describe_spatial(arm: SpatialArm, theta: np.ndarray, *, as_json: bool, urdf: str | Path) -> str:
    """The spatial arm at joint values θ (n,) [rad, m], the base at the origin with the identity attitude."""
    batch = arm.evaluate(theta, jacobian=True, derivative=True)
    assert batch.jacobian is not None and batch.curvature is not None
    connection, curvature, j_g = batch.connection[0], batch.curvature[0], batch.jacobian[0]
    margin = float(np.linalg.svd(j_g[arm.task_rows], compute_uv=False)[-1])
    quantity = f"σ_min(J_G {arm.task} rows)"
    unit = "m/rad" if arm.task == "position" else "m/rad and rad/rad"
    if as_json:
        doc = {
            "model": "spatial",
            "joints": list(arm.joint_names),
            "end_effectors": list(arm.end_effectors),
            "theta": theta.tolist(),
            "connection": connection.tolist(),
            "curvature": curvature.tolist(),
            "J_G": {name: j_g[6 * e : 6 * e + 6].tolist() for e, name in enumerate(arm.end_effectors)},
            "margin": {"quantity": quantity, "unit": unit, "value": margin, "task": arm.task},
            "locked_inertia": batch.locked_inertia[0].tolist(),
            "locked_joints": arm.description.locked,
        }
        return json.dumps(doc, indent=2, ensure_ascii=False)
    d = arm.description
    lines = [f"robot '{d.robot_name}' from {urdf} (spatial model)", f"bodies ({len(arm.bodies)}; fixed links merged):"]
    for b, parent in zip(arm.bodies, arm.body_parents):
        on = f"   on {arm.body_names[parent]}" if parent >= 0 else ""
        moments = np.linalg.eigvalsh(b.inertia)
        lines.append(
            f"  {b.name:<20} mass {b.mass:>11.5f} kg   principal moments ({', '.join(f'{x:.4g}' for x in moments)}) "
            f"kg·m²   CoM ({b.com[0]:+.4f}, {b.com[1]:+.4f}, {b.com[2]:+.4f}) m{on}"
        )
    lines.append(f"total mass {arm.total_mass:.5f} kg")
    lines.append(f"joints ({arm.n} moving, depth-first from the base; θ's order):")
    for j in d.joints:
        axis = "" if not j.moving else f" axis ({', '.join(f'{a:+.4g}' for a in j.axis)})"
        column = f"θ{arm.joint_names.index(j.name) + 1:<3}" if j.name in arm.joint_names else "    "
        locked = f"   locked at {j.locked:g}" if j.locked is not None else ""
        lines.append(f"  {column} {j.name:<24} {j.type}{axis}   {j.parent} → {j.child}{locked}")
    lines.append(f"end effector{'s' if len(arm.end_effectors) > 1 else ''}: {', '.join(arm.end_effectors)}")
    np.set_printoptions(precision=8, suppress=False)
    lines += [
        f"\nat θ = {theta.tolist()} (base at the origin, identity attitude; base coordinates):",
        f"  connection 𝒜 (ω_base = 𝒜 θ̇) [rad/rad] =\n{connection}",
        "  curvature F_ij = ∂_i𝒜_j − ∂_j𝒜_i + 𝒜_i × 𝒜_j [1/rad], for i < j:",
    ]
    for i in range(arm.n):
        for k in range(i + 1, arm.n):
            lines.append(f"    F_{i + 1}{k + 1} = {curvature[i, k]}")
    lines.append(f"  generalized Jacobian J_G (per end effector: ẋ [m/rad], then ω [rad/rad]) =\n{j_g}")
    lines.append(f"  {quantity} [{unit}] = {margin:.10e}")
    lines.append(f"  locked inertia about the CoM [kg·m²] =\n{batch.locked_inertia[0]}")
    return "\n".join(lines)
