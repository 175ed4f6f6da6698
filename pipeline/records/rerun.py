"""run.rrd and live streams: the run in Rerun's own terms.

- each moving stage (entity ``simulation_initial``, ``simulation_converged``, ``tracking_C_W``,
  ``tracking_circle``) gets the URDF's visual geometry (``rerun.urdf.UrdfTree`` with a frame
  prefix per stage), animated by the base pose and the joint transforms of its trajectory;
- ``series/<stage>/...``: θ0, θ_i, x_E, y_E, momentum, tracking error as time series;
- ``loop_search/<method>/abs_zeta``: |ζ| per iteration;
- ``maps``: F on the joint plane (coloured points), F = 0, det J_G = 0 and the loops;
- a blueprint that lays these out.

Timeline ``time`` (seconds): stages follow one another as in the MCAP file. Bulk data goes
through ``send_columns``. Sinks: ``save`` (a file), ``connect`` (gRPC to a viewer or
``rerun --serve-grpc``, and the file), ``spawn`` (a local viewer, and the file).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import singledispatchmethod
from pathlib import Path

import matplotlib
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.urdf as rru

from ..errors import PipelineError
from .base import LoopCurves, MapRecord, MotionRecord, Record, SearchRecord
from .sinks import close_stream, flush_stream, open_stream, write_failure


def _yaw_quaternions(angle: np.ndarray) -> np.ndarray:
    z = np.zeros_like(angle)
    return np.stack([z, z, np.sin(angle / 2), np.cos(angle / 2)], axis=1)


class RerunRecorder:
    """run.rrd and live streams; implements :class:`~pipeline.records.base.Recorder`."""

    def __init__(
        self, run_id: str, mode: str, rrd_path: Path | None, url: str | None, urdf: Path, joint_names: Sequence[str]
    ) -> None:
        self.rec = open_stream("pipeline", run_id, mode, url, rrd_path)
        self.urdf, self.rrd_path = urdf, rrd_path
        self.joint_names = list(joint_names)
        self.stages: list[str] = []
        self.rec.send_blueprint(self._blueprint([]))

    def _blueprint(self, stages: list[str]) -> rrb.Blueprint:
        series = [rrb.TimeSeriesView(origin=f"/series/{s}", name=s) for s in stages] or [
            rrb.TimeSeriesView(origin="/series")
        ]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial3DView(origin="/", contents=[f"/{s}/**" for s in stages] or ["/**"], name="arm"),
                    rrb.Spatial2DView(origin="/maps", name="Fig. 2: joint plane"),
                ),
                rrb.Vertical(rrb.Tabs(*series), rrb.TimeSeriesView(origin="/loop_search", name="|ζ| per iteration")),
            ),
            collapse_panels=True,
        )

    def _scalars(self, path: str, times: np.ndarray, values: np.ndarray) -> None:
        self.rec.send_columns(
            path,
            indexes=[rr.TimeColumn("time", duration=times)],
            columns=rr.Scalars.columns(scalars=np.asarray(values, float)),
        )

    @singledispatchmethod
    def record(self, item: Record, t0: float) -> None:
        raise TypeError(f"RerunRecorder cannot record {type(item).__name__}")

    @record.register
    def _(self, item: MapRecord, t0: float) -> None:
        maps = item.maps
        self.rec.set_time("time", duration=t0)
        tp, tq = np.meshgrid(maps.axis, maps.axis)
        lim = np.percentile(np.abs(maps.curvature), 98) or 1.0
        colors = matplotlib.colormaps["RdBu_r"](np.clip(0.5 + 0.5 * maps.curvature / lim, 0, 1))
        spacing = maps.axis[1] - maps.axis[0]
        self.rec.log(
            "maps/curvature",
            rr.Points2D(
                np.stack([tp.ravel(), tq.ravel()], 1),
                colors=(colors.reshape(-1, 4) * 255).astype(np.uint8),
                radii=spacing / 2,
            ),
            static=True,
        )
        self.rec.log(
            "maps/curvature_zero", rr.LineStrips2D(maps.curvature_zero, colors=[0, 0, 0], radii=0.01), static=True
        )
        if maps.singular_set:
            self.rec.log(
                "maps/singular_set", rr.LineStrips2D(maps.singular_set, colors=[200, 0, 200], radii=0.01), static=True
            )

    @record.register
    def _(self, item: LoopCurves, t0: float) -> None:
        for name, pts in item.loops.items():
            self.rec.log(f"maps/loops/{name}", rr.LineStrips2D([pts], radii=0.01, labels=[name]), static=True)

    @record.register
    def _(self, item: SearchRecord, t0: float) -> None:
        z = np.abs(np.asarray(item.iterates.zeta))
        path = f"loop_search/{item.method}/abs_zeta"
        self.rec.send_columns(
            path,
            indexes=[
                rr.TimeColumn("iteration", sequence=np.arange(len(z))),
                rr.TimeColumn("time", duration=t0 + item.step * np.arange(len(z))),
            ],
            columns=rr.Scalars.columns(scalars=z),
        )

    @record.register
    def _(self, item: MotionRecord, t0: float) -> None:
        traj, error = item.trajectory, item.error
        entity = item.name.replace("/", "_")
        self.stages.append(entity)
        tree = rru.UrdfTree.from_file_path(
            self.urdf,
            entity_path_prefix=entity,
            frame_prefix=f"{entity}/",
            static_transform_entity_path=f"/{entity}/tf_static",
        )
        tree.log_urdf_to_recording(self.rec)
        times = t0 + traj.t
        index = [rr.TimeColumn("time", duration=times)]
        count = len(times)
        self.rec.send_columns(
            f"{entity}/tf/base",
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=np.column_stack([traj.base[:, :2], np.zeros(count)]),
                quaternion=_yaw_quaternions(traj.base[:, 2]),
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
                columns=joint.compute_transform_columns(traj.theta[:, j].tolist(), clamp=False),
            )
        series = f"series/{entity}"
        self._scalars(f"{series}/theta0", times, traj.base[:, 2])
        for j in range(traj.theta.shape[1]):
            self._scalars(f"{series}/theta{j + 1}", times, traj.theta[:, j])
        self._scalars(f"{series}/end_effector/x", times, traj.end_effector[:, 0])
        self._scalars(f"{series}/end_effector/y", times, traj.end_effector[:, 1])
        self._scalars(f"{series}/momentum_norm", times, np.linalg.norm(traj.momentum, axis=1))
        if error is not None:
            self._scalars(f"{series}/tracking_error", times, error)
        self.rec.set_time("time", duration=float(times[-1]))
        self.rec.log(
            f"{entity}/end_effector_path",
            rr.LineStrips3D([np.column_stack([traj.end_effector, np.zeros(count)])], radii=0.004),
        )
        self.rec.send_blueprint(self._blueprint(self.stages))
        if self.rrd_path is not None:
            flush_stream(self.rec, self.rrd_path)  # a file sink that failed (a full disk) ends the run here

    def close(self) -> None:
        try:
            close_stream(self.rec)
        except PipelineError as exc:
            cause = write_failure(self.rrd_path)
            raise PipelineError(
                cause or f"{self.rrd_path or 'the Rerun stream'} could not be finished: {exc}"
            ) from None
