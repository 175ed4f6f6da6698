"""report.md: the run's numbers, stage by stage, with the figures; the note's beside them where a spec's
``[reference]`` asks for them.

Writing only: every number comes from the stages' typed results (:class:`~pipeline.results.StageResults`)
and the arm's summary they carry (:class:`~pipeline.results.ArmSummary`). The sections speak of what this run did; the
note's own words (its sections, ellipse II, what it says of each figure) are in the one section
``[reference]`` adds, "Against the note".
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..loops.family import PlaneLoop
from ..results import StageResults
from ..results.robustness import RobustnessResult
from ..results.rotation_search import RotationSearchStage
from ..results.search import SearchStage
from ..results.simulation import SimulationStage, SpatialCycleResult
from ..results.spatial_robustness import SpatialRobustnessResult
from ..results.spatial_tracking import SpatialTrackingResult
from ..results.tracking import TrackingResult, TrackingStage
from ..words import distance

#: how a loop parameter's name is written
_SYMBOLS = {"phi": "φ"}


def _f(x: float | None, fmt: str = ".4e") -> str:
    return "—" if x is None else format(x, fmt)


def _cell(text: str) -> str:
    """Text for a table cell: a literal '|' would end the cell."""
    return text.replace("|", "\\|")


def _area(loop: PlaneLoop) -> str:
    """A loop's area in words: the enclosed area of a simple loop, the winding-weighted one of a crossing loop."""
    if loop.simple:
        return f"area {loop.area:.6f} rad²"
    return f"crosses itself, winding-weighted area {loop.area:.6f} rad²"


def loop_words(loop: PlaneLoop) -> str:
    """A loop in words: its parameters by name where each is a number (a, b, φ of an ellipse), else its family,
    harmonics and area."""
    described = loop.describe()
    if all(isinstance(v, float) for v in described.values()):
        return ", ".join(f"{_SYMBOLS.get(k, k)} = {v:.5f}" for k, v in described.items())
    harmonics = getattr(loop, "harmonics", None)
    name = "Fourier" if loop.family == "fourier" else loop.family
    return f"{name}, K = {harmonics}, {_area(loop)}" if harmonics is not None else f"{name}, {_area(loop)}"


def write_report(
    path: Path,
    results: StageResults,
    *,
    status: str,
    error: str | None,
    figures: Sequence[Path] = (),
) -> None:
    """Write the report of a run that ended with ``status`` (and ``error``) from its stages' results."""
    spec, arm = results.spec, results.arm
    lines = [f"# Run report: {spec.name}", "", f"Status: **{status}**"]
    if error:
        lines += ["", f"Error: {error}"]
    margin = "\\|det J_G\\| [m²/rad²]"
    if arm is not None:
        margin = f"\\|{arm.margin_quantity}\\| [{arm.margin_unit}]"
        lines += [
            "",
            f"Arm: `{arm.urdf}` — joints {', '.join(arm.joints)}, total mass {arm.total_mass:.5f} kg. "
            f"Singularity margin: {arm.margin_quantity} [{arm.margin_unit}].",
        ]
    if isinstance(results.search, RotationSearchStage):
        lines += _rotation_search(results.search)
    elif results.search is not None:
        lines += _search(results.search, margin)
    if results.simulation is not None and isinstance(results.simulation.runs[0], SpatialCycleResult):
        lines += _spatial_simulation(results.simulation)
    elif results.simulation is not None:
        lines += _simulation(results.simulation)
    if results.tracking is not None and isinstance(results.tracking.c_w, SpatialTrackingResult):
        lines += _spatial_tracking(results.tracking)
    elif results.tracking is not None:
        lines += _tracking(results.tracking, margin)
    if isinstance(results.robustness, SpatialRobustnessResult):
        lines += _spatial_robustness(results.robustness)
    elif results.robustness is not None:
        lines += _robustness(results.robustness)
    if spec.reference.zeta_initial is not None or spec.reference.loop is not None:
        lines += _against_the_note(results)
    if figures:
        lines += ["", "## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figures]
    path.write_text("\n".join(lines) + "\n")


def _search(search: SearchStage, margin: str) -> list[str]:
    first = search.result
    lines = [
        "",
        "## Loop search",
        "",
        "| quantity | this run |",
        "|---|---|",
        f"| ζ of the initial loop ({loop_words(first.initial_loop)}) [rad] | {_f(first.initial_zeta)} |",
    ]
    for r in [first] + ([search.alternative] if search.alternative is not None else []):
        state = "" if r.success else " (did not converge: its last iterate)"
        lines.append(
            f"| first root, {r.method}{state} | {loop_words(r.loop)}, ζ = {r.zeta:.1e} ({r.nit} iterations, "
            f"{r.nfev} ζ evaluations), clearance {distance(r.check.clearance, '.3f')} |"
        )
    if search.alternative_skipped is not None:
        lines.append(f"| the other method, for comparison | not run: {search.alternative_skipped} |")
    selection = search.selection
    runnable = selection is not None and selection.runnable
    if runnable:
        assert selection is not None
        lines.append(
            f"| selected loop ({selection.mode}) | {loop_words(selection.loop)}, ζ = {selection.zeta:.1e}"
            + ("" if selection.net_turn is None else f" (net turn per cycle {selection.net_turn:.1e} rad)")
            + f", clearance {distance(selection.clearance, '.3f')} |"
        )
    lines += _traced(search)
    if selection is not None:
        if selection.best_ellipse_clearance is not None and runnable:
            best, chosen = selection.best_ellipse_clearance, selection.clearance
            lines += [
                "",
                f"Optimal loop: clearance {distance(chosen, '.3f')} against {distance(best, '.3f')} for the safest "
                f"Eq. (8) ellipse of the same area" + (f" ({chosen / best:.2f}×)." if 0 < best < np.inf else "."),
            ]
        lines += ["", f"Outcome: **{selection.outcome}** — {selection.summary}."]
    if runnable:
        assert selection is not None
        check = selection.check
        lines += [
            "",
            f"Selected loop (family {selection.loop.family}): encloses F = 0: {check.encloses_curvature_zero}; "
            f"min {margin} on it {check.singularity_margin:.4f}; clearance {distance(selection.clearance, '.3f')}; "
            f"{_area(selection.loop)} (initial {_area(first.initial_loop)}); ζ by the surface "
            f"integral {_f(search.zeta_surface, '.2e')} rad.",
        ]
    return lines


def _vector(v: np.ndarray, fmt: str = ".4e") -> str:
    return "(" + ", ".join(format(float(x), fmt) for x in v) + ")"


def spatial_loop_words(loop: Any, joints: Sequence[str]) -> str:
    """A spatial arm's loop in words: its family in the joints it moves, its parameters or harmonics."""
    moved = ", ".join(joints[j] for j in (getattr(loop, "joints", None) or loop.plane))
    return f"{loop_words(loop) if hasattr(loop, 'plane') else f'Fourier, K = {loop.harmonics}'} in {moved}"


def _rotation_search(search: RotationSearchStage) -> list[str]:
    """The spatial search: the initial and found loops' net rotations, the equations, the outcome."""
    first, names = search.result, search.result.joint_names
    lines = [
        "",
        "## Loop search (spatial: the base's net rotation R_net)",
        "",
        "| quantity | this run |",
        "|---|---|",
        f"| target rotation R* [rad] | {_vector(first.target, '.4g')} |",
        f"| R_net of the initial loop ({spatial_loop_words(first.initial_loop, names)}) [rad] | "
        f"{_vector(first.initial_rotation)} |",
        f"| equations, free parameters | {first.equations}, {first.parameters} |",
    ]
    state = "" if first.success else " (did not converge: its last iterate)"
    lines.append(
        rf"| first root, {first.method}{state} | \|log R*ᵀR_net\| = {first.residual:.1e} rad after {first.nit} "
        f"steps ({first.nfev} net rotations), clearance {first.check.clearance:.3f} rad |"
    )
    sel = search.selection
    if search.curve is not None:
        lines.append(f"| traced loops | {len(search.curve.points)} ({search.curve.nfev} net rotations) |")
    if sel is not None and sel.runnable:
        lines.append(
            f"| selected loop ({sel.mode}) | R_net = {_vector(sel.rotation, '.2e')} rad, clearance "
            f"{sel.clearance:.3f} rad, min σ_min {sel.check.singularity_margin:.4f} m/rad |"
        )
    if sel is not None:
        lines += ["", f"Outcome: **{sel.outcome}** — {sel.summary}."]
        if sel.runnable:
            lines += ["", f"Selected loop: {spatial_loop_words(sel.loop, names)}: `{sel.loop.describe()}`."]
    return lines


def _spatial_simulation(sim: SimulationStage) -> list[str]:
    lines = [
        "",
        f"## Cycle simulation, {sim.cycles} cycles (spatial)",
        "",
        "| loop | rotation per cycle (first) [rad] | angle per cycle [rad] | x_E closure per cycle [m] | "
        r"max \|momentum\| [kg·m/s, kg·m²/s] | max CoM drift [m] |",
        "|---|---|---|---|---|---|",
    ]
    for r in sim.runs:
        traj = r.trajectory
        lines.append(
            f"| {r.name} | {_vector(r.rotation_per_cycle[0], '.3e')} | {r.rotation_drift_per_cycle:.4e} | "
            f"{r.ee_drift_per_cycle:.3e} | {traj.max_momentum:.1e} | {traj.max_com_drift:.1e} |"
        )
    lines += [
        "",
        "The momentum is recomputed from the rates of the integrated attitude and position, not from 𝒜θ̇.",
    ]
    return lines


def _traced(search: SearchStage) -> list[str]:
    """The traced ζ = target set, in a sentence."""
    curve = search.curve
    if curve is None:
        return []
    points = curve.points
    best = max(points, key=lambda p: p.clearance) if points else None
    where = (
        f"; the largest clearance {distance(best.clearance, '.3f')} at a = {best.a:.4f}, φ = {best.phi:.4f}."
        if best is not None
        else "."
    )
    return ["", f"Traced set ζ = {curve.target:g} rad: {curve.described}{where}"]


def _simulation(sim: SimulationStage) -> list[str]:
    lines = [
        "",
        f"## Cycle simulation, {sim.cycles} cycles",
        "",
        "| loop | Δθ0 per cycle [rad] | x_E closure per cycle [m] | max \\|momentum\\| [kg·m/s, kg·m²/s] | "
        "max CoM drift [m] |",
        "|---|---|---|---|---|",
    ]
    for r in sim.runs:
        traj = r.trajectory
        lines.append(
            f"| {r.name} | {r.theta0_drift_per_cycle:.4e} | {r.ee_drift_per_cycle:.3e} | "
            f"{traj.max_momentum:.1e} | {traj.max_com_drift:.1e} |"
        )
    lines += [
        "",
        "The momentum is recomputed from the rates of the integrated motion, not from the equations integrated.",
    ]
    parts = [r for r in sim.runs if r.dynamic_per_cycle is not None]
    if parts:
        lines += [
            "",
            "With angular momentum each cycle's turn is the geometric phase ζ plus the spin's L0 ∫ dt/I: "
            + "; ".join(f"{r.name}: {r.geometric_per_cycle:.4e} + {r.dynamic_per_cycle:.4e} rad" for r in parts)
            + ".",
        ]
    driven = [r for r in sim.runs if r.max_joint_error is not None]
    if driven:
        lines += [
            "",
            f"Under full dynamics ({driven[0].integrator}): the joints follow their path to "
            + ", ".join(
                f"{r.max_joint_error:.1e} rad ({r.name}, peak torques "
                + ", ".join(f"{t:.3g}" for t in r.peak_torque or ())
                + " N·m)"
                for r in driven
            )
            + ".",
        ]
    return lines


def _tracking(trk: TrackingStage, margin: str) -> list[str]:
    c_w = trk.c_w
    lines = ["", f"## Workspace tracking, {c_w.cycles} cycles, law: {c_w.law}", ""]
    if trk.start is not None:
        lines += [
            "Tracking starts at θ = ("
            + ", ".join(f"{x:.4f}" for x in trk.start)
            + ") rad, moved from start.theta by tracking.start_offset.",
            "",
        ]
    lines += [
        f"| path | law | Δθ0 in the last cycle [rad] | Δθ0, Δθ1, … after the last cycle [rad] | "
        f"max tracking error [m] | min {margin} |",
        "|---|---|---|---|---|---|",
    ]
    runs = (
        ("C_W (image of the selected loop)", c_w),
        ("C_W, for comparison", trk.pseudoinverse),
        ("circle", trk.circle),
    )
    for name, t in runs:
        if isinstance(t, TrackingResult):
            lines += _tracking_row(name, t)
    correction = c_w.correction
    if correction is not None and correction.cycles:
        last = correction.cycles[-1]
        compare = trk.pseudoinverse
        pinv = compare.theta0_change_per_cycle if isinstance(compare, TrackingResult) else np.zeros(0)
        ratio = f", {abs(pinv[-1]) / max(abs(last.theta0_change), 1e-300):.1e}× less" if len(pinv) else ""
        repeated = (
            f"repeats (|Δθ0| ≤ {correction.tolerance:g} rad per cycle) after {correction.repeat_cycle} cycles"
            if correction.repeat_cycle
            else f"does not repeat within {c_w.cycles} cycles"
        )
        back = (
            f"the base is back at its start attitude after {correction.reoriented_cycle} cycles"
            if correction.reoriented_cycle
            else f"the base is still {last.attitude_error:.1e} rad from its start attitude"
        )
        lines += [
            "",
            f"The {c_w.law} law's correction (from the measured base attitude, once per cycle): the motion "
            f"{repeated}; {back}. In the last cycle the base turned {last.theta0_change:.1e} rad"
            + (f" against the pseudoinverse's {pinv[-1]:.1e} rad{ratio}." if len(pinv) else "."),
        ]
    return lines


def _spatial_tracking(trk: TrackingStage) -> list[str]:
    c_w = trk.c_w
    lines = [
        "",
        f"## Workspace tracking in 3-D, {c_w.cycles} cycles, law: {c_w.law}, task: {getattr(c_w, 'task', '—')}",
        "",
        "| path | law | max tracking error [m] | joints' drift in the last cycle [rad] | base rotation in the "
        "last cycle [rad] | min σ_min [m/rad] |",
        "|---|---|---|---|---|---|",
    ]
    runs = (
        ("C_W (the tool's image of the loop)", c_w),
        ("C_W, for comparison", trk.pseudoinverse),
        ("circle", trk.circle),
    )
    for name, t in runs:
        if not isinstance(t, SpatialTrackingResult):
            continue
        drift = f"{t.joint_drift_per_cycle[-1]:.2e}" if t.cycles else "—"
        turn = f"{t.rotation_drift_per_cycle:.2e}" if t.rotation_drift_per_cycle is not None else "—"
        lines.append(
            f"| {name} | {t.law} | {t.max_tracking_error:.2e} | {drift} | {turn} | {t.min_singularity_margin:.4f} |"
        )
        if not t.success:
            lines.append(f"| | | {_cell(t.message)} | | | |")
    return lines


def _tracking_row(name: str, t: TrackingResult) -> list[str]:
    drift = ", ".join(f"{x:.2e}" for x in t.joint_drift)
    last = t.theta0_change_per_cycle
    row = (
        f"| {name} | {t.law} | {f'{last[-1]:.2e}' if len(last) else '—'} | {drift} | "
        f"{t.max_tracking_error:.2e} | {t.min_singularity_margin:.4f} |"
    )
    return [row] if t.success else [row, f"| | | | {_cell(t.message)} | | |"]


def _robustness(rob: RobustnessResult) -> list[str]:
    o, t = rob.open_loop, rob.tracking
    tracked = (
        f"joint drift per cycle {', '.join(f'{x:.2e}' for x in t.joint_drift / t.cycles)} rad over {t.cycles} cycles"
        if t.cycles
        else _cell(t.message)
    )
    return [
        "",
        "## Repeatable motion on the plant",
        "",
        "| | Δθ0 per cycle [rad] | notes |",
        "|---|---|---|",
        f"| the model's loop, open loop on the plant | {o.theta0_drift_per_cycle:.3e} | x_E drifts "
        f"{o.ee_drift_per_cycle:.2e} m per cycle |",
        f"| the model's C_W tracked on the plant with the model's J_G⁺ | — | {tracked} |",
        f"| corrected from the measured attitude, after {rob.holonomic_cycles} cycles | "
        f"{rob.theta0_drift_per_cycle:.1e} | attitude back after {rob.correction.reoriented_cycle}; attitude error "
        f"{rob.final_attitude_error:.1e} rad after {len(rob.cycles)} cycles |",
        f"| held {len(rob.hold)} cycles unchanged | "
        + (f"largest {rob.hold_drift:.1e}" if rob.hold_drift is not None else "—")
        + f" | {'success' if rob.success else 'not within the tolerance'} ({rob.tolerance:g} rad); {rob.operation}, "
        + (f"the joints back within {max(rob.closures):.1e} rad each cycle |" if rob.closures else "no cycle |"),
    ]


def _spatial_robustness(rob: SpatialRobustnessResult) -> list[str]:
    o, c = rob.open_loop, rob.correction
    held = [float(np.linalg.norm(k.rotation)) for k in rob.hold]
    last = c.cycles[-1] if c.cycles else None
    return [
        "",
        f"## The base brought back on the plant ({rob.engine})",
        "",
        "| | rotation per cycle [rad] | notes |",
        "|---|---|---|",
        f"| the model's loop, open loop on the plant | {_vector(o.rotation_per_cycle[-1], '.2e')} | ‖r‖ "
        f"{o.rotation_drift_per_cycle:.3e} rad, x_E drifts {o.ee_drift_per_cycle:.2e} m per cycle |",
        "| corrected on SO(3) from the measured attitude | "
        + (_vector(last.rotation, ".2e") if last is not None else "—")
        + f" | {_cell(c.summary)} |",
        f"| held {len(held)} cycles unchanged | "
        + (f"largest ‖r‖ {max(held):.1e}" if held else "—")
        + f" | {'success' if rob.success else 'not within the tolerance'} ({rob.tolerance:g} rad) |",
    ]


def _against_the_note(results: StageResults) -> list[str]:
    """The note's published numbers beside this run's (the spec's ``[reference]``), and what the note says of
    each of its figures against what this run shows."""
    ref, search = results.spec.reference, results.search
    lines = [
        "",
        "## Against the note",
        "",
        "| quantity | the note | this run |",
        "|---|---|---|",
    ]
    if search is not None:
        zeta = search.result.initial_zeta
        lines.append(f"| ζ of the initial loop (Sec. V, Eq. 14) [rad] | {_f(ref.zeta_initial)} | {_f(zeta)} |")
        reference = search.reference
        if reference is not None:
            rc = reference.check
            lines += [
                f"| ζ of the note's ellipse II on this arm [rad] | 0 (to 5 decimals) | {_f(reference.zeta)} |",
                f"| ellipse II encloses F = 0 / min margin / clearance | yes / no singularity | "
                f"{'yes' if rc.encloses_curvature_zero else 'no'} / {rc.singularity_margin:.4f} / "
                f"{distance(rc.clearance, '.3f')} |",
                f"| the holonomic loop (Sec. III, Eq. 15) | {loop_words(reference.loop)} | "
                + (loop_words(search.selection.loop) if search.selection is not None else "—")
                + " |",
            ]
            lines += _nearest_traced(search)
    lines += _note_says(results)
    return lines


def _nearest_traced(search: SearchStage) -> list[str]:
    """Where the note's ellipse II lies on the traced set."""
    curve, reference = search.curve, search.reference
    if curve is None or reference is None or not curve.points:
        return []
    where = curve.chart_point(reference.loop)
    if where is None:
        return []
    a, phi = where
    near = min(curve.points, key=lambda p: ((p.a - a) / a) ** 2 + (p.phi - phi) ** 2)
    return [
        "",
        f"The note's ellipse II (a = {a:.5f}, φ = {phi:.5f}) lies on the traced set: the nearest traced loop "
        f"has a = {near.a:.5f}, φ = {near.phi:.5f} (clearance {distance(near.clearance, '.3f')}; ellipse II's own "
        f"{distance(reference.check.clearance, '.3f')}).",
    ]


def _note_says(results: StageResults) -> list[str]:
    """The note's claims on its Figs. 3 and 4, beside this run's numbers."""
    lines = []
    if results.simulation is not None and len(results.simulation.runs) == 2:
        initial, selected = results.simulation.runs
        lines += [
            "",
            f"Fig. 3: path I drifts (Δθ0 per cycle = ζ_I), path II repeats. Here the initial loop turns the base by "
            f"{initial.theta0_drift_per_cycle:.4e} rad per cycle and the selected loop by "
            f"{selected.theta0_drift_per_cycle:.1e} rad.",
        ]
    trk = results.tracking
    if trk is not None and trk.c_w.law == "pseudoinverse" and trk.c_w.correction is None:
        worst = float(max(abs(x) for x in trk.c_w.joint_drift))
        verdict = "negligible, as the note says" if worst < 1e-6 else "not negligible"
        lines += [
            "",
            "Fig. 4: the drift of the configuration variables is negligible along C_W. "
            f"Here the largest is {worst:.2e} rad: {verdict}.",
        ]
    return lines
