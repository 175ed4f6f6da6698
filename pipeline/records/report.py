"""report.md: the note's numbers beside this run's, stage by stage, with the figures.

Writing only: every number comes from the results document.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def _f(x: float | None, fmt: str = ".4e") -> str:
    return "—" if x is None else format(x, fmt)


def _cell(text: str) -> str:
    """Text for a table cell: a literal '|' would end the cell."""
    return text.replace("|", "\\|")


def _area(d: dict[str, Any]) -> str:
    """A loop's area in words: the enclosed area of a simple loop, the winding-weighted one of a crossing loop."""
    if d.get("area") is not None:
        return f"area {d['area']:.6f} rad²"
    return f"crosses itself, winding-weighted area {d['winding_area']:.6f} rad²"


def _loop(d: dict[str, Any]) -> str:
    """A loop's parameters in words: a, b, φ for an ellipse; the harmonics and area otherwise."""
    if d["family"] == "ellipse":
        return f"a = {d['a']:.5f}, b = {d['b']:.5f}, φ = {d['phi']:.5f}"
    if d["family"] == "fourier":
        return f"Fourier, K = {len(d['cos'][0])}, {_area(d)}"
    return f"{d['family']}, {_area(d)}"


def _loop_search(ls: dict[str, Any], zeta_note: float | None, margin: str) -> list[str]:
    ref, init, first = ls.get("reference"), ls["initial"], ls["first"]
    lines = [
        "",
        "## Loop search (Sec. III, Eq. 8–10)",
        "",
        "| quantity | the note | this run |",
        "|---|---|---|",
        f"| ζ of the initial loop [rad] | {_f(zeta_note)} | {_f(init['zeta'])} |",
    ]
    if ref:
        rc = ref["check"]
        lines.append(f"| ζ of the note's ellipse II on this arm [rad] | 0 (to 5 decimals) | {_f(ref['zeta'])} |")
        lines.append(
            f"| ellipse II encloses F = 0 / min {margin} / clearance | yes / no singularity | "
            f"{'yes' if rc['encloses_curvature_zero'] else 'no'} / {rc['singularity_margin']:.4f} / "
            f"{rc['clearance']:.3f} rad |"
        )
    for r in [first] + ([ls["alternative"]] if "alternative" in ls else []):
        c = r["converged"] if r["success"] else r["last_iterate"]
        state = "" if r["success"] else " (did not converge: its last iterate)"
        lines.append(
            f"| first root, {r['method']}{state} | {_loop(ref) if ref else '—'} | {_loop(c)}, ζ = {c['zeta']:.1e} "
            f"({r['iterations']} iterations, {r['zeta_evaluations']} ζ evaluations), clearance "
            f"{r['check']['clearance']:.3f} rad |"
        )
    if ls.get("converged", {}).get("zeta") is not None:
        conv = ls["converged"]
        lines.append(
            f"| selected loop ({ls['select']}) | — | {_loop(conv)}, ζ = {conv['zeta']:.1e}, clearance "
            f"{conv['clearance']:.3f} rad |"
        )
    curve = ls.get("curve")
    if curve:
        points = curve["points"]
        best = max(points, key=lambda p: p["clearance"]) if points else None
        lines += [
            "",
            f"Traced set ζ = {curve['target']:g} rad at area {curve['area']:.5f} rad², b/a in "
            f"[{curve['aspect'][0]:g}, {curve['aspect'][1]:g}], all φ: {curve['branches']} branches, "
            f"{len(points)} loops"
            + (
                f"; the largest clearance {best['clearance']:.3f} rad at a = {best['a']:.4f}, φ = {best['phi']:.4f}."
                if best
                else "."
            ),
        ]
        if ref and points:
            near = min(points, key=lambda p: ((p["a"] - ref["a"]) / ref["a"]) ** 2 + (p["phi"] - ref["phi"]) ** 2)
            lines.append(
                f"The note's ellipse II (a = {ref['a']:.5f}, φ = {ref['phi']:.5f}) lies on the traced set: "
                f"the nearest traced loop has a = {near['a']:.5f}, φ = {near['phi']:.5f} "
                f"(clearance {near['clearance']:.3f} rad; ellipse II's own {ref['check']['clearance']:.3f} rad)."
            )
    if ls.get("best_ellipse_clearance") is not None and ls.get("converged", {}).get("clearance") is not None:
        best, chosen = ls["best_ellipse_clearance"], ls["converged"]["clearance"]
        lines += [
            "",
            f"Optimal loop: clearance {chosen:.3f} rad against {best:.3f} rad for the safest Eq. (8) "
            f"ellipse of the same area" + (f" ({chosen / best:.2f}×)." if best > 0 else "."),
        ]
    if ls.get("outcome"):
        lines += ["", f"Outcome: **{ls['outcome']}** — {ls['summary']}."]
    if ls.get("check", {}).get("clearance") is not None:
        check, conv = ls["check"], ls["converged"]
        lines += [
            "",
            f"Selected loop (family {ls['family']}): encloses F = 0: {check['encloses_curvature_zero']}; "
            f"min {margin} on it {check['singularity_margin']:.4f}; clearance {conv['clearance']:.3f} rad; "
            f"{_area(conv)} (initial {_area(init)}); ζ by the surface "
            f"integral {_f(ls.get('zeta_surface'), '.2e')} rad.",
        ]
    return lines


def write_report(path: Path, doc: dict[str, Any], figures: list[Path]) -> None:
    """Write the report from the results document (the numbers) and the figure files."""
    lines = [f"# Run report: {doc['experiment']}", "", f"Status: **{doc['status']}**"]
    if doc.get("error"):
        lines += ["", f"Error: {doc['error']}"]
    robot = doc.get("robot")
    margin = "\\|det J_G\\| [m²/rad²]"
    if robot:
        m = robot["singularity_margin"]
        margin = f"\\|{m['quantity']}\\| [{m['unit']}]"
        lines += [
            "",
            f"Arm: `{robot['urdf']}` — joints {', '.join(robot['joints'])}, "
            f"total mass {robot['total_mass']:.5f} kg. Singularity margin: {m['quantity']} [{m['unit']}].",
        ]
    ls = doc.get("loop_search")
    if ls:
        lines += _loop_search(ls, doc.get("reference_zeta_initial"), margin)
    sim = doc.get("simulation")
    if sim and "initial" in sim:
        lines += [
            "",
            f"## Cycle simulation (Sec. V, Fig. 3), {sim['cycles']} cycles",
            "",
            "| loop | Δθ0 per cycle [rad] | x_E closure per cycle [m] | max \\|momentum\\| [kg·m/s, kg·m²/s] | "
            "max CoM drift [m] |",
            "|---|---|---|---|---|",
        ]
        for name in ("initial", "converged"):
            if name in sim:
                s = sim[name]
                lines.append(
                    f"| {name} | {s['theta0_drift_per_cycle']:.4e} | {s['ee_drift_per_cycle']:.3e} | "
                    f"{s['max_momentum']:.1e} | {s['max_com_drift']:.1e} |"
                )
        lines += [
            "",
            "The note: path I drifts (Δθ0 per cycle = ζ_I), path II repeats. The momentum is "
            "recomputed from the rates of the integrated motion, not from the equations integrated.",
        ]
        if sim["initial"].get("dynamic_per_cycle") is not None:
            lines += [
                "",
                "With angular momentum each cycle's turn is the geometric phase ζ plus the spin's L0 ∫ dt/I: "
                + "; ".join(
                    f"{n}: {sim[n]['geometric_per_cycle']:.4e} + {sim[n]['dynamic_per_cycle']:.4e} rad"
                    for n in ("initial", "converged")
                    if n in sim
                )
                + ".",
            ]
        if sim.get("engine") == "mujoco":
            lines += [
                "",
                f"Under full dynamics in MuJoCo ({sim['initial']['integrator']}): the joints follow their path to "
                + ", ".join(
                    f"{sim[n]['max_joint_error']:.1e} rad ({n}, peak torques "
                    + ", ".join(f"{t:.3g}" for t in sim[n]["peak_torque"])
                    + " N·m)"
                    for n in ("initial", "converged")
                    if n in sim
                )
                + ".",
            ]
    trk = doc.get("tracking")
    if trk:
        lines += [
            "",
            f"## Workspace tracking (Sec. IV, Fig. 4), {trk['cycles']} cycles, law: {trk['law']}",
            "",
        ]
        if trk.get("start"):
            lines += [
                "Tracking starts at θ = ("
                + ", ".join(f"{x:.4f}" for x in trk["start"])
                + ") rad, moved from start.theta by tracking.start_offset.",
                "",
            ]
        lines += [
            f"| path | law | Δθ0 in the last cycle [rad] | Δθ0, Δθ1, … after the last cycle [rad] | "
            f"max tracking error [m] | min {margin} |",
            "|---|---|---|---|---|---|",
        ]
        runs = (
            ("C_W (image of the converged loop)", trk),
            ("C_W, for comparison", trk.get("pseudoinverse")),
            ("circle", trk.get("circle")),
        )
        for name, t in runs:
            if t:
                drift = ", ".join(f"{x:.2e}" for x in t["joint_drift"])
                last = t["theta0_change_per_cycle"]
                lines.append(
                    f"| {name} | {t['law']} | {f'{last[-1]:.2e}' if last else '—'} | {drift} | "
                    f"{t['max_tracking_error']:.2e} | {t['min_singularity_margin']:.4f} |"
                )
                if not t["success"]:
                    lines.append(f"| | | | {_cell(t['message'])} | | |")
        correction = trk.get("correction")
        if correction:
            last = correction["theta0_drift_per_cycle"]
            pinv = (trk.get("pseudoinverse") or {}).get("theta0_change_per_cycle") or []
            ratio = f", {abs(pinv[-1]) / max(abs(last), 1e-300):.1e}× less" if pinv else ""
            repeated = (
                f"repeats (|Δθ0| ≤ {correction['tolerance']:g} rad per cycle) after {correction['repeat_cycle']} cycles"
                if correction["repeat_cycle"]
                else f"does not repeat within {trk['cycles']} cycles"
            )
            back = (
                f"the base is back at its start attitude after {correction['reoriented_cycle']} cycles"
                if correction["reoriented_cycle"]
                else f"the base is still {correction['final_attitude_error']:.1e} rad from its start attitude"
            )
            lines += [
                "",
                f"The repetitive law's correction (from the measured base attitude, once per cycle): the motion "
                f"{repeated}; {back}. In the last cycle the base turned {last:.1e} rad"
                + (f" against the pseudoinverse's {pinv[-1]:.1e} rad{ratio}." if pinv else "."),
            ]
        elif trk["law"] == "pseudoinverse":
            worst = max(abs(x) for x in trk["joint_drift"])
            verdict = "negligible, as the note says" if worst < 1e-6 else "not negligible"
            lines += [
                "",
                f"The note: the drift of the configuration variables is negligible along C_W. "
                f"Here the largest is {worst:.2e} rad: {verdict}.",
            ]
    rob = doc.get("robustness")
    if rob:
        o, c = rob["open_loop"], rob["corrected"]
        drift = o["joint_drift_per_cycle"]
        tracked = (
            f"joint drift per cycle {', '.join(f'{x:.2e}' for x in drift)} rad over {o['tracking_cycles']} cycles"
            if drift is not None
            else _cell(o["tracking_message"])
        )
        lines += [
            "",
            "## Repeatable motion on the plant (the note's future work)",
            "",
            "| | Δθ0 per cycle [rad] | notes |",
            "|---|---|---|",
            f"| the model's loop, open loop on the plant | {o['theta0_drift_per_cycle']:.3e} | x_E drifts "
            f"{o['ee_drift_per_cycle']:.2e} m per cycle |",
            f"| the model's C_W tracked on the plant with the model's J_G⁺ | — | {tracked} |",
            f"| corrected from the measured attitude, after {c['cycles']} cycles | "
            f"{c['theta0_drift_per_cycle']:.1e} | attitude error {c['final_attitude_error']:.1e} rad after "
            f"{c['total_cycles']} cycles |",
        ]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figures]
    path.write_text("\n".join(lines) + "\n")
