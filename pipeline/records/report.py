"""report.md: the note's numbers beside this run's, stage by stage, with the figures."""

from __future__ import annotations

from pathlib import Path


def _f(x, fmt=".4e"):
    return "—" if x is None else format(x, fmt)


def write_report(path: Path, doc: dict, figures: list[Path]) -> None:
    """Write the report from the results document (the numbers) and the figure files."""
    lines = [f"# Run report: {doc['experiment']}", "", f"Status: **{doc['status']}**"]
    if doc.get("error"):
        lines += ["", f"Error: {doc['error']}"]
    robot = doc.get("robot")
    if robot:
        lines += ["", f"Arm: `{robot['urdf']}` — joints {', '.join(robot['joints'])}, "
                      f"total mass {robot['total_mass']:.5f} kg."]
    ls = doc.get("loop_search")
    if ls:
        ref = ls.get("reference")
        conv, init = ls["converged"], ls["initial"]
        lines += ["", "## Loop search (Sec. III, Eq. 8–10)", "",
                  "| quantity | the note | this run |", "|---|---|---|",
                  f"| ζ of ellipse I [rad] | {_f(doc.get('reference_zeta_initial'))} | {_f(init['zeta'])} |"]
        if ref:
            lines.append(f"| ζ of the note's ellipse II on this arm [rad] | 0 (to 5 decimals) | {_f(ref['zeta'])} |")
            lines.append(f"| ellipse II encloses F = 0 / min \\|det J_G\\| | yes / no singularity | "
                         f"{'yes' if ref['encloses_curvature_zero'] else 'no'} / {ref['min_abs_det_jacobian']:.4f} |")
        for r in [ls] + ([ls["alternative"]] if "alternative" in ls else []):
            c = r["converged"]
            note = f"a = {ref['a']}, b = {ref['b']}, φ = {ref['phi']}" if ref else "—"
            lines.append(f"| converged loop, {r['method']} | {note} | a = {c['a']:.5f}, b = {c['b']:.5f}, "
                         f"φ = {c['phi']:.5f}, ζ = {c['zeta']:.1e} ({r['iterations']} iterations, "
                         f"{r['zeta_evaluations']} ζ evaluations) |")
        lines += ["", f"Converged loop ({ls['method']}): encloses F = 0: {ls['encloses_curvature_zero']}; "
                      f"min |det J_G| on it {ls['min_abs_det_jacobian']:.4f}; a·b = {conv['a'] * conv['b']:.6f} "
                      f"(initial {init['a'] * init['b']:.6f}); ζ by the surface integral "
                      f"{_f(ls.get('zeta_surface'), '.2e')} rad."]
    sim = doc.get("simulation")
    if sim and "initial" in sim:
        lines += ["", f"## Cycle simulation (Sec. V, Fig. 3), {sim['cycles']} cycles", "",
                  "| loop | Δθ0 per cycle [rad] | x_E closure per cycle [m] | max \\|momentum\\| | max CoM drift [m] |",
                  "|---|---|---|---|---|"]
        for name in ("initial", "converged"):
            if name in sim:
                s = sim[name]
                lines.append(f"| {name} | {s['theta0_drift_per_cycle']:.4e} | {s['ee_drift_per_cycle']:.3e} | "
                             f"{s['max_momentum']:.1e} | {s['max_com_drift']:.1e} |")
        lines += ["", "The note: path I drifts (Δθ0 per cycle = ζ_I), path II repeats."]
    trk = doc.get("tracking")
    if trk:
        lines += ["", f"## Workspace tracking with J_G⁺ (Sec. IV, Fig. 4), {trk['cycles']} cycles", "",
                  "| path | Δθ0, Δθ1, … after the last cycle [rad] | max tracking error [m] | min \\|det J_G\\| |",
                  "|---|---|---|---|"]
        for name, t in (("C_W (image of the converged loop)", trk), ("contrast circle", trk.get("circle"))):
            if t:
                drift = ", ".join(f"{x:.2e}" for x in t["joint_drift"])
                lines.append(f"| {name} | {drift} | {t['max_tracking_error']:.2e} | {t['min_abs_det_jacobian']:.4f} |")
                if not t["success"]:
                    lines.append(f"| | {t['message']} | | |")
        lines += ["", "The note: the drift of the configuration variables is negligible along C_W."]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figures]
    path.write_text("\n".join(lines) + "\n")
