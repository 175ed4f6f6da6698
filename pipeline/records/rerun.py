"""run.rrd and live streams: the run in Rerun's own terms.

- each moving stage (entity ``simulation_initial``, ``simulation_converged``, ``tracking_C_W``,
  ``tracking_circle``, ``robustness_*``) gets the URDF's visual geometry (``rerun.urdf.UrdfTree``
  with a frame prefix per stage), animated by the base pose and the joint transforms of its
  trajectory, in a 3D view of its own (one tab per stage); its pose at t = 0 is logged too, so a
  stage not yet started shows its start configuration; its end-effector trace grows with time
  (and the tracked path is drawn beside it; further end effectors' traces as
  ``<stage>/end_effector_<k>_path``, k = 2, 3, …);
- ``series/<stage>/angles`` (θ0, θ_i [rad]), ``series/<stage>/end_effector`` (x, y [m]),
  ``series/<stage>/momentum`` (|p| [kg·m/s], L [kg·m²/s]), ``series/<stage>/tracking_error``
  [m] and ``series/<stage>/per_cycle/theta0_change`` (Δθ0 of each cycle [rad], at its end; a
  quantity far from 1 is recorded in 10⁻³ᵏ of its unit, the power in its name: the viewer prints
  plain decimals):
  one plot per unit, each line named;
- ``maps``, ``loop_search``: the loop-search tab (:mod:`pipeline.records.loop_search_tab`): F over
  the joint plane as an image (θ_p to the right, θ_q up: the note's orientation), whole and zoomed
  on the key loops, its legend, and each search's convergence against its own iterations;
- ``events``: a ``TextLog`` at each notable event (a stage starts, a dynamic singularity stops a
  motion, the search's outcome, the selected loop);
- a blueprint that lays these out.

Timeline ``time`` (seconds): stages follow one another as in the MCAP file. Bulk data goes
through ``send_columns``. Sinks: ``save`` (a file), ``connect`` (gRPC to a viewer or
``rerun --serve-grpc``, and the file), ``spawn`` (a local viewer, and the file).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import singledispatchmethod
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.urdf as rru

from ..errors import PipelineError
from ..results.trajectory import Trajectory
from .base import (
    EventRecord,
    LoopCurves,
    MapRecord,
    MotionRecord,
    Record,
    RecordingContext,
    ResultsRecord,
    SearchRecord,
    SummaryRecord,
)
from .loop_search_tab import LoopSearchTab
from .sinks import FLUSH_TIMEOUT, close_stream, flush_stream, open_stream, write_failure
from .visuals import child_offsets, urdf_visuals

TRACE_SNAPSHOTS = 100  #: how many times a stage's end-effector trace is drawn again as it grows
MAX_PLOTS = 3  #: time-series plots per stage tab (each readable at 1600 × 1000)
#: matplotlib's tab10, the figures' line colours: θ0, θ1, … get the same colour in run.rrd as in the PNGs
TAB10 = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
_LEVELS = {"Info": rr.TextLogLevel.INFO, "Warning": rr.TextLogLevel.WARN, "Error": rr.TextLogLevel.ERROR}


Point = tuple[float, float, float]
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def engineering(values: np.ndarray) -> tuple[float, str]:
    """(factor, label) that bring ``values`` to a few units: 10^(−3k) for the largest |value| outside
    [10⁻³, 10⁴), and its label "10⁻¹² " to put before the unit (the viewer's axes print plain decimals, so a
    series of 10⁻¹⁵ rad would read "0.000 000 000 000 001")."""
    finite = np.abs(np.asarray(values, float))
    finite = finite[np.isfinite(finite)]
    peak = float(finite.max()) if finite.size else 0.0
    if peak == 0.0 or 1e-3 <= peak < 1e4:
        return 1.0, ""
    exponent = 3 * int(np.floor(np.log10(peak) / 3))
    return 10.0 ** (-exponent), f"10{str(exponent).translate(_SUPERSCRIPT)} "


def _eye_above(points: np.ndarray) -> tuple[Point, Point, Point]:
    """An eye on the +z axis over the motion's extent (points (..., 3) [m]: the base and the end effectors
    over time), far enough up for all of it to fill the view, the point below it that it looks at, and the
    view's up (+y)."""
    xy = points.reshape(-1, 3)[:, :2]
    low, high = xy.min(axis=0), xy.max(axis=0)
    center = (low + high) / 2
    reach = float(np.max(high - low)) + 1.0  # m, with a margin for the bodies' own size (a base plate)
    return (float(center[0]), float(center[1]), 1.8 * reach), (float(center[0]), float(center[1]), 0.0), (0, 1, 0)


def _eye_oblique(points: np.ndarray) -> tuple[Point, Point, Point]:
    """An eye above and to the side of a motion in space (points (..., 3) [m]), looking at its centre, far
    enough off for all of it to fill the view, +z up."""
    xyz = points.reshape(-1, 3)
    low, high = xyz.min(axis=0), xyz.max(axis=0)
    center = (low + high) / 2
    reach = float(np.max(high - low)) + 1.0
    eye = center + reach * np.array([1.2, -1.2, 0.9])
    return tuple(float(x) for x in eye), tuple(float(x) for x in center), (0, 0, 1)  # type: ignore[return-value]


class RerunRecorder:
    """run.rrd and live streams; implements :class:`~pipeline.records.base.Recorder`."""

    def __init__(
        self,
        run_id: str,
        mode: str,
        rrd_path: Path | None,
        url: str | None,
        *,
        urdf: Path,
        joint_names: Sequence[str],
        flush_timeout: float = FLUSH_TIMEOUT,
        tree: tuple[Sequence[str], Sequence[int], Sequence[int]] | None = None,
    ) -> None:
        """``flush_timeout``: the seconds a flush may wait for the stream to drain, once per recording
        (a stream that did not drain once is not waited for again)."""
        self.rec = open_stream("pipeline", run_id, mode, url, rrd=rrd_path)
        self.urdf, self.rrd_path = urdf, rrd_path
        self.flush_timeout = flush_timeout
        self.stuck = False  #: a flush timed out: the stream is closed without waiting again
        self.joint_names = list(joint_names)
        #: (body names, their parents, the end effectors' bodies): a spatial arm's skeleton is drawn from it
        self.tree = tree
        self.stages: list[str] = []
        #: per stage, the plots beyond angles, end effector and momentum that its data fill (no empty views)
        self.extra_plots: dict[str, list[tuple[str, str]]] = {}
        self.loop_search = LoopSearchTab(self.rec)  #: Fig. 2, its legend and the searches' convergence
        #: per stage, where its 3D view's eye is and what it looks at: above the plane, the motion in view
        self.eyes: dict[str, tuple[Point, Point, Point]] = {}
        self.spans: dict[str, tuple[float, float]] = {}  #: per stage, its motion's start and end on the timeline [s]
        #: (stage, plot) → the lowest and highest values of its series, and how many series it has
        self.extents: dict[tuple[str, str], tuple[float, float, int]] = {}
        self.rec.send_blueprint(self._blueprint([]))

    @classmethod
    def from_context(cls, context: RecordingContext) -> RerunRecorder:
        """run.rrd of a run, and its stream (:class:`~pipeline.records.base.RecordingContext`)."""
        return cls(
            context.run_id,
            context.rerun,
            context.folder / "run.rrd",
            context.rerun_url,
            urdf=context.urdf,
            joint_names=context.joint_names,
            flush_timeout=context.flush_timeout,
            tree=(context.body_names, context.body_parents, context.end_effector_bodies),
        )

    def _blueprint(self, stages: list[str]) -> rrb.Blueprint:
        """One tab per task: the overview (what ran, its headline numbers, the events), the loop search
        (Fig. 2, its legend, the convergence), and each moving stage (its arm seen from above the joint
        plane and at most :data:`MAX_PLOTS` plots, only those its data fill)."""

        def plots(s: str) -> list[Any]:
            shown = [("angles", "angles [rad]")] + list(self.extra_plots.get(s, []))
            shown += [("end_effector", "end effector [m]"), ("momentum", "momentum (≈ 0, or L0; units in the legend)")]
            start, end = self.spans.get(s, (0.0, 1.0))
            pad = 0.03 * (end - start)
            # the x axis over the whole motion, so that points at the cycles' ends are not on its edges
            axis = rrb.TimeAxis(
                view_range=rr.encodings.TimeRange(
                    start=rrb.TimeRangeBoundary.absolute(seconds=start - pad),
                    end=rrb.TimeRangeBoundary.absolute(seconds=end + pad),
                )
            )
            return [
                rrb.TimeSeriesView(
                    origin=f"/series/{s}/{kind}",
                    name=name,
                    axis_x=axis,
                    axis_y=self._headroom(s, kind),
                    plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop),
                )
                for kind, name in shown[:MAX_PLOTS]
            ]

        def arm(s: str) -> Any:
            eye = self.eyes.get(s)
            controls = None if eye is None else rrb.EyeControls3D(position=eye[0], look_target=eye[1], eye_up=eye[2])
            seen = "from above" if eye is None or eye[2] == (0, 1, 0) else "in space"
            return rrb.Spatial3DView(origin=f"/{s}", name=f"{s}: the arm {seen}", eye_controls=controls)

        tabs: list[Any] = [
            rrb.Horizontal(
                rrb.TextDocumentView(origin="/overview", name="what ran"),
                rrb.TextLogView(origin="/events", name="events"),
                column_shares=[3, 2],
                name="overview",
            ),
            self.loop_search.view(),
        ]
        tabs += [rrb.Horizontal(arm(s), rrb.Vertical(*plots(s)), column_shares=[1, 1], name=s) for s in stages]
        return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="time", state="collapsed"), collapse_panels=True)

    def _headroom(self, stage: str, kind: str) -> Any:
        """A plot's y range: its values', with room above them for the legend (a line per series, at the
        top left), so that the legend covers no data."""
        if (stage, kind) not in self.extents:
            return None
        low, high, series = self.extents[(stage, kind)]
        span = (high - low) or max(abs(high), 1.0)
        return rrb.ScalarAxis(range=(low - 0.05 * span, high + (0.05 + 0.13 * series) * span))

    def _extent(self, path: str, values: np.ndarray) -> None:
        """Widen the extent of the plot ``series/<stage>/<kind>/…`` by ``values``; count its series."""
        _, stage, kind = path.split("/")[:3]
        finite = np.asarray(values, float)
        finite = finite[np.isfinite(finite)]
        if not finite.size:
            return
        low, high, series = self.extents.get((stage, kind), (float(finite.min()), float(finite.max()), 0))
        self.extents[(stage, kind)] = (min(low, float(finite.min())), max(high, float(finite.max())), series + 1)

    def _scalars(
        self, path: str, times: np.ndarray, values: np.ndarray, name: str, *, color: tuple[int, int, int] | None = None
    ) -> None:
        self._extent(path, values)
        self.rec.log(path, rr.SeriesLines(names=name, colors=color), static=True)
        self.rec.send_columns(
            path,
            indexes=[rr.TimeColumn("time", duration=times)],
            columns=rr.Scalars.columns(scalars=np.asarray(values, float)),
        )

    def _event(self, t: float, text: str, level: str = "Info") -> None:
        self.rec.set_time("time", duration=t)
        self.rec.log("events", rr.TextLog(text, level=_LEVELS.get(level, rr.TextLogLevel.INFO)))

    @singledispatchmethod
    def record(self, item: Record, t0: float) -> None:
        raise TypeError(f"RerunRecorder cannot record {type(item).__name__}")

    @record.register
    def _(self, item: MapRecord, t0: float) -> None:
        self.loop_search.map(item)

    @record.register
    def _(self, item: LoopCurves, t0: float) -> None:
        self.loop_search.loops(item)
        self.rec.send_blueprint(self._blueprint(self.stages))  # the zoomed view's bounds, or joint space

    @record.register
    def _(self, item: EventRecord, t0: float) -> None:
        self._event(t0 + item.at, item.text, item.level)

    @record.register
    def _(self, item: ResultsRecord, t0: float) -> None:
        pass  # results.json is a file of the run directory; the viewer shows the overview

    @record.register
    def _(self, item: SummaryRecord, t0: float) -> None:
        head, *stages = item.lines
        text = f"**{head}**\n\n" + "\n".join(f"- {line}" for line in stages)
        self.rec.set_time("time", duration=t0)  # the overview as it stood then: the last one at the run's end
        self.rec.log("overview", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN))

    @record.register
    def _(self, item: SearchRecord, t0: float) -> None:
        self.loop_search.search(item)
        self.rec.send_blueprint(self._blueprint(self.stages))

    @record.register
    def _(self, item: MotionRecord, t0: float) -> None:
        traj = item.trajectory
        entity = item.name.replace("/", "_")
        self.stages.append(entity)
        extent = np.concatenate([traj.base_position[:, None], traj.end_effectors], axis=1)
        self.eyes[entity] = _eye_above(extent) if traj.base_angle is not None else _eye_oblique(extent)
        self.spans[entity] = (t0, t0 + float(traj.t[-1]))
        self._arm(entity, traj, t0)
        self._series(entity, item, t0)
        self._traces(entity, item, t0)
        self.rec.send_blueprint(self._blueprint(self.stages))
        if self.rrd_path is not None:
            try:  # a file sink that failed (a full disk), a server gone: the run ends here
                flush_stream(self.rec, self.rrd_path, self.flush_timeout)
            except PipelineError:
                self.stuck = True
                raise

    def _arm(self, entity: str, traj: Trajectory, t0: float) -> None:
        """The URDF's geometry under ``entity``, moved by the base's pose and the joint angles over time (and
        at t = 0 in its start pose, so that a stage not yet started shows where it starts)."""
        tree = rru.UrdfTree.from_file_path(
            self.urdf,
            entity_path_prefix=entity,
            frame_prefix=f"{entity}/",
            static_transform_entity_path=f"/{entity}/tf_static",
        )
        tree.log_urdf_to_recording(self.rec)
        times = np.concatenate([[0.0], t0 + traj.t])
        first = np.concatenate([[0], np.arange(len(traj.t))])
        index = [rr.TimeColumn("time", duration=times)]
        count = len(times)
        self.rec.send_columns(
            f"{entity}/tf/base",
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=traj.base_position[first],
                quaternion=traj.base_attitude[first],
                parent_frame=[f"tf#/{entity}"] * count,
                child_frame=[f"{entity}/{tree.root_link().name}"] * count,
            ),
        )
        for j, name in enumerate(self.joint_names):
            joint = tree.get_joint_by_name(name)
            assert joint is not None  # the model's joint names come from this URDF
            self.rec.send_columns(
                f"{entity}/tf/{name}",
                indexes=index,
                columns=joint.compute_transform_columns(traj.theta[first, j].tolist(), clamp=False),
            )
        if traj.base_angle is None and self.tree is not None:
            self._skeleton(entity, traj)

    def _skeleton(self, entity: str, traj: Trajectory) -> None:
        """A spatial arm drawn whatever its URDF's meshes: a link from each body's frame to the frames it carries
        (its child bodies', its end effectors'), in that body's frame; the base's axes (x red, y green, z blue),
        and a box around it where the URDF draws none (a cube through its farthest mount)."""
        assert self.tree is not None
        names, parents, carriers = self.tree
        offsets = child_offsets(traj.frames[0], parents, carriers)
        for name, ends in zip(names, offsets):
            if not ends:
                continue
            frame = rr.CoordinateFrame(f"{entity}/{name}")
            strips = [[[0.0, 0.0, 0.0], [float(x) for x in end]] for end in ends]
            self.rec.log(
                f"{entity}/skeleton/{name}",
                frame,
                rr.LineStrips3D(strips, radii=0.012, colors=[90, 90, 100]),
                static=True,
            )
        base = names[0]
        reach = max((float(np.max(np.abs(end))) for end in offsets[0]), default=0.3) or 0.3
        axes = rr.Arrows3D(vectors=0.6 * reach * np.eye(3), colors=[(220, 50, 50), (50, 170, 50), (50, 90, 220)])
        self.rec.log(f"{entity}/skeleton/base_axes", rr.CoordinateFrame(f"{entity}/{base}"), axes, static=True)
        if not urdf_visuals(self.urdf, list(names)).get(base):
            box = rr.Boxes3D(half_sizes=[[reach, reach, reach]], colors=[(200, 170, 90, 90)], fill_mode="solid")
            self.rec.log(f"{entity}/skeleton/base_box", rr.CoordinateFrame(f"{entity}/{base}"), box, static=True)

    def _series(self, entity: str, item: MotionRecord, t0: float) -> None:
        """The plots of a motion: its angles, end effector and momentum, and what it has of the tracking
        error, the torques and the turn per cycle (each plot named in :attr:`extra_plots`)."""
        traj, error = item.trajectory, item.error
        series, times = f"series/{entity}", t0 + traj.t
        if traj.base_angle is not None:
            self._scalars(f"{series}/angles/theta0", times, traj.base_angle, "θ0 (base)", color=TAB10[0])
        for j in range(traj.theta.shape[1]):
            color = TAB10[(j + 1) % len(TAB10)]
            self._scalars(f"{series}/angles/theta{j + 1}", times, traj.theta[:, j], f"θ{j + 1}", color=color)
        axes = 2 if traj.base_angle is not None else 3  # a planar arm's end effector moves in the plane
        for axis, name in list(enumerate("xyz"))[:axes]:
            path = f"{series}/end_effector/{name}"
            self._scalars(path, times, traj.end_effector[:, axis], f"{name}_E", color=TAB10[axis])
        linear = np.linalg.norm(traj.momentum[:, :3], axis=1)
        scale, unit = engineering(linear)
        self._scalars(f"{series}/momentum/linear", times, scale * linear, f"|p| [{unit}kg·m/s]", color=TAB10[0])
        angular = traj.momentum[:, 5] if traj.base_angle is not None else np.linalg.norm(traj.momentum[:, 3:], axis=1)
        scale, unit = engineering(angular)
        label = "L" if traj.base_angle is not None else "|L|"
        self._scalars(f"{series}/momentum/angular", times, scale * angular, f"{label} [{unit}kg·m²/s]", color=TAB10[1])
        extra = self.extra_plots.setdefault(entity, [])
        if error is not None:
            error_scale, error_unit = engineering(error)
            extra.append(("tracking_error", f"tracking error [{error_unit}m]"))
            self._scalars(f"{series}/tracking_error/norm", times, error_scale * error, f"‖x_E − x_d‖ [{error_unit}m]")
        if item.torques is not None:
            extra.append(("torques", "joint torques [N·m]"))
            for j in range(item.torques.shape[1]):
                color = TAB10[(j + 1) % len(TAB10)]
                self._scalars(f"{series}/torques/tau{j + 1}", times, item.torques[:, j], f"τ{j + 1} [N·m]", color=color)
        self._turn_series(entity, item, t0)

    def _turn_series(self, entity: str, item: MotionRecord, t0: float) -> None:
        """The base's turn over each cycle, at the cycle's end, as points: Δθ0 (planar) or the rotation vector's
        angle (spatial), in the unit that brings it to a few units, with 0 in range."""
        turns = item.turn_per_cycle
        if turns is None or item.period is None or not turns.size:
            return
        values = turns if turns.ndim == 1 else np.linalg.norm(turns, axis=1)
        scale, unit = engineering(values)
        word = "Δθ0" if turns.ndim == 1 else "rotation angle"
        self.extra_plots[entity].insert(0, ("per_cycle", f"{word} per cycle [{unit}rad]"))
        low, high = min(0.0, float(values.min())) * scale, max(0.0, float(values.max())) * scale
        self.extents[(entity, "per_cycle")] = (low, high, 1)  # with 0: a drift reads against no drift
        ends = item.period * np.arange(1, values.size + 1)
        path = f"series/{entity}/per_cycle/theta0_change"
        self.rec.log(path, rr.SeriesPoints(names=f"{word} of the cycle", marker_sizes=5.0), static=True)
        self.rec.send_columns(
            path,
            indexes=[rr.TimeColumn("time", duration=t0 + ends)],
            columns=rr.Scalars.columns(scalars=scale * values),
        )

    def _traces(self, entity: str, item: MotionRecord, t0: float) -> None:
        """The tracked path (wide, grey) and the end effectors' traces growing with time (the first red, the
        others thinner)."""
        traj = item.trajectory
        times = t0 + traj.t
        if item.reference is not None:
            self.rec.set_time("time", duration=t0)
            tracked = rr.LineStrips3D([item.reference], radii=0.008, colors=[170, 170, 175])
            self.rec.log(f"{entity}/tracked_path", tracked)
        ends = traj.end_effectors
        for k in np.unique(np.linspace(1, len(traj.t) - 1, min(TRACE_SNAPSHOTS, len(traj.t) - 1)).astype(int)):
            self.rec.set_time("time", duration=float(times[k]))
            trace = rr.LineStrips3D([ends[: k + 1, 0]], radii=0.004, colors=[TAB10[3]])  # red on the grey path
            self.rec.log(f"{entity}/end_effector_path", trace)
            for e in range(1, ends.shape[1]):  # the further end effectors' paths, thinner
                self.rec.log(
                    f"{entity}/end_effector_{e + 1}_path",
                    rr.LineStrips3D([ends[: k + 1, e]], radii=0.003, colors=[230, 140, 40]),
                )

    def close(self) -> None:
        try:
            self.loop_search.finish()
            close_stream(self.rec, 0.0 if self.stuck else self.flush_timeout)  # a flush failed: no second wait
            if self.stuck:
                raise PipelineError("the Rerun stream did not drain")
        except PipelineError as exc:
            cause = write_failure(self.rrd_path)
            raise PipelineError(
                cause or f"{self.rrd_path or 'the Rerun stream'} could not be finished: {exc}"
            ) from None
