"""A finished sweep's records: figures, report.md, sweep.mcap and sweep.rrd, from its table.

Drawing and writing only: every number comes from ``sweep.parquet`` (and, for the atlas, from
:func:`pipeline.sweep.atlas.atlases_with_lines`, which computes the F = 0 and det J_G = 0 lines).

- An atlas sweep (:mod:`pipeline.sweep.atlas`): ``figures/atlas.png``, the grid of starts
  coloured by the clearance of the loop found there, over F = 0 and det J_G = 0 (a panel per area
  where ``loop.area`` is swept too, on one colour scale).
- Any sweep: ``figures/distributions.png``, histograms of the headline numbers, one colour per
  value of the swept keys that are not seeds (a Monte Carlo over ``plant.seed`` at 1 %, 5 %, 10 %).
- ``sweep.mcap``: every row as a JSON message on ``/sweep/rows`` (log time: the sweep's start plus
  1 ms per task, so a player steps through the tasks), the atlas as a ``foxglove.CompressedImage``
  on ``/sweep/atlas``, the spec and the table as attachments, and the sweep's metadata.
- ``sweep.rrd``: the atlas as an image with its lines (image pixels: θ_p to the right, θ_q up) and
  a legend with its colour scale, static (every timeline shows it); each headline number as points
  over the first swept number (x: its value, y: the headline), and against the task index (timeline
  ``task``); a blueprint that opens on the atlas (or, without one, on the headlines).
"""

from __future__ import annotations

import base64
import json
import math
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pyarrow.parquet as pq

from ..run.spec import Spec
from .atlas import BELOW, FAILED, LABELS, NO_LOOP, SAFE, UNSAFE, Atlas, atlases_with_lines
from .table import TABLE

#: the numbers a sweep's distributions show, where its rows have them; signed ones as magnitudes
HEADLINES = (
    ("loop_search.converged.clearance", "clearance of the selected loop [rad]"),
    ("simulation.converged.theta0_drift_per_cycle", "|Δθ0| per cycle of the converged loop [rad]"),
    ("robustness.open_loop.theta0_drift_per_cycle", "open-loop |Δθ0| per cycle on the plant [rad]"),
    ("simulation.converged.rotation_drift_per_cycle", "‖r‖ per cycle of the converged loop [rad]"),
    ("robustness.open_loop.rotation_drift_per_cycle", "open-loop ‖r‖ per cycle on the plant [rad]"),
    ("robustness.corrected.cycles", "cycles until the correction holds the base's turn within tolerance"),
    ("robustness.corrected.final_rotation", "‖r‖ of the last corrected cycle [rad]"),
    ("robustness.corrected.hold_drift", "largest |Δθ0| of the held cycles [rad]"),
    ("robustness.corrected.final_attitude_error", "|final attitude error| [rad]"),
)
SIGNED = ("drift_per_cycle", "attitude_error", "hold_drift")


def headline_values(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    """A headline number of the complete rows that have it (magnitudes for the signed ones)."""
    v = np.array([r[key] for r in rows if r["status"] == "complete" and r.get(key) is not None], float)
    return np.abs(v) if key.endswith(SIGNED) else v


COLOURS = {NO_LOOP: (0.85, 0.85, 0.85), UNSAFE: (0.55, 0.2, 0.2), FAILED: (0.1, 0.1, 0.1)}


def top_clearance(atlases: list[Atlas]) -> float:
    """The largest clearance [rad] of the atlases' loops (the top of their shared colour scale); 0 without loops."""
    found = [a.clearance[(a.kind == SAFE) | (a.kind == BELOW)] for a in atlases]
    values = np.concatenate(found) if found else np.zeros(0)
    return float(np.nanmax(values)) if values.size else 0.0


def atlas_rgb(atlas: Atlas, top: float | None = None) -> np.ndarray:
    """(Q, P, 3) floats in [0, 1]: viridis by clearance (0 to ``top`` rad, default the atlas's largest)
    where a loop was found, fixed colours elsewhere; row 0 is the lowest θ_q."""
    from matplotlib import colormaps

    rgb = np.ones(atlas.kind.shape + (3,))
    found = (atlas.kind == SAFE) | (atlas.kind == BELOW)
    top = (top_clearance([atlas]) or 1.0) if top is None else (top or 1.0)
    if np.any(found):
        value = np.where(np.isnan(atlas.clearance) & (atlas.kind == SAFE), top, atlas.clearance)  # no singular set
        rgb[found] = colormaps["viridis"](value[found] / max(top, 1e-12))[:, :3]
    for kind, colour in COLOURS.items():
        rgb[atlas.kind == kind] = colour
    return rgb


def _atlas_panel(ax: Any, atlas: Atlas, top: float) -> None:
    """One atlas on ``ax``: the image on the shared colour scale, the loops below the margin marked, the lines."""
    p, q = atlas.plane
    step_p = atlas.axis_p[1] - atlas.axis_p[0] if len(atlas.axis_p) > 1 else 0.1
    step_q = atlas.axis_q[1] - atlas.axis_q[0] if len(atlas.axis_q) > 1 else 0.1
    extent = (
        atlas.axis_p[0] - step_p / 2,
        atlas.axis_p[-1] + step_p / 2,
        atlas.axis_q[0] - step_q / 2,
        atlas.axis_q[-1] + step_q / 2,
    )
    ax.imshow(atlas_rgb(atlas, top), origin="lower", extent=extent, interpolation="nearest", aspect="equal")
    below = atlas.kind == BELOW  # loops that do not keep the margin: marked apart on their colour
    if np.any(below):
        jj, ii = np.nonzero(below)
        size = 4.0 * min(1.0, 64 / max(len(atlas.axis_p), len(atlas.axis_q))) ** 2  # a dot per cell at any grid
        ax.scatter(atlas.axis_p[ii], atlas.axis_q[jj], s=size, c="white", marker=".", linewidths=0, zorder=2)
    # the line styles of Fig. 2 (figures/fig2_curvature_map.png)
    for k, line in enumerate(atlas.curvature_zero):
        ax.plot(line[:, 0], line[:, 1], "k-", lw=1.2, label="F = 0" if k == 0 else None)
    for k, line in enumerate(atlas.singular_set):
        ax.plot(line[:, 0], line[:, 1], "m--", lw=1.2, label="det J_G = 0" if k == 0 else None)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel(f"start θ{p + 1} [rad]")
    ax.set_ylabel(f"start θ{q + 1} [rad]")


def _atlas_figure(spec: Spec, atlases: list[Atlas], path: Path) -> None:
    """figures/atlas.png: the atlas, or a panel per area on one colour scale."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    count = len(atlases)
    columns = min(count, 3)
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(8.8 if count == 1 else 4.6 * columns + 1.2, 6.8 if count == 1 else 4.4 * rows + 1.8),
        squeeze=False,
    )
    if count == 1:
        fig.subplots_adjust(left=0.1, right=0.88, bottom=0.2, top=0.93)
    else:
        bottom = 0.22 if rows == 1 else 0.14
        fig.subplots_adjust(left=0.06, right=0.9, bottom=bottom, top=0.88, wspace=0.3, hspace=0.35)
    top = top_clearance(atlases)
    for ax, atlas in zip(axes.flat, atlases):
        _atlas_panel(ax, atlas, top)
        if count > 1:
            numbers = atlas.counts()
            ax.set_title(f"{atlas.label}: {numbers[LABELS[SAFE]]} safe, {numbers[LABELS[BELOW]]} below", fontsize=9)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    first = atlases[0]
    margin = spec.search.min_clearance
    if count == 1:
        area = f"{first.area:.4g} rad²" if first.area is not None else "the spec's area"
        axes[0, 0].set_title(f"{spec.name}: holonomic loops of area {area}, clearance ≥ {margin:g} rad")
    else:
        fig.suptitle(f"{spec.name}: holonomic loops of {count} areas, clearance ≥ {margin:g} rad (one colour scale)")
    mappable = plt.cm.ScalarMappable(Normalize(0, top or 1.0), "viridis")
    fraction = 0.046 if count == 1 else 0.02
    fig.colorbar(
        mappable, ax=list(axes.flat), fraction=fraction, pad=0.03, label="clearance of the selected loop [rad]"
    )
    _atlas_legend(fig, axes[0, 0], atlases)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _atlas_legend(fig: Any, first_panel: Any, atlases: list[Atlas]) -> None:
    """The atlas's legend under its panels: what each colour says (with the counts of a single atlas)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    count = len(atlases)
    alone = atlases[0].counts() if count == 1 else None

    def said(kind: int, extra: str = "") -> str:
        number = f"{alone[LABELS[kind]]}; " if alone is not None else ""
        inside = f"{number}{extra}".rstrip("; ")
        return f"{LABELS[kind]} ({inside})" if inside else LABELS[kind]

    failed = sum(a.counts()[LABELS[FAILED]] for a in atlases)
    handles = [Patch(color=COLOURS[k], label=said(k)) for k in (NO_LOOP, UNSAFE, FAILED) if k != FAILED or failed]
    handles.append(Patch(color=plt.cm.viridis(1.0), label=said(SAFE, "colour: its clearance")))
    handles.append(Patch(facecolor=plt.cm.viridis(0.3), hatch="..", edgecolor="white", label=said(BELOW, "dotted")))
    lines, labels = first_panel.get_legend_handles_labels()
    fig.legend(
        [*handles, *lines],
        [str(h.get_label()) for h in handles] + labels,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.01),
        ncol=2 if count == 1 else 4,
        fontsize=8,
        frameon=False,
    )


def _groups(spec: Spec, rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Rows grouped by the swept values that are not seeds (one group when there are none)."""
    assert spec.sweep is not None
    keys = [k for v in spec.sweep.varies for k in v.keys if not k.endswith("seed") and k != "start.theta"]
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        label = ", ".join(f"{k} = {row.get(k)!r}" for k in keys) if keys else "all tasks"
        groups.setdefault(label, []).append(row)
    return groups


def _distributions_figure(spec: Spec, rows: list[dict[str, Any]], path: Path) -> bool:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator, MaxNLocator, NullFormatter

    # a failed task's numbers are not its result; a number that is the same in every task shows nothing
    present = [(k, label) for k, label in HEADLINES if len(set(headline_values(rows, k).tolist())) > 1]
    if not present:
        return False
    groups = _groups(spec, rows)
    fig, axes = plt.subplots(1, len(present), figsize=(4.6 * len(present), 4.0), squeeze=False)
    width = fig.get_figwidth()  # margins in inches: the y label and the ticks fit at any number of panels
    fig.subplots_adjust(left=0.8 / width, right=1 - 0.2 / width, bottom=0.3, top=0.86, wspace=0.3)
    for ax, (key, label) in zip(axes[0], present):
        every = headline_values(rows, key)
        logged = key.endswith(SIGNED) and np.all(every > 0)
        if np.all(every == np.round(every)):  # counts: the groups' bars side by side at each value
            data = {g: headline_values(rs, key) for g, rs in groups.items()}
            data = {g: v for g, v in data.items() if v.size}
            ax.hist(list(data.values()), bins=np.arange(every.min() - 0.5, every.max() + 1.5), label=list(data))
            ax.set_xticks(np.arange(every.min(), every.max() + 1))
            ax.set_xlabel(label)
            ax.set_ylabel("tasks")
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            continue
        if logged:
            bins: Any = np.geomspace(every.min(), every.max() * 1.0001, 25)
        else:
            bins = np.linspace(every.min(), every.max(), 25)
        for g, rs in groups.items():
            v = headline_values(rs, key)
            if v.size:
                ax.hist(v, bins=bins, alpha=0.6, label=f"{g} ({v.size} of {len(rs)} tasks have it)")
        if logged:
            ax.set_xscale("log")
            if np.log10(every.max() / every.min()) < 1.5:  # few decades: ticks at 1, 2 and 5 of each
                ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
                ax.xaxis.set_major_formatter(
                    LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(np.inf, np.inf))
                )
            ax.xaxis.set_minor_formatter(NullFormatter())  # the minor ticks' labels would overlap
        ax.set_xlabel(label)
        ax.set_ylabel("tasks")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # tasks are counted, not measured
    axes[0][0].legend(loc="upper center", bbox_to_anchor=(0.5 * len(present), -0.2), fontsize=8, frameon=False)
    shown = sum(len(rs) for rs in groups.values())
    counts = ", ".join(f"{n} {k}" for k, n in outcome_counts(rows).items() if n)
    title = f"{spec.name}: {shown} tasks" + (f" ({counts})" if counts else "")
    # wrapped to the figure's width (about 11 characters an inch at the title's size): never cut off
    fig.suptitle(textwrap.fill(title, width=int(11 * fig.get_figwidth())))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


#: ``loop_search.outcome`` in the words of the sweep report
OUTCOME_WORDS = {
    "safe": "safe: a loop keeps the minimum clearance",
    "below_margin": "below the margin: the clearest loop keeps less",
    "no_root": "no root: no loop reaches the target ζ",
    "singular": "singular: every loop at the target meets the singular set or a limit",
}


def outcome_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many complete rows ended each search outcome (rows without a search are left out)."""
    counts = dict.fromkeys(OUTCOME_WORDS, 0)
    for r in rows:
        if r["status"] == "complete" and r.get("loop_search.outcome") in counts:
            counts[r["loop_search.outcome"]] += 1
    return counts


def _report(spec: Spec, rows: list[dict[str, Any]], atlases: list[Atlas], figures: list[Path], *, path: Path) -> None:
    failed = [r for r in rows if r["status"] == "failed"]
    assert spec.sweep is not None
    lines = [
        f"# Sweep: {spec.name}",
        "",
        spec.experiment.description,
        "",
        f"{len(rows)} tasks, stages {', '.join(spec.sweep.stages)}; {len(rows) - len(failed)} complete, "
        f"{len(failed)} failed (an error). The table is `sweep.parquet` (one row per task; columns as "
        "results.json's keys).",
        "",
        "| swept key | values |",
        "|---|---|",
    ]
    for vary in spec.sweep.varies:
        shown = ", ".join(repr(v) for v in vary.values[:4]) + (", …" if len(vary.values) > 4 else "")
        lines.append(f"| {' and '.join(vary.keys)} | {len(vary.values)} values: {shown} |")
    outcomes = outcome_counts(rows)
    if any(outcomes.values()):
        lines += ["", "## What the searches found", "", "| outcome | tasks |", "|---|---|"]
        lines += [f"| {OUTCOME_WORDS[k]} | {n} |" for k, n in outcomes.items()]
    for atlas in atlases:
        lines += ["", f"## Atlas{', ' + atlas.label if atlas.label else ''}", "", "| cells | count |", "|---|---|"]
        lines += [f"| {label} | {n} |" for label, n in atlas.counts().items()]
    for label, rs in _groups(spec, rows).items():
        stats = []
        for key, name in HEADLINES:
            v = headline_values(rs, key)
            if v.size:
                cell = name.replace("|", "\\|")
                stats.append(f"| {cell} | {np.median(v):.3g} | {v.min():.3g} | {v.max():.3g} | {v.size} |")
        if stats:
            lines += ["", f"## {label}", "", "| number | median | min | max | tasks |", "|---|---|---|---|---|"] + stats
    if failed:
        reasons: dict[str, int] = {}
        for r in failed:
            reason = (r.get("error") or "(no message)").replace("|", "\\|").replace("\n", " ")
            reasons[reason] = reasons.get(reason, 0) + 1
        lines += ["", "## Failed tasks (errors)", "", "| error | tasks |", "|---|---|"]
        lines += [f"| {reason} | {n} |" for reason, n in sorted(reasons.items(), key=lambda x: -x[1])]
    lines += [""] + [f"![{f.stem}](figures/{f.name})" for f in figures] + [""]
    path.write_text("\n".join(lines))


ROWS_AT_ONCE = 1024  #: rows of the table turned into Python objects at a time for sweep.mcap
#: the columns the figures, the report and sweep.rrd read (beside the swept keys): not the traced sets' JSON
SUMMARY = ("task", "status", "error", "loop_search.outcome", "loop_search.area", "loop_search.converged.clearance")


def summary_rows(spec: Spec, table_path: Path) -> list[dict[str, Any]]:
    """The rows of ``sweep.parquet`` with the columns the records draw from (the swept keys, the outcome,
    the headline numbers), not the whole table: a 256 × 256 atlas's traced sets are GBs as objects."""
    assert spec.sweep is not None
    names = pq.read_schema(table_path).names
    keys = [k for v in spec.sweep.varies for k in v.keys]
    swept = {c for k in keys for c in names if c == k or c.startswith(k + ".")}
    wanted = set(SUMMARY) | {key for key, _ in HEADLINES} | swept
    return pq.read_table(table_path, columns=[c for c in names if c in wanted]).to_pylist()


def _rows_json(rows: list[dict[str, Any]]) -> list[bytes]:
    """Each row as a JSON document: orjson's, in a sixth of json's time (its numbers are finite: a task
    whose results hold one that is not is a failed row, :func:`pipeline.sweep.task.finite_row`)."""
    return [orjson.dumps(r, default=str) for r in rows]


def _write_mcap(spec: Spec, sweep_id: str, table_path: Path, atlas_png: Path | None, *, path: Path) -> None:
    from mcap.writer import Writer

    start = time.time_ns()
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="pipeline sweep")
        row_schema = writer.register_schema("pipeline.SweepRow", "jsonschema", json.dumps({"type": "object"}).encode())
        rows_channel = writer.register_channel("/sweep/rows", "json", row_schema)
        k = 0
        table = pq.ParquetFile(table_path)
        for batch in table.iter_batches(batch_size=ROWS_AT_ONCE):  # a few rows at a time: bounded memory
            for data in _rows_json(batch.to_pylist()):
                writer.add_message(rows_channel, log_time=start + k * 1_000_000, data=data, publish_time=start)
                k += 1
        if atlas_png is not None:
            image_schema = writer.register_schema(
                "foxglove.CompressedImage",
                "jsonschema",
                json.dumps(
                    {
                        "type": "object",
                        "properties": {
                            "timestamp": {"type": "object"},
                            "frame_id": {"type": "string"},
                            "data": {"type": "string", "contentEncoding": "base64"},
                            "format": {"type": "string"},
                        },
                    }
                ).encode(),
            )
            channel = writer.register_channel("/sweep/atlas", "json", image_schema)
            end = start + table.metadata.num_rows * 1_000_000
            message = {
                "timestamp": {"sec": end // 1_000_000_000, "nsec": end % 1_000_000_000},
                "frame_id": "atlas",
                "data": base64.b64encode(atlas_png.read_bytes()).decode(),
                "format": "png",
            }
            writer.add_message(channel, log_time=end, data=json.dumps(message).encode(), publish_time=end)
        writer.add_metadata(
            "sweep", {"sweep_id": sweep_id, "experiment": spec.name, "tasks": str(table.metadata.num_rows)}
        )
        writer.add_attachment(start, start, "spec.toml", "application/toml", spec.as_run().encode())
        writer.finish()


def swept_number(spec: Spec) -> str | None:
    """The column of the first swept key that takes numbers (an element of a vector for a vector range),
    the x of the headline plots; None when no swept key is a number."""
    assert spec.sweep is not None
    for vary in spec.sweep.varies:
        first = vary.values[0] if vary.values else None
        if isinstance(first, tuple):
            moving = [k for k, axis in enumerate(vary.axes or ()) if len(axis) > 1] or [0]
            return f"{vary.keys[0]}.{moving[0]}"
        if isinstance(first, int | float) and not isinstance(first, bool):
            return vary.keys[0]
    return None


def _write_rrd(spec: Spec, sweep_id: str, rows: list[dict[str, Any]], atlases: list[Atlas], *, path: Path) -> None:
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("pipeline", recording_id=sweep_id)
    rec.save(str(path))
    top = top_clearance(atlases)
    for atlas in atlases:
        log_atlas(rec, atlas, static=True, top=top)
    x_key = swept_number(spec)
    shown = []
    for key, label in HEADLINES:
        have = [r for r in rows if r.get(key) is not None]
        if not have:
            continue
        shown.append((key, label))
        # a point per task that has the number: tasks are no continuum, and one without it is no zero
        rec.log(f"tasks/{key.replace('.', '/')}", rr.SeriesPoints(names=label, marker_sizes=4.0), static=True)
        for r in have:
            rec.set_time("task", sequence=int(r["task"]))
            rec.log(f"tasks/{key.replace('.', '/')}", rr.Scalars(float(r[key])))
        if x_key is not None:
            xy = np.array([[float(r[x_key]), float(r[key])] for r in have if r.get(x_key) is not None])
            if len(xy):
                span = np.ptp(xy, axis=0)
                radius = 0.004 * float(max(span.max(), 1e-12))
                rec.log(f"over/{key.replace('.', '/')}", rr.Points2D(xy * [1, -1], radii=radius), static=True)
    views: list[Any] = [atlas_view(atlas) for atlas in atlases]
    tasks = spec.sweep.count if spec.sweep is not None else len(rows)
    every = rrb.TimeAxis(  # every task on the x axis, those without the number too (they are tasks)
        view_range=rr.encodings.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seq=-1), end=rrb.TimeRangeBoundary.absolute(seq=tasks)
        )
    )
    plots = [
        rrb.TimeSeriesView(origin=f"/tasks/{k.replace('.', '/')}", name=f"{label} by task", axis_x=every)
        for k, label in shown
    ]
    if x_key is not None and not atlases:
        over = [
            rrb.Spatial2DView(origin=f"/over/{k.replace('.', '/')}", name=f"{label} (y, down) over {x_key} (x)")
            for k, label in shown
        ]
        views.append(rrb.Grid(*over, name=f"over {x_key}"))
    if plots:
        views.append(rrb.Grid(*plots, name="by task"))
    if views:
        rec.send_blueprint(
            rrb.Blueprint(rrb.Tabs(*views), rrb.TimePanel(timeline="task", state="collapsed"), collapse_panels=True)
        )
    rec.flush()
    rec.disconnect()


def atlas_path(atlas: Atlas) -> str:
    """The atlas's entity path: ``atlas``, or ``atlas/area_0.5`` for a layer of several."""
    return f"atlas/{atlas.slug}" if atlas.slug else "atlas"


def atlas_view(atlas: Atlas) -> Any:
    """The atlas's tab: the image with its lines, and its legend."""
    import rerun.blueprint as rrb

    root = "/" + atlas_path(atlas)
    return rrb.Horizontal(
        rrb.Spatial2DView(origin=root, contents=[f"{root}/**", f"- {root}/legend"], name=atlas.label or "atlas"),
        rrb.TextDocumentView(origin=f"{root}/legend", name="what the colours say"),
        column_shares=[3, 1],
        name=f"atlas, {atlas.label}" if atlas.label else "atlas",
    )


def log_atlas(rec: Any, atlas: Atlas, static: bool = False, top: float | None = None) -> None:
    """The atlas as an image (θ_q up) with its F = 0 and det J_G = 0 lines in pixel coordinates, and a legend
    (``static``: on every timeline, as the file has it; live, it is sent again on ``tasks_done``); colours
    from 0 to ``top`` rad of clearance (default: the atlas's largest)."""
    import rerun as rr

    root = atlas_path(atlas)
    top = top_clearance([atlas]) if top is None else top
    rgb = (255 * atlas_rgb(atlas, top)[::-1]).astype(np.uint8)  # image row 0 at the top: the highest θ_q
    rec.log(f"{root}/clearance", rr.Image(rgb), static=static)
    p, q = (i + 1 for i in atlas.plane)
    legend = (
        f"**The loop atlas**{', ' + atlas.label if atlas.label else ''}: one cell per start (θ{p} from "
        f"{atlas.axis_p[0]:.3f} to {atlas.axis_p[-1]:.3f} rad, "
        f"left to right; θ{q} from {atlas.axis_q[0]:.3f} to {atlas.axis_q[-1]:.3f} rad, bottom to top).\n\n"
        f"- viridis, dark to yellow: the clearance of the loop found there, 0 to {top:.3g} rad\n"
        "- light grey: no loop reaches the target ζ\n"
        "- dark red: every loop at the target meets a singularity or a limit\n"
        "- black: the task failed (an error, not an answer)\n"
        "- white lines: F = 0; black lines: det J_G = 0"
    )
    rec.log(f"{root}/legend", rr.TextDocument(legend, media_type=rr.MediaType.MARKDOWN), static=True)
    step_p = (atlas.axis_p[-1] - atlas.axis_p[0]) / max(len(atlas.axis_p) - 1, 1)
    step_q = (atlas.axis_q[-1] - atlas.axis_q[0]) / max(len(atlas.axis_q) - 1, 1)

    def pixels(line: np.ndarray) -> np.ndarray:
        x = (line[:, 0] - atlas.axis_p[0]) / (step_p or 1.0) + 0.5
        y = len(atlas.axis_q) - 0.5 - (line[:, 1] - atlas.axis_q[0]) / (step_q or 1.0)
        return np.stack([x, y], -1)

    for name, lines, colour in (
        ("curvature_zero", atlas.curvature_zero, (255, 255, 255)),
        ("singular_set", atlas.singular_set, (0, 0, 0)),
    ):
        if lines:
            rec.log(
                f"{root}/{name}",
                rr.LineStrips2D([pixels(x) for x in lines], colors=colour, radii=max(0.08, len(atlas.axis_p) / 250)),
                static=True,
            )


def write_sweep_records(spec: Spec, sweep_dir: Path, sweep_id: str, rrd: bool = True) -> list[Path]:
    """Figures, report.md, sweep.mcap and sweep.rrd of a finished sweep (from its sweep.parquet); the
    figures' paths."""
    table_path = sweep_dir / TABLE
    rows = summary_rows(spec, table_path)
    atlases = atlases_with_lines(spec, rows)
    folder = sweep_dir / "figures"
    folder.mkdir(exist_ok=True)
    figures = []
    atlas_png = None
    if atlases:
        atlas_png = folder / "atlas.png"
        _atlas_figure(spec, atlases, atlas_png)
        figures.append(atlas_png)
    if _distributions_figure(spec, rows, folder / "distributions.png"):
        figures.append(folder / "distributions.png")
    _report(spec, rows, atlases, figures, path=sweep_dir / "report.md")
    _write_mcap(spec, sweep_id, table_path, atlas_png, path=sweep_dir / "sweep.mcap")
    if rrd:
        _write_rrd(spec, sweep_id, rows, atlases, path=sweep_dir / "sweep.rrd")
    return figures
