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
  [m] and ``series/<stage>/per_cycle/theta0_change`` (Δθ0 of each cycle [rad], at its end):
  one plot per unit, each line named;
- ``loop_search/<method>/log10_abs_zeta``: log₁₀ |ζ| per iteration (timeline ``iteration``);
- ``maps``: F over the joint plane as an image (θ_p to the right, θ_q up: the note's
  orientation), F = 0, det J_G = 0 and the loops over it in pixel coordinates, and a legend with
  the axes' ranges and the colour scale;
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
from .base import EventRecord, LoopCurves, MapRecord, MotionRecord, Record, SearchRecord
from .colormap import curvature_limit, curvature_rgb8
from .sinks import FLUSH_TIMEOUT, close_stream, flush_stream, open_stream, write_failure


def _yaw_quaternions(angle: np.ndarray) -> np.ndarray:
    z = np.zeros_like(angle)
    return np.stack([z, z, np.sin(angle / 2), np.cos(angle / 2)], axis=1)


TRACE_SNAPSHOTS = 100  #: how many times a stage's end-effector trace is drawn again as it grows
_LEVELS = {"Info": rr.TextLogLevel.INFO, "Warning": rr.TextLogLevel.WARN, "Error": rr.TextLogLevel.ERROR}


class _Pixels:
    """Joint-plane coordinates (θ_p, θ_q) [rad] to the map image's pixels (θ_q up)."""

    def __init__(self, axis: np.ndarray):
        self.start, self.step, self.count = float(axis[0]), float(axis[1] - axis[0]), len(axis)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        x = (points[:, 0] - self.start) / self.step + 0.5
        y = self.count - 0.5 - (points[:, 1] - self.start) / self.step
        return np.stack([x, y], -1)


class RerunRecorder:
    """run.rrd and live streams; implements :class:`~pipeline.records.base.Recorder`."""

    def __init__(
        self,
        run_id: str,
        mode: str,
        rrd_path: Path | None,
        url: str | None,
        urdf: Path,
        joint_names: Sequence[str],
        flush_timeout: float = FLUSH_TIMEOUT,
    ) -> None:
        """``flush_timeout``: the seconds a flush may wait for the stream to drain, once per recording
        (a stream that did not drain once is not waited for again)."""
        self.rec = open_stream("pipeline", run_id, mode, url, rrd_path)
        self.urdf, self.rrd_path = urdf, rrd_path
        self.flush_timeout = flush_timeout
        self.stuck = False  #: a flush timed out: the stream is closed without waiting again
        self.joint_names = list(joint_names)
        self.stages: list[str] = []
        #: per stage, the plots beyond angles, end effector and momentum that its data fill (no empty views)
        self.extra_plots: dict[str, list[tuple[str, str]]] = {}
        self.pixels: _Pixels | None = None
        self.rec.send_blueprint(self._blueprint([]))

    def _blueprint(self, stages: list[str]) -> rrb.Blueprint:
        arms = [rrb.Spatial3DView(origin=f"/{s}", name=s) for s in stages] or [rrb.Spatial3DView(origin="/")]

        def plots(s: str) -> list[Any]:  # the plots a stage has data for
            shown = [("angles", "angles [rad]"), ("end_effector", "end effector [m]")]
            shown += [(kind, name) for kind, name in self.extra_plots.get(s, [])]
            shown.append(("momentum", "momentum (≈ 0, or L0)"))
            return [rrb.TimeSeriesView(origin=f"/series/{s}/{kind}", name=name) for kind, name in shown]

        series: list[Any] = [rrb.Vertical(*plots(s), name=s) for s in stages] or [rrb.TimeSeriesView(origin="/series")]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Tabs(*arms, name="arm"),
                    rrb.Horizontal(
                        rrb.Spatial2DView(origin="/maps", name="Fig. 2: F on the joint plane (θ_q up)"),
                        rrb.TextDocumentView(origin="/maps/legend", name="map legend"),
                        column_shares=[3, 1],
                    ),
                    row_shares=[3, 2],
                ),
                rrb.Vertical(
                    rrb.Tabs(*series, name="series"),
                    rrb.TimeSeriesView(origin="/loop_search", name="log10 |ζ| per iteration"),
                    rrb.TextLogView(origin="/events", name="events"),
                    row_shares=[4, 2, 1],
                ),
            ),
            rrb.TimePanel(timeline="time", state="expanded"),
            collapse_panels=True,
        )

    def _scalars(self, path: str, times: np.ndarray, values: np.ndarray, name: str) -> None:
        self.rec.log(path, rr.SeriesLines(names=name), static=True)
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
        maps = item.maps
        self.pixels = pixels = _Pixels(maps.axis)
        lim = curvature_limit(maps.curvature)
        image = curvature_rgb8(maps.curvature)[::-1]  # row i_q = 0 (the lowest θ_q) at the bottom
        self.rec.log("maps/curvature", rr.Image(image), static=True)
        width = max(0.6, len(maps.axis) / 150)
        self.rec.log(
            "maps/curvature_zero",
            rr.LineStrips2D([pixels(x) for x in maps.curvature_zero], colors=[0, 0, 0], radii=width),
            static=True,
        )
        if maps.singular_set:
            self.rec.log(
                "maps/singular_set",
                rr.LineStrips2D([pixels(x) for x in maps.singular_set], colors=[200, 0, 200], radii=width),
                static=True,
            )
        p, q = (i + 1 for i in maps.plane)
        lo, hi = float(maps.axis[0]), float(maps.axis[-1])
        legend = (
            f"**Fig. 2** on the plane of joints {p} and {q} ({len(maps.axis)} × {len(maps.axis)} samples).\n\n"
            f"- x: θ{p} from {lo:.3f} to {hi:.3f} rad, left to right\n"
            f"- y: θ{q} from {lo:.3f} to {hi:.3f} rad, bottom to top\n"
            f"- colour: F from −{lim:.3g} (blue) through 0 (white) to +{lim:.3g} rad⁻¹ (red), clipped\n"
            "- black: F = 0; magenta: det J_G = 0 (the dynamic singular set)\n"
            "- loops: the initial loop, the search's first root, the selected loop, and traced loops of the "
            "ζ = 0 set"
        )
        if len(maps.start) > 2:
            held = ", ".join(f"θ{k + 1} = {v:.3g}" for k, v in enumerate(maps.start) if k not in maps.plane)
            legend += f"\n- a slice: {held} rad held"
        self.rec.log("maps/legend", rr.TextDocument(legend, media_type=rr.MediaType.MARKDOWN), static=True)

    @record.register
    def _(self, item: LoopCurves, t0: float) -> None:
        for name, pts in item.loops.items():
            strip = self.pixels(pts) if self.pixels is not None else pts * np.array([1.0, -1.0])
            radius = 0.6 if self.pixels is not None else 0.01
            self.rec.log(f"maps/loops/{name}", rr.LineStrips2D([strip], radii=radius, labels=[name]), static=True)

    @record.register
    def _(self, item: EventRecord, t0: float) -> None:
        self._event(t0 + item.at, item.text, item.level)

    @record.register
    def _(self, item: SearchRecord, t0: float) -> None:
        z = np.abs(np.asarray(item.iterates.zeta))
        path = f"loop_search/{item.method}/log10_abs_zeta"
        self.rec.log(path, rr.SeriesLines(names=f"log10 |ζ| ({item.method})"), static=True)
        self.rec.send_columns(
            path,
            indexes=[
                rr.TimeColumn("iteration", sequence=np.arange(len(z))),
                rr.TimeColumn("time", duration=t0 + item.step * np.arange(len(z))),
            ],
            columns=rr.Scalars.columns(scalars=np.log10(np.maximum(z, 1e-300))),
        )

    @record.register
    def _(self, item: MotionRecord, t0: float) -> None:
        traj, error = item.trajectory, item.error
        entity = item.name.replace("/", "_")
        self.stages.append(entity)
        extra = self.extra_plots.setdefault(entity, [])
        if item.theta0_change_per_cycle is not None and item.period is not None and item.theta0_change_per_cycle.size:
            extra.append(("per_cycle", "Δθ0 per cycle [rad]"))
        if error is not None:
            extra.append(("tracking_error", "tracking error [m]"))
        if item.torques is not None:
            extra.append(("torques", "joint torques [N·m]"))
        tree = rru.UrdfTree.from_file_path(
            self.urdf,
            entity_path_prefix=entity,
            frame_prefix=f"{entity}/",
            static_transform_entity_path=f"/{entity}/tf_static",
        )
        tree.log_urdf_to_recording(self.rec)
        times = np.concatenate([[0.0], t0 + traj.t])  # the start pose from t = 0: no stage without a pose
        first = np.concatenate([[0], np.arange(len(traj.t))])
        index = [rr.TimeColumn("time", duration=times)]
        count = len(times)
        base = traj.base[first]
        self.rec.send_columns(
            f"{entity}/tf/base",
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=np.column_stack([base[:, :2], np.zeros(count)]),
                quaternion=_yaw_quaternions(base[:, 2]),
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
        series, times = f"series/{entity}", t0 + traj.t
        self._scalars(f"{series}/angles/theta0", times, traj.base[:, 2], "θ0 (base)")
        for j in range(traj.theta.shape[1]):
            self._scalars(f"{series}/angles/theta{j + 1}", times, traj.theta[:, j], f"θ{j + 1}")
        self._scalars(f"{series}/end_effector/x", times, traj.end_effector[:, 0], "x_E")
        self._scalars(f"{series}/end_effector/y", times, traj.end_effector[:, 1], "y_E")
        self._scalars(f"{series}/momentum/linear", times, np.linalg.norm(traj.momentum[:, :2], axis=1), "|p| [kg·m/s]")
        self._scalars(f"{series}/momentum/angular", times, traj.momentum[:, 2], "L [kg·m²/s]")
        if error is not None:
            self._scalars(f"{series}/tracking_error/norm", times, error, "‖x_E − x_d‖")
        if item.torques is not None:
            for j in range(item.torques.shape[1]):
                self._scalars(f"{series}/torques/tau{j + 1}", times, item.torques[:, j], f"τ{j + 1} [N·m]")
        if item.theta0_change_per_cycle is not None and item.period is not None and item.theta0_change_per_cycle.size:
            ends = item.period * np.arange(1, item.theta0_change_per_cycle.size + 1)
            path = f"{series}/per_cycle/theta0_change"
            self.rec.log(path, rr.SeriesPoints(names="Δθ0 of the cycle", marker_sizes=3.0), static=True)
            self.rec.send_columns(
                path,
                indexes=[rr.TimeColumn("time", duration=t0 + ends)],
                columns=rr.Scalars.columns(scalars=item.theta0_change_per_cycle),
            )
        points = np.column_stack([traj.end_effector, np.zeros(len(traj.t))])
        if item.reference is not None:
            self.rec.set_time("time", duration=t0)
            reference = np.column_stack([item.reference, np.zeros(len(item.reference))])
            self.rec.log(f"{entity}/tracked_path", rr.LineStrips3D([reference], radii=0.003, colors=[150, 150, 150]))
        ends = traj.end_effectors if traj.end_effectors is not None else traj.end_effector[:, None]
        others = [np.column_stack([ends[:, e], np.zeros(len(traj.t))]) for e in range(1, ends.shape[1])]
        for k in np.unique(np.linspace(1, len(traj.t) - 1, min(TRACE_SNAPSHOTS, len(traj.t) - 1)).astype(int)):
            self.rec.set_time("time", duration=float(times[k]))
            self.rec.log(f"{entity}/end_effector_path", rr.LineStrips3D([points[: k + 1]], radii=0.004))
            for e, other in enumerate(others, 2):  # the further end effectors' paths, thinner
                self.rec.log(
                    f"{entity}/end_effector_{e}_path",
                    rr.LineStrips3D([other[: k + 1]], radii=0.003, colors=[230, 140, 40]),
                )
        self.rec.send_blueprint(self._blueprint(self.stages))
        if self.rrd_path is not None:
            try:  # a file sink that failed (a full disk), a server gone: the run ends here
                flush_stream(self.rec, self.rrd_path, self.flush_timeout)
            except PipelineError:
                self.stuck = True
                raise

    def close(self) -> None:
        try:
            close_stream(self.rec, 0.0 if self.stuck else self.flush_timeout)  # a flush failed: no second wait
            if self.stuck:
                raise PipelineError("the Rerun stream did not drain")
        except PipelineError as exc:
            cause = write_failure(self.rrd_path)
            raise PipelineError(
                cause or f"{self.rrd_path or 'the Rerun stream'} could not be finished: {exc}"
            ) from None
