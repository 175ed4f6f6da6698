"""run.mcap: every trajectory of every stage, for Foxglove and Rerun.

Written with the ``mcap`` library's writer (protobuf encoding, zstd chunks); the Foxglove messages
and their schemas come from foxglove-sdk. The file is written through :class:`_NamedFile`, so the
first write that fails (a full disk, a file-size limit) raises an ``OSError`` naming the file and
ends the run, instead of a stream of failed writes.
Topics, per stage ``S`` (``simulation/initial``, ``simulation/converged``, ``tracking/C_W``,
``tracking/C_W_pseudoinverse``, ``tracking/circle``, ``robustness/…``):

- ``/S/tf`` — ``foxglove.FrameTransforms``: the kinematic tree world → ``S/<base>`` →
  ``S/<link1>`` → … (each body under the body it hangs from) → ``S/end_effector`` (and
  ``S/end_effector_2``, … for further end effectors, in ``robot.end_effector``'s order);
- ``/S/arm`` — ``foxglove.SceneUpdate``: each body's URDF visuals (boxes, cylinders, spheres; a box
  along a body without any), locked to its frame, deleted when the stage ends;
- ``/S/joint_states`` — ``foxglove.JointStates``: θ and θ̇ by joint name (and the torques [N·m] as
  ``effort`` where a plant was driven by torques);
- ``/S/state`` — ``pipeline.ArmState``: θ, θ̇, the base pose and its rate, end effector, CoM,
  momentum (and for tracking the reference and the error); its channel's metadata ``t0`` is the
  stage's start on the timeline [s];
- ``/S/per_cycle`` — ``pipeline.CycleChange``: Δθ0 of each whole cycle, at its end (metadata
  ``period``);
- ``/loop_search/<method>`` — ``pipeline.SearchIterate`` per iterate (the channel's metadata
  ``parameters`` names the entries of ``params``; ``step`` and ``t0`` place them on the timeline);
- ``/maps/tf`` defines the frame ``joint_plane`` (x = θ_p, y = θ_q [rad]) under the root ``maps``: a
  scene of its own, apart from the arm's ``world`` (radians are not metres; Foxglove shows it with
  ``maps`` as the display frame); ``/maps/grid`` — ``foxglove.Grid`` in it: F and the singularity
  margin at every grid point, with F's colour (metadata: ``plane``, ``axis``, ``start``);
  ``/maps/contours`` — ``foxglove.SceneUpdate``: F = 0 (black), det J_G = 0 (magenta), the key loops
  (``loop_<name>``) and the traced set, thin (``traced_<k>``, its clearance [rad] in the metadata);
- ``/events`` — ``foxglove.Log``: a stage starts, a singularity stops a motion, the search's
  outcome, the selected loop, the repetitive law's correction;
- the metadata record ``overview``: what ran and each finished stage's headline line, in order
  (keys ``00``, ``01``, …), and when on the timeline each was added (``00.t``, … [s]).

Log times are the run's own clock (``start_ns``, the run's start, plus timeline time). The file's
metadata record ``run`` holds the run id, experiment, start, versions; its attachments the spec,
the URDF (and the plant's) and results.json. :mod:`pipeline.records.mcap_reader` reads it all back.
Stages follow one another on one timeline starting at t = 0 (the runner gives each item its start).
The writer is closed in ``close()``, which the runner calls in ``finally``: the file always has
its footer.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import singledispatchmethod
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, cast

import numpy as np
from foxglove import messages as fm
from mcap.writer import CompressionType, Writer

from ..results.rotation_search import RotationIterates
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
from .colormap import curvature_rgb8
from .foxglove_layout import layout
from .messages import FILE_DESCRIPTOR_SET, ArmState, CycleChange, SearchIterate
from .visuals import Visual, child_offsets

if TYPE_CHECKING:
    from ..results.maps import CurvatureMap

_COLORS = [(0.6, 0.6, 0.65), (0.2, 0.4, 0.8), (0.9, 0.5, 0.1), (0.2, 0.7, 0.3), (0.7, 0.2, 0.6)]

#: one cell of ``/maps/grid``: F [rad⁻¹], the singularity margin [m²/rad² or m/rad], and F's colour
GRID_CELL = np.dtype(
    [("curvature", "<f8"), ("singularity", "<f8"), ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("alpha", "u1")]
)
GRID_OFFSETS = {name: GRID_CELL.fields[name][1] for name in GRID_CELL.names}  # type: ignore[index, union-attr]
GRID_TYPES = {
    "curvature": fm.PackedElementFieldNumericType.Float64,
    "singularity": fm.PackedElementFieldNumericType.Float64,
    **{c: fm.PackedElementFieldNumericType.Uint8 for c in ("red", "green", "blue", "alpha")},
}


def _yaw(angle: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=float(np.sin(angle / 2)), w=float(np.cos(angle / 2)))


def _columns(item: MotionRecord) -> dict[str, list]:
    """A motion's samples as Python lists, once (a message per sample reads them by index)."""
    traj = item.trajectory
    columns = {
        "frames": traj.frames.tolist(),
        "theta": traj.theta.tolist(),
        "theta_rate": traj.theta_rate.tolist(),
        "position": traj.base_position.tolist(),
        "attitude": traj.base_attitude.tolist(),
        "velocity": traj.base_velocity.tolist(),
        "ends": traj.end_effectors.reshape(len(traj.t), -1).tolist(),
        "com": traj.center_of_mass.tolist(),
        "momentum": traj.momentum.tolist(),
        "angle": traj.base_angle.tolist() if traj.base_angle is not None else None,
        "torques": item.torques.tolist() if item.torques is not None else None,
    }
    if item.reference is not None and item.error is not None:
        columns["reference"], columns["error"] = item.reference.tolist(), item.error.tolist()
    return columns


def arm_state(columns: dict[str, list], k: int, t: float) -> ArmState:
    """Sample k of a motion's columns (:func:`_columns`) as ``pipeline.ArmState``."""
    (x0, y0, z0), (qx, qy, qz, qw) = columns["position"][k], columns["attitude"][k]
    (vx, vy, vz, wx, wy, wz), ends = columns["velocity"][k], columns["ends"][k]
    (px, py, pz, lx, ly, lz), (cx, cy, cz) = columns["momentum"][k], columns["com"][k]
    msg = ArmState(
        t=t,
        theta=columns["theta"][k],
        theta_rate=columns["theta_rate"][k],
        x0=x0,
        y0=y0,
        z0=z0,
        qx=qx,
        qy=qy,
        qz=qz,
        qw=qw,
        ee_x=ends[0],
        ee_y=ends[1],
        ee_z=ends[2],
        com_x=cx,
        com_y=cy,
        com_z=cz,
        momentum_x=px,
        momentum_y=py,
        momentum_z=pz,
        angular_momentum_x=lx,
        angular_momentum_y=ly,
        angular_momentum_z=lz,
        x0_rate=vx,
        y0_rate=vy,
        z0_rate=vz,
        omega_x=wx,
        omega_y=wy,
        omega_z=wz,
        end_effectors=ends,
    )
    if columns["angle"] is not None:
        msg.theta0 = columns["angle"][k]
    if "reference" in columns:
        (msg.reference_x, msg.reference_y, msg.reference_z) = columns["reference"][k]
        msg.tracking_error = columns["error"][k]
    return msg


class _NamedFile:
    """An unbuffered binary file whose failed writes raise ``OSError`` with the file's path."""

    def __init__(self, path: Path):
        self.path = path
        self._file = open(path, "wb", buffering=0)  # noqa: SIM115 (closed in close())

    def _named(self, exc: OSError) -> OSError:
        return OSError(exc.errno, exc.strerror, str(self.path))

    def write(self, data: bytes) -> int:
        view, done = memoryview(data), 0
        try:
            while done < len(view):  # an unbuffered write may take part of the data
                done += self._file.write(view[done:]) or 0
        except OSError as exc:
            raise self._named(exc) from None
        return done

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class McapRecorder:
    """run.mcap through foxglove-sdk; implements :class:`~pipeline.records.base.Recorder`."""

    def __init__(
        self,
        path: Path,
        body_names: Sequence[str],
        *,
        joint_names: Sequence[str] = (),
        start_ns: int = 0,
        metadata: dict[str, str] | None = None,
        attachments: Sequence[tuple[str, str, bytes]] = (),
        visuals: dict[str, list[Visual]] | None = None,
        body_parents: Sequence[int] = (),
        end_effector_bodies: Sequence[int] = (0,),
    ) -> None:
        """``start_ns``: the run's start (ns since the epoch), where the timeline's t = 0 lies, so that
        Foxglove shows the run's own date; ``metadata`` (a record named ``run``) and ``attachments``
        ((name, media type, bytes): the spec, the URDF) go into the file's summary; ``visuals`` (the URDF's,
        by body) draw the arm, a box along each body that has none. ``body_parents`` (the body each body hangs
        from, -1 for the base; default a chain) and ``end_effector_bodies`` (the body carrying each end effector;
        default the last) make the frame tree of a branching arm."""
        self.file = _NamedFile(Path(path))
        self.writer = Writer(cast(IO[bytes], self.file), compression=CompressionType.ZSTD)
        self.writer.start(profile="", library="pipeline (mcap)")
        self.body_names, self.joint_names = list(body_names), list(joint_names)
        self.body_parents = list(body_parents) or list(range(-1, len(self.body_names) - 1))
        self.end_effector_bodies = list(end_effector_bodies) if body_parents else [len(self.body_names) - 1]
        self.visuals = visuals or {}
        self.start_ns = int(start_ns)
        self._schemas: dict[str, int] = {}
        self._overview: tuple[str, ...] = ()
        self._overview_times: list[float] = []  #: when each line was added, on the timeline [s]
        self._motions: list[tuple[str, bool]] = []  #: (stage, tracked) of each motion written
        self._curves: list[fm.SceneEntity] = []  #: the joint plane's lines: the maps' contours, then the loops
        self._channels: dict[str, int] = {}
        if metadata is not None:
            run = {k: str(v) for k, v in metadata.items()} | {"start_ns": str(self.start_ns)}
            self.writer.add_metadata("run", run)
        for name, media_type, data in attachments:
            self.attach(name, media_type, data)

    @classmethod
    def from_context(cls, context: RecordingContext) -> McapRecorder:
        """run.mcap of a run (:class:`~pipeline.records.base.RecordingContext`)."""
        return cls(
            context.folder / "run.mcap",
            context.body_names,
            joint_names=context.joint_names,
            start_ns=context.start_ns,
            metadata=context.metadata,
            attachments=context.attachments,
            visuals=context.visuals,
            body_parents=context.body_parents,
            end_effector_bodies=context.end_effector_bodies,
        )

    def attach(self, name: str, media_type: str, data: bytes) -> None:
        """An attachment in the file's summary (a spec, a URDF, results.json), dated at the run's start."""
        self.writer.add_attachment(
            create_time=self.start_ns, log_time=self.start_ns, name=name, media_type=media_type, data=data
        )

    def _ns(self, t: float) -> int:
        """Log time [ns since the epoch] of timeline time t [s]."""
        return self.start_ns + round(t * 1e9)

    def _stamp(self, t: float) -> fm.Timestamp:
        ns = self._ns(t)
        return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    def _event(self, t: float, level: str, message: str) -> None:
        """A ``foxglove.Log`` on ``/events``: what happened at timeline time t."""
        log = fm.Log(
            timestamp=self._stamp(t),
            level=getattr(fm.LogLevel, level),
            message=message,
            name="pipeline",
            file="",
            line=0,
        )
        self._log("/events", "foxglove.Log", log.encode(), t)

    def _schema(self, name: str) -> int:
        if name not in self._schemas:
            if name.startswith("pipeline."):
                data = FILE_DESCRIPTOR_SET
            else:
                data = getattr(fm, name.removeprefix("foxglove.")).get_schema().data
            self._schemas[name] = self.writer.register_schema(name=name, encoding="protobuf", data=data)
        return self._schemas[name]

    def _log(
        self, topic: str, schema: str, payload: bytes, t: float, *, metadata: dict[str, str] | None = None
    ) -> None:
        if topic not in self._channels:
            self._channels[topic] = self.writer.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=self._schema(schema), metadata=metadata or {}
            )
        ns = self._ns(t)
        self.writer.add_message(channel_id=self._channels[topic], log_time=ns, data=payload, publish_time=ns)

    @singledispatchmethod
    def record(self, item: Record, t0: float) -> None:
        raise TypeError(f"McapRecorder cannot record {type(item).__name__}")

    @record.register
    def _(self, item: MapRecord, t0: float) -> None:
        maps = item.maps
        self._grid(maps, t0)
        self._curves = [
            self._lines_entity(name, lines, color, t0)
            for name, lines, color in (
                ("curvature_zero", maps.curvature_zero, (0, 0, 0)),
                ("singular_set", maps.singular_set, (0.8, 0, 0.8)),
            )
        ]
        self._plane(t0)

    @record.register
    def _(self, item: LoopCurves, t0: float) -> None:
        for k, (name, pts) in enumerate(item.loops.items()):
            self._curves.append(self._lines_entity(f"loop_{name}", [pts], _COLORS[(k + 1) % len(_COLORS)], t0))
        for k, (pts, clearance) in enumerate(item.traced):  # thin grey, the clearance [rad] in the metadata
            clear = [fm.KeyValuePair(key="clearance", value=repr(float(clearance)))]
            self._curves.append(
                self._lines_entity(f"traced_{k}", [pts], (0.55, 0.55, 0.6), t0, thickness=1.0, metadata=clear)
            )
        self._plane(t0)

    def _grid(self, maps: CurvatureMap, t0: float) -> None:
        """``/maps/grid``: F and the singularity margin at every grid point, with F's colour (as in run.rrd)."""
        axis = maps.axis
        step = float(axis[1] - axis[0])
        rgb = curvature_rgb8(maps.curvature)
        cells = np.zeros(maps.curvature.shape, dtype=GRID_CELL)
        cells["curvature"], cells["singularity"] = maps.curvature, maps.singularity
        for k, name in enumerate(("red", "green", "blue")):
            cells[name] = rgb[..., k]
        cells["alpha"] = 255
        fields = [
            fm.PackedElementField(name=name, offset=offset, type=GRID_TYPES[name])
            for name, offset in GRID_OFFSETS.items()
        ]
        grid = fm.Grid(
            timestamp=self._stamp(t0),
            frame_id="joint_plane",
            pose=fm.Pose(
                position=fm.Vector3(x=float(axis[0]) - step / 2, y=float(axis[0]) - step / 2, z=0.0),
                orientation=_yaw(0.0),
            ),
            column_count=len(axis),
            cell_size=fm.Vector2(x=step, y=step),
            row_stride=GRID_CELL.itemsize * len(axis),
            cell_stride=GRID_CELL.itemsize,
            fields=fields,
            data=cells.tobytes(),
        )
        meta = {
            "plane": json.dumps(list(maps.plane)),
            "axis": json.dumps(axis.tolist()),
            "start": json.dumps(maps.start),
        }
        self._log("/maps/grid", "foxglove.Grid", grid.encode(), t0, metadata=meta)

    def _plane(self, t0: float) -> None:
        plane = fm.FrameTransform(  # a scene of its own: a root frame apart from the arm's world
            timestamp=self._stamp(t0),
            parent_frame_id="maps",
            child_frame_id="joint_plane",
            translation=fm.Vector3(x=0.0, y=0.0, z=0.0),
            rotation=_yaw(0.0),
        )
        self._log("/maps/tf", "foxglove.FrameTransforms", fm.FrameTransforms(transforms=[plane]).encode(), t0)
        self._log("/maps/contours", "foxglove.SceneUpdate", fm.SceneUpdate(entities=self._curves).encode(), t0)

    def _lines_entity(
        self,
        name: str,
        lines: list[np.ndarray],
        color: tuple[float, float, float],
        t0: float,
        *,
        thickness: float = 2.0,
        metadata: list[fm.KeyValuePair] | None = None,
    ) -> fm.SceneEntity:
        prims = [
            fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip,
                pose=fm.Pose(position=fm.Vector3(x=0.0, y=0.0, z=0.0), orientation=_yaw(0.0)),
                thickness=thickness,
                scale_invariant=True,
                points=[fm.Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]) if len(p) > 2 else 0.0) for p in line],
                color=fm.Color(r=color[0], g=color[1], b=color[2], a=1.0),
            )
            for line in lines
        ]
        return fm.SceneEntity(
            timestamp=self._stamp(t0),
            frame_id="joint_plane",
            id=name,
            lines=prims,
            frame_locked=True,
            metadata=metadata,
        )

    @record.register
    def _(self, item: SearchRecord, t0: float) -> None:
        topic = f"/loop_search/{item.method}"
        meta = {"parameters": ",".join(item.parameter_names), "step": repr(item.step), "t0": repr(t0)}
        meta["quantity"] = item.quantity
        it = item.iterates
        for k in range(len(it.zeta)):
            msg = SearchIterate(iteration=k, params=it.params[k].tolist(), evaluations=it.evaluations[k])
            if isinstance(it, RotationIterates):  # the residual |log R*ᵀR_net| and the net rotation's vector [rad]
                msg.residual, msg.rotation[:] = it.zeta[k], it.rotation[k].tolist()
            else:
                msg.zeta, msg.abs_zeta = it.zeta[k], abs(it.zeta[k])
            self._log(topic, "pipeline.SearchIterate", msg.SerializeToString(), t0 + k * item.step, metadata=meta)

    @record.register
    def _(self, item: EventRecord, t0: float) -> None:
        self._event(t0 + item.at, item.level, item.text)

    @record.register
    def _(self, item: MotionRecord, t0: float) -> None:
        stage, traj = item.name, item.trajectory
        tracked = item.reference is not None and item.error is not None
        self._motions.append((stage, tracked))
        self._log(f"/{stage}/arm", "foxglove.SceneUpdate", self._arm_scene(stage, traj.frames[0], t0).encode(), t0)
        links = self._frame_tree(stage, traj.end_effectors.shape[1])
        meta = {"t0": repr(t0), "tracked": "true" if tracked else "false"}
        columns = _columns(item)
        for k, t in enumerate(traj.t.tolist()):
            self._sample(stage, links, columns, k, t=t, t0=t0, meta=meta)
        self._turns(stage, item, t0)
        end = t0 + float(traj.t[-1])
        deletions = [
            fm.SceneEntityDeletion(timestamp=self._stamp(end), type=fm.SceneEntityDeletionType.MatchingId, id=name)
            for name in self.body_names
        ]
        self._log(f"/{stage}/arm", "foxglove.SceneUpdate", fm.SceneUpdate(deletions=deletions).encode(), end)

    def _frame_tree(self, stage: str, ends: int) -> list[tuple[str, str]]:
        """(parent, child) of each frame of ``/S/tf``, in the order of a trajectory's frames: every body under
        the body it hangs from (the base under ``world``), then each end effector under its body."""
        bodies = [f"{stage}/{name}" for name in self.body_names]
        tips = [f"{stage}/end_effector"] + [f"{stage}/end_effector_{e + 1}" for e in range(1, ends)]
        links = [("world" if p < 0 else bodies[p], bodies[b]) for b, p in enumerate(self.body_parents)]
        return links + [(bodies[body], tip) for body, tip in zip(self.end_effector_bodies[:ends], tips)]

    def _sample(
        self,
        stage: str,
        links: list[tuple[str, str]],
        columns: dict[str, list],
        k: int,
        *,
        t: float,
        t0: float,
        meta: dict,
    ) -> None:
        """Sample k of a motion: its frame tree, its joint states and its state, at t0 + t on the timeline."""
        when = t0 + t
        stamp = self._stamp(when)
        transforms = [
            fm.FrameTransform(
                timestamp=stamp,
                parent_frame_id=parent,
                child_frame_id=child,
                translation=fm.Vector3(x=x, y=y, z=z),
                rotation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw),
            )
            for (parent, child), (x, y, z, qx, qy, qz, qw) in zip(links, columns["frames"][k])
        ]
        self._log(f"/{stage}/tf", "foxglove.FrameTransforms", fm.FrameTransforms(transforms=transforms).encode(), when)
        if self.joint_names:
            angles, rates = columns["theta"][k], columns["theta_rate"][k]
            if columns["torques"] is None:
                joints = [
                    fm.JointState(name=n, position=q, velocity=v) for n, q, v in zip(self.joint_names, angles, rates)
                ]
            else:
                efforts = columns["torques"][k]
                joints = [
                    fm.JointState(name=n, position=q, velocity=v, effort=e)
                    for n, q, v, e in zip(self.joint_names, angles, rates, efforts)
                ]
            states = fm.JointStates(timestamp=stamp, joints=joints)
            self._log(f"/{stage}/joint_states", "foxglove.JointStates", states.encode(), when)
        msg = arm_state(columns, k, t)
        self._log(f"/{stage}/state", "pipeline.ArmState", msg.SerializeToString(), when, metadata=meta)

    def _turns(self, stage: str, item: MotionRecord, t0: float) -> None:
        """``/S/per_cycle``: the base's turn over each whole cycle, at the cycle's end."""
        turns = item.turn_per_cycle
        if turns is None or item.period is None:
            return
        for k, turn in enumerate(turns.tolist()):
            if isinstance(turn, list):  # a spatial base: the rotation vector and its angle
                x, y, z = turn
                msg = CycleChange(cycle=k, rotation_x=x, rotation_y=y, rotation_z=z, angle=float(np.linalg.norm(turn)))
            else:
                msg = CycleChange(cycle=k, theta0_change=turn)
            when = t0 + item.period * (k + 1)
            meta = {"period": repr(item.period)}
            self._log(f"/{stage}/per_cycle", "pipeline.CycleChange", msg.SerializeToString(), when, metadata=meta)

    def _arm_scene(self, stage: str, frames: np.ndarray, t0: float) -> fm.SceneUpdate:
        """``/S/arm``: each body's URDF visuals, locked to its frame; a body without any is drawn as a plate (the
        base) or as lines to the frames it carries (``frames``: the first sample's, :func:`child_offsets`)."""
        offsets = child_offsets(frames, self.body_parents, self.end_effector_bodies)
        entities = []
        for b, name in enumerate(self.body_names):
            shapes = self._primitives(b, name, offsets[b])
            entities.append(
                fm.SceneEntity(
                    timestamp=self._stamp(t0), frame_id=f"{stage}/{name}", id=name, frame_locked=True, **shapes
                )
            )
        return fm.SceneUpdate(entities=entities)

    def _primitives(self, b: int, name: str, offsets: list[np.ndarray]) -> dict[str, Any]:
        """The body's URDF visuals as Foxglove primitives; without any, a plate (the base, as wide as its
        reach to its first child) or lines from its origin to each frame it carries."""
        fallback = _COLORS[b % len(_COLORS)]
        shapes: dict[str, Any] = {"cubes": [], "cylinders": [], "spheres": [], "lines": []}
        for v in self.visuals.get(name, []):
            r, g, bl, a = v.rgba if v.rgba is not None else (*fallback, 1.0)
            pose = fm.Pose(
                position=fm.Vector3(x=v.position[0], y=v.position[1], z=v.position[2]),
                orientation=fm.Quaternion(x=v.quaternion[0], y=v.quaternion[1], z=v.quaternion[2], w=v.quaternion[3]),
            )
            size = fm.Vector3(x=v.size[0], y=v.size[1], z=v.size[2])
            color = fm.Color(r=r, g=g, b=bl, a=a)
            if v.shape == "box":
                shapes["cubes"].append(fm.CubePrimitive(pose=pose, size=size, color=color))
            elif v.shape == "cylinder":
                shapes["cylinders"].append(
                    fm.CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color)
                )
            else:
                shapes["spheres"].append(fm.SpherePrimitive(pose=pose, size=size, color=color))
        if any(shapes.values()):
            return shapes
        color = fm.Color(r=fallback[0], g=fallback[1], b=fallback[2], a=1.0)
        origin = fm.Pose(position=fm.Vector3(x=0.0, y=0.0, z=0.0), orientation=_yaw(0.0))
        if b == 0:
            reach = float(np.linalg.norm(offsets[0])) if offsets else 0.5
            size = fm.Vector3(x=2 * reach, y=2 * reach, z=0.1)
            shapes["cubes"].append(fm.CubePrimitive(pose=origin, size=size, color=color))
            return shapes
        for end in offsets:
            x, y, z = (float(v) for v in end)
            points = [fm.Point3(x=0.0, y=0.0, z=0.0), fm.Point3(x=x, y=y, z=z)]
            shapes["lines"].append(
                fm.LinePrimitive(
                    type=fm.LinePrimitiveLineType.LineStrip,
                    pose=origin,
                    thickness=0.06,
                    scale_invariant=False,
                    points=points,
                    color=color,
                )
            )
        return shapes

    @record.register
    def _(self, item: ResultsRecord, t0: float) -> None:
        self.attach("results.json", "application/json", item.document)  # the results as they stand: this run's status

    @record.register
    def _(self, item: SummaryRecord, t0: float) -> None:
        self._overview = item.lines  # the last one stands: written with the file's summary
        self._overview_times.append(t0)

    def close(self) -> None:
        try:
            if self._overview:  # what ran and its headline numbers, as the metadata record ``overview``
                lines = {f"{k:02d}": line for k, line in enumerate(self._overview)}
                times = {f"{k:02d}.t": repr(t) for k, t in enumerate(self._overview_times)}
                self.writer.add_metadata("overview", lines | times)
            self.writer.finish()
        finally:
            self.file.close()
        self._write_layout()

    def _write_layout(self) -> None:
        """``foxglove_layout.json`` beside the file: a Foxglove layout for the topics it holds."""

        stages = [s for s, _ in self._motions]
        tracked = dict(self._motions).get("tracking/C_W", bool(self._motions and self._motions[-1][1]))
        document = layout(stages, len(self.joint_names), tracked)
        path = self.file.path.with_name("foxglove_layout.json")
        path.write_text(json.dumps(document, indent=1, ensure_ascii=False) + "\n")
