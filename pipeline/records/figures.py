"""PNG figures of a run (matplotlib, no display): Figs. 2, 3 and 4 of the note, and more.

Drawing only: every number comes from the stage results.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

from ..results import StageResults
from ..results.robustness import RobustnessResult
from ..results.spatial_robustness import SpatialRobustnessResult
from ..results.spatial_tracking import SpatialTrackingResult
from ..results.tracking import TrackingResult

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator

from .colormap import curvature_limit
from .figure_kinds import FIGURES

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..loops.ellipse import ZetaCurve
    from ..loops.family import PlaneLoop


DPI = 110
#: zlib level of the PNG files: 1 encodes in two thirds of the time of the default (6), files about 15 % larger
PNG_COMPRESSION = 1


#: subplot margins (figure fractions) in place of a layout pass, which costs a third of a figure's time
MARGINS = {"left": 0.1, "right": 0.96, "bottom": 0.11, "top": 0.9, "wspace": 0.28}
#: titles at a fixed height above their axes (axes fraction): placing each one clear of the tick labels
#: costs another tenth of a figure's time, and no figure here has tick labels above its axes
TITLE_Y = 1.0


def _save(fig: Figure, path: Path) -> None:
    for ax in fig.axes:  # log axes: their labels in plain text
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                low, high = sorted(axis.get_view_interval())
                if low > 0 and high / low < 30:  # about a decade: numbers at 1, 2, 3 and 5 of each decade
                    axis.set_major_formatter(NUMBERS)
                    axis.set_minor_formatter(NUMBERS)
                else:
                    axis.set_major_formatter(DECADES)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    plt.close(fig)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade(value: float, _: Any = None) -> str:
    """A log axis's tick label: 10ⁿ for a power of ten, else the number (plain text, where matplotlib's
    own log labels are mathtext, a tenth of a figure's time)."""
    if value <= 0:
        return ""
    exponent = round(math.log10(value))
    if abs(value / 10.0**exponent - 1) > 1e-9:
        return f"{value:g}"
    return "10" + str(exponent).translate(_SUPERSCRIPT)


def _number(value: float, _: Any = None) -> str:
    """A short log axis's tick label: the number at 1, 2, 3 and 5 times a power of ten, else none."""
    if value <= 0:
        return ""
    mantissa = value / 10.0 ** math.floor(math.log10(value) + 1e-9)
    return f"{value:g}" if any(abs(mantissa - m) < 1e-6 for m in (1, 2, 3, 5)) else ""


DECADES, NUMBERS = FuncFormatter(_decade), FuncFormatter(_number)


def _loop_line(ax: Axes, loop: PlaneLoop, **kw: Any) -> None:
    pts = loop.plane_points(np.linspace(0, 1, 200))
    ax.plot(pts[:, 0], pts[:, 1], **kw)


def _draw_loops(ax: Axes, res: StageResults) -> None:
    _loop_line(ax, res.initial_loop, color="tab:orange", lw=2, label="I (initial)")
    search = res.search
    if search is None:
        return
    if search.curve is not None:
        for k, branch in enumerate(search.curve.branches):
            for p in branch[::4]:
                ring = search.curve.loop_of(p)
                _loop_line(
                    ax,
                    ring,
                    color="0.6",
                    lw=0.4,
                    alpha=0.6,
                    label="traced ζ = target" if k == 0 and p is branch[0] else None,
                )
    if search.result.success and search.result.loop != search.selected:
        _loop_line(
            ax, search.result.loop, color="tab:red", lw=1.2, ls="--", label=f"first root ({search.result.method})"
        )
    mode = search.selection.mode if search.selection is not None else "first"
    if search.selected is not None:
        _loop_line(ax, search.selected, color="tab:green", lw=2, label=f"selected ({mode})")
    if search.alternative is not None and search.alternative.success:
        _loop_line(
            ax,
            search.alternative.loop,
            color="tab:olive",
            lw=1.2,
            ls=":",
            label=f"converged ({search.alternative.method})",
        )
    if search.reference is not None:
        _loop_line(ax, search.reference.loop, color="k", lw=1.2, ls="-.", label="II (the note)")


def _axis_label(res: StageResults, joint: int) -> str:
    """θ_k [rad], with the joint's name where the spec named the plane's joints."""
    assert res.maps is not None
    named = any(isinstance(j, str) for j in res.spec.loop.plane) and res.maps.joint_names
    return f"θ{joint + 1} ({res.maps.joint_names[joint]}) [rad]" if named else f"θ{joint + 1} [rad]"


def _slice(res: StageResults) -> str:
    """For n > 2: which joints the map holds, and where (the map is a slice of the joint space)."""
    assert res.maps is not None
    held = [i for i in range(len(res.spec.theta)) if i not in res.maps.plane]
    if not held:
        return ""
    return "\n(a slice at " + ", ".join(f"θ{i + 1} = {res.spec.theta[i]:g}" for i in held) + " rad)"


def figure_map(res: StageResults, path: Path) -> None:
    """Fig. 2: F over the joint torus, F = 0, det J_G = 0, and the loops."""
    m = res.maps
    assert m is not None
    p, q = (i + 1 for i in m.plane)
    fig, ax = plt.subplots(figsize=(7, 6), gridspec_kw=MARGINS)
    lim = curvature_limit(m.curvature)  # the recorders' colour scale too
    im = ax.pcolormesh(m.axis, m.axis, m.curvature, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
    fig.colorbar(im, ax=ax, label="F [1/rad]")
    for k, line in enumerate(m.curvature_zero):
        ax.plot(line[:, 0], line[:, 1], "k-", lw=1.2, label="F = 0" if k == 0 else None)
    for k, line in enumerate(m.singular_set):
        ax.plot(line[:, 0], line[:, 1], "m--", lw=1.2, label="det J_G = 0" if k == 0 else None)
    _draw_loops(ax, res)
    ax.plot(*[res.spec.theta[i] for i in m.plane], "k*", ms=10, label="start")
    ax.set(
        xlabel=_axis_label(res, p - 1),
        ylabel=_axis_label(res, q - 1),
        xlim=(-np.pi, np.pi),
        ylim=(-np.pi, np.pi),
        title="Fig. 2 — curvature F, its zero set, dynamic singularities, loops" + _slice(res),
    )
    ax.legend(loc="lower left", fontsize=8)
    _save(fig, path)


def figure_zoom(res: StageResults, path: Path) -> None:
    """Fig. 2 near the start configuration, where the loops live."""
    m = res.maps
    assert m is not None
    fig, ax = plt.subplots(figsize=(7, 6), gridspec_kw=MARGINS | {"right": 0.9})  # room for the bar's label
    p, q = m.plane
    shown = [res.initial_loop] + ([res.search.selected] if res.search is not None and res.search.selected else [])
    ring = np.vstack([loop.plane_points(np.linspace(0.0, 1.0, 200)) for loop in shown])
    c = 0.5 * (ring.min(axis=0) + ring.max(axis=0))
    half = 0.75 * float(np.max(ring.max(axis=0) - ring.min(axis=0)))
    sel = lambda v, i: (v > c[i] - half) & (v < c[i] + half)
    ip, iq = sel(m.axis, 0), sel(m.axis, 1)
    local = m.curvature[np.ix_(iq, ip)]
    lim = float(np.max(np.abs(local))) or 1.0
    levels = MaxNLocator(nbins=20, symmetric=True).tick_values(-lim, lim)  # round levels, symmetric about 0
    filled = ax.contourf(m.axis[ip], m.axis[iq], local, levels, cmap="RdBu_r")
    bar = fig.colorbar(filled, ax=ax, ticks=MaxNLocator(nbins=6, symmetric=True).tick_values(-lim, lim))
    bar.set_label("F [1/rad]", labelpad=2)
    ax.contour(m.axis[ip], m.axis[iq], local, [0.0], colors="k")
    if m.singular_set:
        ax.contour(m.axis[ip], m.axis[iq], m.singularity[np.ix_(iq, ip)], [0.0], colors="m", linestyles="--")
    _draw_loops(ax, res)
    ax.plot(res.spec.theta[p], res.spec.theta[q], "k*", ms=10)
    ax.set(
        xlabel=_axis_label(res, p),
        ylabel=_axis_label(res, q),
        aspect="equal",
        xlim=(c[0] - half, c[0] + half),
        ylim=(c[1] - half, c[1] + half),
        title="Loops near the start (black: F = 0, magenta: det J_G = 0)" + _slice(res),
    )
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


def figure_end_effector(res: StageResults, path: Path) -> None:
    """Fig. 3: the end effector over the simulated cycles of the initial and converged loops."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 7.5), gridspec_kw={**MARGINS, "hspace": 0.45, "top": 0.88})
    assert res.simulation is not None
    for ax, sim in zip(axes, res.simulation.runs):
        name = sim.name
        ee = sim.trajectory.end_effector
        ax.plot(ee[:, 0], ee[:, 1], lw=0.8)
        ax.plot(*ee[0], "k*", ms=9)
        ax.set_aspect("equal", adjustable="datalim")  # metres on both axes, the panel filled
        ax.set(
            xlabel="x_E [m]",
            ylabel="y_E [m]",
            title=f"{'path I' if name == 'initial' else 'selected loop'}: {sim.cycles} cycles — "
            f"Δθ0 = {sim.theta0_drift_per_cycle:.3e} rad/cycle, drift {sim.ee_drift_per_cycle:.2e} m/cycle",
        )
    fig.suptitle("Fig. 3 — end effector under cyclic joint motion")
    _save(fig, path)


def _figure_tracking(track: TrackingResult, title: str, path: Path) -> None:
    traj = track.trajectory
    fig, axes = plt.subplots(
        1, 3, figsize=(17, 5), gridspec_kw={**MARGINS, "left": 0.06, "bottom": 0.24, "width_ratios": [1, 1, 0.8]}
    )
    axes[0].plot(traj.t, traj.base[:, 2], label="θ0")
    for i in range(traj.theta.shape[1]):
        axes[0].plot(traj.t, traj.theta[:, i], label=f"θ{i + 1}")
    axes[0].set(xlabel="t [s]", ylabel="angle [rad]", title=title)
    axes[0].legend(loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=4, fontsize=8, frameon=False)
    drift = traj.theta - traj.theta[0]
    axes[1].plot(traj.t, traj.base[:, 2] - traj.base[0, 2], label="θ0 − θ0(0)")
    for i in range(drift.shape[1]):
        axes[1].plot(traj.t, drift[:, i], label=f"θ{i + 1} − θ{i + 1}(0)")
    starts = track.state_per_cycle - track.state_per_cycle[0]
    cycle_t = np.arange(len(starts)) * track.period
    axes[1].plot(np.repeat(cycle_t, starts.shape[1]), starts.ravel(), "k.", ms=5, label="at each cycle's start")
    axes[1].set(
        xlabel="t [s]",
        ylabel="change from t = 0 [rad]",
        title=f"drift; max tracking error {track.max_tracking_error:.1e} m",
    )
    if track.stop is not None:
        axes[1].axvline(
            track.stop.t, color="m", ls="--", lw=1, label=f"dynamic singularity at t = {track.stop.t:.3f} s"
        )
    axes[1].legend(loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=2, fontsize=8, frameon=False)
    work = axes[2]
    work.plot(track.reference[:, 0], track.reference[:, 1], color="0.6", lw=4, label=f"{track.name}: x_d, the path")
    every = traj.end_effectors  # (T, k, 3)
    tracked = every[:, track.end_effector_index]
    name = "x_E" if track.end_effector is None else track.end_effector
    work.plot(tracked[:, 0], tracked[:, 1], color="tab:blue", lw=1, label=f"{name}, as tracked")
    work.plot(*tracked[0], "k*", ms=9, label="start")
    others = [e for e in range(every.shape[1]) if e != track.end_effector_index]
    for k, e in enumerate(others):
        other = every[:, e]
        label = ("held" if track.held else "free") + " end effector" + ("s" if len(others) > 1 else "")
        work.plot(other[:, 0], other[:, 1], color="tab:orange", lw=1, label=label if k == 0 else None)
    work.set_aspect("equal", adjustable="datalim")
    work.set(xlabel="x [m]", ylabel="y [m]", title="the workspace: the path against the end effector")
    work.legend(loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=2, fontsize=8, frameon=False)
    _save(fig, path)


def figure_search(res: StageResults, path: Path) -> None:
    """|ζ| against ζ evaluations for both search methods."""
    fig, ax = plt.subplots(figsize=(6, 4), gridspec_kw={**MARGINS, "left": 0.16})
    assert res.search is not None
    for r in (res.search.result, res.search.alternative):
        if r is not None:
            z = np.maximum(np.abs(r.iterates.zeta), 1e-18)
            ax.semilogy(r.iterates.evaluations, z, "o-", ms=3, label=f"{r.method} ({r.nfev} evals)")
    ax.axhline(res.spec.search.tolerance, color="k", ls=":", label="tolerance")
    ax.set(xlabel="ζ evaluations", ylabel="|ζ| [rad]", title="Loop search")
    ax.legend(loc="upper right")
    _save(fig, path)


def figure_curve(res: StageResults, path: Path) -> None:
    """The traced ζ = target set in (a, φ), coloured by clearance, over the scan's sign of ζ − target."""
    search = res.search
    assert search is not None and search.curve is not None
    curve = search.curve
    fig, ax = plt.subplots(figsize=(8, 5.5), gridspec_kw=MARGINS)
    a_grid = np.exp(curve.scan_u)
    ax.contourf(
        a_grid,
        curve.scan_phi,
        np.sign(curve.scan_zeta - curve.target).T,
        levels=[-1.5, 0, 1.5],
        colors=["#dde6f5", "#f5e3dd"],
        alpha=0.8,
    )
    points = curve.points
    sc = ax.scatter(
        [p.a for p in points],
        [p.phi for p in points],
        c=[p.clearance if np.isfinite(p.clearance) else np.nan for p in points],  # none: the colour map's grey
        cmap="viridis",
        plotnonfinite=True,
        s=14,
        vmin=0.0,
        edgecolors="none",
        zorder=3,
    )
    fig.colorbar(sc, ax=ax, label="clearance from det J_G = 0 [rad]")
    limits = [p for p in points if not p.within_limits]
    if limits:
        ax.scatter([p.a for p in limits], [p.phi for p in limits], marker="x", c="k", s=18, label="leaves joint limits")
    _mark_loops(ax, res, curve)
    ax.set_xscale("log")
    ax.set(
        xlabel="a [rad] (b = ab₀/a)",
        ylabel="φ [rad]",
        ylim=(-np.pi, np.pi),
        title=f"Loops with ζ = {curve.target:g} rad at area {np.pi * curve.product:.4f} rad² "
        f"(shading: sign of ζ − target on the scan)",
    )
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    _save(fig, path)


def _mark_loops(ax: Axes, res: StageResults, curve: ZetaCurve) -> None:
    """The key loops on the traced set's map, where they are of its family: the initial loop, the first root,
    the note's ellipse II and the selected loop."""
    search = res.search
    assert search is not None
    marks: list[tuple[PlaneLoop, str, str]] = [(res.initial_loop, "o", "initial loop")]
    if search.result.success:
        marks.append((search.result.loop, "s", f"first root ({search.result.method})"))
    if search.reference is not None:
        marks.append((search.reference.loop, "D", "the note's ellipse II"))
    mode = search.selection.mode if search.selection is not None else "first"
    if search.selected is not None:
        marks.append((search.selected, "*", f"selected ({mode})"))
    for loop, marker, label in marks:
        where = curve.chart_point(loop)
        if where is not None:
            selected = marker == "*"
            ax.plot(
                *where,
                marker,
                ms=12 if selected else 8,
                mfc="tab:red" if selected else "none",
                mec="tab:red" if selected else "k",
                mew=1.5,
                label=label,
                zorder=4,
            )


def figure_robustness(res: StageResults, path: Path) -> None:
    """|Δθ0| per cycle on the plant: the model's loop open loop against the corrected cycles."""
    r = res.robustness
    assert isinstance(r, RobustnessResult)
    fig, ax = plt.subplots(figsize=(7, 4.5), gridspec_kw={**MARGINS, "left": 0.13})
    floor = 1e-18
    k = np.arange(1, len(r.open_loop.theta0_change_per_cycle) + 1)
    ax.semilogy(
        k,
        np.maximum(np.abs(r.open_loop.theta0_change_per_cycle), floor),
        "o-",
        ms=3,
        label="model's loop, open loop: |Δθ0|",
    )
    c = np.arange(1, len(r.cycles) + 1)
    ax.semilogy(c, [max(abs(x.theta0_change), floor) for x in r.cycles], "s-", ms=4, label="corrected: |Δθ0|")
    ax.semilogy(
        c, [max(abs(x.attitude_error), floor) for x in r.cycles], "^--", ms=4, label="corrected: |attitude error|"
    )
    _phase_marks(ax, r.holonomic_cycles, len(r.cycles) - len(r.hold), bool(r.hold))
    ax.axhline(r.tolerance, color="k", ls=":", lw=1, label="tolerance")
    ax.set(xlabel="cycle", ylabel="[rad]", title="Repeatable motion on the plant from the measured attitude")
    ax.legend(loc="lower right", fontsize=8)
    _save(fig, path)


def _phase_marks(ax: Any, holonomic: int | None, corrected: int, held: bool) -> None:
    """Dividers after the cycle that became holonomic and after the correction's last (the hold's start)."""
    if holonomic:
        ax.axvline(holonomic + 0.5, color="0.5", ls=":", lw=1, label="holonomic, then reorientation")
    if held and corrected:
        ax.axvline(corrected + 0.5, color="0.5", ls="--", lw=1, label="held")


def figure_spatial_robustness(res: StageResults, path: Path) -> None:
    """‖r‖ per cycle on the plant (the base's rotation over each cycle): the model's loop open loop against the
    corrected and held cycles, and the attitude error ‖log R0ᵀR‖."""
    r = res.robustness
    assert isinstance(r, SpatialRobustnessResult)
    fig, ax = plt.subplots(figsize=(7, 4.5), gridspec_kw={**MARGINS, "left": 0.13})
    floor = 1e-18
    opened = np.linalg.norm(r.open_loop.rotation_per_cycle, axis=1)
    ax.semilogy(np.arange(1, len(opened) + 1), np.maximum(opened, floor), "o-", ms=3, label="model's loop, open loop")
    cycles = r.correction.cycles
    c = np.arange(1, len(cycles) + 1)
    ax.semilogy(c, [max(float(np.linalg.norm(x.rotation)), floor) for x in cycles], "s-", ms=4, label="corrected: ‖r‖")
    ax.semilogy(
        c,
        [max(float(np.linalg.norm(x.attitude_error)), floor) for x in cycles],
        "^--",
        ms=4,
        label="corrected: ‖attitude error‖",
    )
    _phase_marks(ax, r.holonomic_cycles, len(cycles) - len(r.hold), bool(r.hold))
    ax.axhline(r.tolerance, color="k", ls=":", lw=1, label="tolerance")
    ax.set(xlabel="cycle", ylabel="[rad]", title="The base brought back on the plant from the measured attitude")
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


def figure_repetitive(res: StageResults, path: Path) -> None:
    """The repetitive law against the pseudoinverse, cycle by cycle: |Δθ0|, the attitude error, the amplitude."""
    t = res.tracking
    assert t is not None and t.c_w.correction is not None
    c = t.c_w.correction
    floor = 1e-18
    fig, (ax, amp) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={**MARGINS, "bottom": 0.25, "top": 0.85})
    k = np.arange(1, len(c.cycles) + 1)
    if isinstance(t.pseudoinverse, TrackingResult) and t.pseudoinverse.cycles:
        d = np.abs(t.pseudoinverse.theta0_change_per_cycle)
        ax.semilogy(np.arange(1, len(d) + 1), np.maximum(d, floor), "o-", ms=3, label="pseudoinverse: |Δθ0|")
    ax.semilogy(k, [max(abs(x.theta0_change), floor) for x in c.cycles], "s-", ms=4, label="repetitive: |Δθ0|")
    ax.semilogy(k, [max(abs(x.attitude_error), floor) for x in c.cycles], "^--", ms=4, label="repetitive: |θ0 − θ0(0)|")
    for cycle, label in ((c.repeat_cycle, "repeats"), (c.reoriented_cycle, "attitude back")):
        if cycle is not None:
            ax.axvline(cycle + 0.5, color="0.5", ls=":", lw=1)
            ax.annotate(label, (cycle + 0.6, 0.02), xycoords=("data", "axes fraction"), fontsize=8, rotation=90)
    ax.axhline(c.tolerance, color="k", ls=":", lw=1, label="tolerance")
    ax.set(xlabel="cycle", ylabel="[rad]", title=f"C_W from the tracking start, {len(c.cycles)} cycles")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.13), ncol=2, fontsize=8, frameon=False)
    amp.plot(k, [x.parameter for x in c.cycles], "o-", ms=3)
    amp.set(
        xlabel="cycle",
        ylabel="amplitude a of the null-space shape [rad]",
        title=f"the correction (model slope {c.model_slope:.2e} rad of base turn per rad)",
    )
    fig.suptitle("Repetitive tracking: the cycle-to-cycle correction from the measured base attitude")
    _save(fig, path)


def figure_c_w(res: StageResults, path: Path) -> None:
    """Fig. 4: tracking C_W."""
    assert res.tracking is not None
    c_w = res.tracking.c_w
    assert isinstance(c_w, TrackingResult)
    _figure_tracking(c_w, f"Fig. 4 — tracking C_W ({c_w.law}), {c_w.cycles} cycles", path)


def figure_circle(res: StageResults, path: Path) -> None:
    """The circle, a closed path that is no loop's image, tracked like C_W."""
    assert res.tracking is not None and res.tracking.circle is not None
    circle = res.tracking.circle
    assert isinstance(circle, TrackingResult)
    _figure_tracking(circle, f"the circle, tracked {circle.cycles} cycles", path)


def draw_figures(res: StageResults, folder: Path, names: Iterable[str]) -> list[Path]:
    """Draw the figures named (those of :data:`~pipeline.records.figure_kinds.FIGURES` the results
    allow) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    wanted = set(names)
    written = []
    with matplotlib.rc_context({"axes.titley": TITLE_Y}):
        for kind in FIGURES:
            if kind.name in wanted and kind.ready(res):
                globals()[kind.draw](res, folder / kind.name)
                written.append(folder / kind.name)
    return written


def _joint_curve(loop: Any, t: np.ndarray) -> np.ndarray:
    """A loop's points (N, m) in the joints it moves (the first three)."""
    return loop.points(t)[:, list(getattr(loop, "joints", None) or loop.plane)[:3]]


def figure_rotation_search(res: StageResults, path: Path) -> None:
    """A spatial arm's loop search: |log R*ᵀR_net| against net rotations computed, and the initial and selected
    loops in the joints they move (a 3-D curve for three joints)."""
    search = res.search
    assert search is not None
    first, t = search.result, np.linspace(0.0, 1.0, 300)
    loops = {"initial loop": (first.initial_loop, "tab:orange")}
    if search.selected is not None:
        loops["selected"] = (search.selected, "tab:green")
    width = _joint_curve(first.initial_loop, t).shape[1]
    fig = plt.figure(figsize=(13, 5))
    ax = fig.add_subplot(1, 2, 1)
    ax.semilogy(first.iterates.evaluations, np.maximum(first.iterates.zeta, 1e-18), "o-", ms=3, label=first.method)
    ax.axhline(res.spec.search.tolerance, color="k", ls=":", label="tolerance")
    ax.set(xlabel="net rotations computed", ylabel="|log R*ᵀR_net| [rad]", title="Loop search (spatial)")
    ax.legend(loc="upper right")
    moved = getattr(first.initial_loop, "joints", None) or first.initial_loop.plane
    names = [first.joint_names[j] for j in moved]
    curve_ax = fig.add_subplot(1, 2, 2, projection="3d" if width == 3 else None)
    for label, (loop, color) in loops.items():
        pts = _joint_curve(loop, t)
        curve_ax.plot(*pts.T, color=color, lw=1.6, label=label)
        curve_ax.plot(*pts[0], "k*", ms=8)
    labels = {"xlabel": f"{names[0]} [rad]", "ylabel": f"{names[1]} [rad]"}
    if width == 3:
        labels["zlabel"] = f"{names[2]} [rad]"
    curve_ax.set(**labels)
    curve_ax.set_title("the loops in joint space (★ the start)", pad=18)
    curve_ax.legend(loc="lower left", fontsize=8)
    _save(fig, path)


def figure_spatial_cycles(res: StageResults, path: Path) -> None:
    """A spatial arm's simulated cycles: each loop's tool path in 3-D, and the base's rotation angle per cycle."""
    sim = res.simulation
    assert sim is not None
    fig = plt.figure(figsize=(13, 5.5))
    fig.subplots_adjust(wspace=0.35)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    angles = fig.add_subplot(1, 2, 2)
    for k, run in enumerate(sim.runs):
        ee = run.trajectory.end_effector
        color = f"C{k}"
        ax.plot(*ee.T, lw=0.8, color=color, label=f"{run.name}: drift {run.ee_drift_per_cycle:.1e} m/cycle")
        ax.plot(*ee[0], "k*", ms=8)
        cycles = np.arange(1, run.cycles + 1)
        label = f"{run.name}: {run.rotation_drift_per_cycle:.4e} rad"
        angles.plot(cycles, run.angle_per_cycle, "o-", ms=4, color=color, label=label)
    ax.set(xlabel="x_E [m]", ylabel="y_E [m]", zlabel="z_E [m]")
    ax.set_title("the tool over the cycles (★ the start)", pad=24)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), fontsize=8, frameon=False)
    top = max(float(np.max(run.angle_per_cycle)) for run in sim.runs)
    angles.set_ylim(0.0, 1.25 * top if top > 0 else 1.0)  # from zero: a rotation reads against none
    angles.set(xlabel="cycle", ylabel="|log R(kT)ᵀR((k+1)T)| [rad]", title="the base's rotation per cycle")
    angles.legend(loc="upper right")
    fig.suptitle(f"Cycle simulation of a spatial arm, {sim.cycles} cycles")
    _save(fig, path)


def figure_spatial_tracking(res: StageResults, path: Path) -> None:
    """Tracking in 3-D: each path x_d against the tool as tracked, and per cycle the joints' drift and the base's
    rotation."""
    assert res.tracking is not None
    runs = [t for t in res.tracking.runs if isinstance(t, SpatialTrackingResult)]
    fig = plt.figure(figsize=(13, 6.2))
    fig.subplots_adjust(wspace=0.35, bottom=0.2)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    drift = fig.add_subplot(1, 2, 2)
    floor = 1e-18
    for k, t in enumerate(runs):
        color = f"C{k}"
        ax.plot(*t.reference.T, color="0.6", lw=4, alpha=0.5)
        tool = t.trajectory.end_effector_path(t.end_effector_index)
        ax.plot(*tool.T, lw=0.8, color=color, label=f"{t.name} ({t.law}): max error {t.max_tracking_error:.1e} m")
        ax.plot(*tool[0], "k*", ms=8)
        if not t.cycles:
            continue
        cycles = np.arange(1, t.cycles + 1)
        drift.semilogy(
            cycles, np.maximum(t.joint_drift_per_cycle, floor), "o-", ms=4, color=color, label=f"{t.name}: joints"
        )
        rotation = np.linalg.norm(t.rotation_per_cycle, axis=1)
        drift.semilogy(cycles, np.maximum(rotation, floor), "^--", ms=4, color=color, label=f"{t.name}: base")
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
    ax.set_title("x_d (grey) and the tool as tracked (★ the start)", pad=24)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), fontsize=8, frameon=False)
    drift.set(
        xlabel="cycle",
        ylabel="[rad]",
        title="per cycle: max |θ_k+1 − θ_k| (joints) and |log R_kᵀR_k+1| (base)",
    )
    drift.legend(loc="best", fontsize=8)
    fig.suptitle(f"Workspace tracking of a spatial arm, task: {runs[0].task}")
    _save(fig, path)
