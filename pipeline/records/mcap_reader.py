"""run.mcap read back into the record items that wrote it, decoded with the file's own schemas.

Every message is decoded from the protobuf schema embedded in the file (``mcap-protobuf-support``),
and the items are rebuilt from them, so a recorder fed these items draws what it drew during the
run (:func:`pipeline.run.replay.replay` feeds them to the Rerun recorder):

- ``/maps/grid`` (``foxglove.Grid``: F and the singularity margin) and the lines of the first
  ``/maps/contours`` → :class:`~pipeline.records.base.MapRecord`; the ``loop_*`` entities of the last
  ``/maps/contours`` → :class:`~pipeline.records.base.LoopCurves`;
- ``/loop_search/<method>`` (``pipeline.SearchIterate``) → :class:`~pipeline.records.base.SearchRecord`;
- ``/S/state`` (``pipeline.ArmState``), ``/S/tf`` (the chain of ``foxglove.FrameTransforms``) and
  ``/S/per_cycle`` (``pipeline.CycleChange``) → :class:`~pipeline.records.base.MotionRecord`;
- ``/events`` (``foxglove.Log``) → :class:`~pipeline.records.base.EventRecord`.

Times on the timeline come from the channels' ``t0`` metadata and the messages' own ``t`` where
they exist (exact), else from log times less the run's ``start_ns``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from ..results.maps import CurvatureMap
from ..results.rotation_search import RotationIterates
from ..results.search import SearchIterates
from ..results.trajectory import Trajectory
from .base import EventRecord, LoopCurves, MapRecord, MotionRecord, Record, SearchRecord, SummaryRecord
from .mcap import GRID_CELL

_LEVELS = {2: "Info", 3: "Warning", 4: "Error", 5: "Error"}
_RANK = {MapRecord: 0, SearchRecord: 1, LoopCurves: 2, EventRecord: 3, MotionRecord: 4}


@dataclass
class RecordedRun:
    """What run.mcap holds, as record items on the run's timeline."""

    metadata: dict[str, str]  #: the ``run`` metadata record
    attachments: dict[str, bytes]  #: name → bytes (spec.toml, the URDF, …)
    joint_names: list[str]
    items: list[tuple[float, Record]]  #: (start time [s], item), in the order they were recorded
    #: the arm's frame tree as the first motion's ``/S/tf`` gives it: body names, each body's parent (-1 for the
    #: base), each end effector's body; None where the file holds no motion
    frame_tree: tuple[tuple[str, ...], tuple[int, ...], tuple[int, ...]] | None = None

    @property
    def urdf(self) -> tuple[str, bytes]:
        """The model's URDF attachment: (file name, bytes)."""
        for name, data in self.attachments.items():
            if name.endswith(".urdf") and name != "plant.urdf":
                return name, data
        raise KeyError("run.mcap has no URDF attachment")


@dataclass
class _Motion:
    t0: float = 0.0
    tracked: bool = False
    states: list[Any] = field(default_factory=list)
    frames: list[list[list[float]]] = field(default_factory=list)  #: per sample, each frame in its parent's
    turns: list[Any] = field(default_factory=list)  #: per cycle, Δθ0 (planar) or the rotation vector (spatial)
    period: float | None = None
    torques: list[list[float]] = field(default_factory=list)  #: the joints' efforts, where a plant had torques


def _frames(transforms: list[Any]) -> list[list[float]]:
    """Each frame of one message of a stage's frame tree in its parent's: position and quaternion (x, y, z, w)."""
    return [
        [
            tf.translation.x,
            tf.translation.y,
            tf.translation.z,
            tf.rotation.x,
            tf.rotation.y,
            tf.rotation.z,
            tf.rotation.w,
        ]
        for tf in transforms
    ]


def _motion(stage: str, m: _Motion) -> MotionRecord:
    st = m.states
    ends = np.array([list(s.end_effectors) for s in st])
    planar = all(s.HasField("theta0") for s in st)
    traj = Trajectory(
        t=np.array([s.t for s in st]),
        theta=np.array([list(s.theta) for s in st]),
        theta_rate=np.array([list(s.theta_rate) for s in st]),
        base_position=np.array([[s.x0, s.y0, s.z0] for s in st]),
        base_attitude=np.array([[s.qx, s.qy, s.qz, s.qw] for s in st]),
        base_velocity=np.array([[s.x0_rate, s.y0_rate, s.z0_rate, s.omega_x, s.omega_y, s.omega_z] for s in st]),
        end_effectors=ends.reshape(len(st), -1, 3),
        center_of_mass=np.array([[s.com_x, s.com_y, s.com_z] for s in st]),
        frames=np.array(m.frames),
        momentum=np.array(
            [
                [
                    s.momentum_x,
                    s.momentum_y,
                    s.momentum_z,
                    s.angular_momentum_x,
                    s.angular_momentum_y,
                    s.angular_momentum_z,
                ]
                for s in st
            ]
        ),
        kept_momentum=np.zeros(6),
        base_angle=np.array([s.theta0 for s in st]) if planar else None,
    )
    reference = np.array([[s.reference_x, s.reference_y, s.reference_z] for s in st]) if m.tracked else None
    error = np.array([s.tracking_error for s in st]) if m.tracked else None
    turns = np.array(m.turns) if m.period is not None else None
    torques = np.array(m.torques) if m.torques else None
    return MotionRecord(stage, traj, reference, error, None, m.period, turns, torques)


def _lines(entity: Any) -> list[np.ndarray]:
    """An entity's line strips (N, 2), or (N, 3) where they leave the plane z = 0 (a loop in three joints)."""
    strips = [np.array([[p.x, p.y, p.z] for p in line.points]) for line in entity.lines]
    return [strip if strip.size and np.any(strip[:, 2] != 0) else strip[:, :2] for strip in strips]


class UnreadableRecord(ValueError):
    """A channel of the file whose messages do not decode into the records that write it."""


@dataclass
class _Cursor:
    """Where the reader is, for the message of an error."""

    where: str = "the file's metadata and attachments"

    def __call__(self, topic: str) -> None:
        self.where = f"channel {topic}"


def read_run(path: str | Path) -> RecordedRun:
    """Decode ``path`` (a run.mcap) into the record items of the run.

    Raises :class:`UnreadableRecord` naming the channel where a schema, a message or a channel's
    metadata is not what the run writes (a damaged or crafted file)."""
    cursor = _Cursor()
    try:
        return _read_run(path, cursor)
    except UnreadableRecord:
        raise
    except Exception as exc:
        raise UnreadableRecord(f"{cursor.where}: {type(exc).__name__}: {exc}") from None


def _read_run(path: str | Path, at: _Cursor) -> RecordedRun:
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        metadata: dict[str, str] = {}
        overview: list[tuple[str, float]] = []  #: (line, when it was added [s])
        for record in reader.iter_metadata():
            if record.name == "run":
                metadata = dict(record.metadata)
            elif record.name == "overview":
                keys = sorted(k for k in record.metadata if not k.endswith(".t"))
                overview = [(record.metadata[k], float(record.metadata.get(f"{k}.t", "0"))) for k in keys]
        attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
        reading = _Reading(int(metadata.get("start_ns", "0")))
        for schema, channel, message in reader.iter_messages():
            at(channel.topic)
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            if decoders[channel.id] is None:
                raise UnreadableRecord(f"channel {channel.topic}: no decoder for encoding {channel.message_encoding!r}")
            reading.take(channel, message.log_time, decoders[channel.id](message.data))
    items = reading.items(at)
    # the overview as the run sent it: a line at a time (its last state is the file's metadata)
    said = tuple(line for line, _ in overview)
    items += [(t, SummaryRecord(said[: k + 1])) for k, (_, t) in enumerate(overview)]
    return RecordedRun(metadata, attachments, reading.joint_names, items, reading.frame_tree())


class _Reading:
    """The messages of a run.mcap as they are read, channel by channel, and the record items they make."""

    def __init__(self, start_ns: int):
        self.start_ns = start_ns
        self.events: list[tuple[float, Record]] = []
        self.motions: dict[str, _Motion] = {}
        self.searches: dict[str, tuple[dict[str, str], SearchIterates | RotationIterates]] = {}
        self.grid: tuple[float, Any, dict[str, str]] | None = None
        self.contours: list[tuple[float, Any]] = []
        self.joint_names: list[str] = []
        self.links: list[tuple[str, str]] | None = None  #: (parent, child) frame ids of the first ``/S/tf``
        self.tools = 0  #: end effectors of the first state read

    def take(self, channel: Any, log_time: int, decoded: Any) -> None:
        """One decoded message of ``channel``, logged at ``log_time`` [ns since the epoch]."""
        topic, when = channel.topic, (log_time - self.start_ns) / 1e9
        if topic == "/events":
            self.events.append((when, EventRecord(decoded.message, _LEVELS.get(int(decoded.level), "Info"))))
        elif topic == "/maps/grid":
            self.grid = when, decoded, dict(channel.metadata)
        elif topic == "/maps/contours":
            self.contours.append((when, decoded))
        elif topic.startswith("/loop_search/"):
            spatial = decoded.HasField("residual")  # a spatial search's residual and net rotation
            _, iterates = self.searches.setdefault(
                topic, (dict(channel.metadata), RotationIterates() if spatial else SearchIterates())
            )
            params = np.array(list(decoded.params))
            if isinstance(iterates, RotationIterates):
                iterates.add(params, np.array(list(decoded.rotation)), decoded.residual, decoded.evaluations)
            else:
                iterates.add(params, decoded.zeta, decoded.evaluations)
        elif topic.count("/") >= 3:
            stage, kind = topic[1:].rsplit("/", 1)
            self._motion(self.motions.setdefault(stage, _Motion()), kind, channel, decoded)

    def _motion(self, m: _Motion, kind: str, channel: Any, decoded: Any) -> None:
        if kind == "state":
            m.t0, m.tracked = float(channel.metadata["t0"]), channel.metadata.get("tracked") == "true"
            m.states.append(decoded)
            self.tools = self.tools or len(decoded.end_effectors) // 3
        elif kind == "tf":
            if self.links is None:
                self.links = [(t.parent_frame_id, t.child_frame_id) for t in decoded.transforms]
            m.frames.append(_frames(list(decoded.transforms)))
        elif kind == "per_cycle":
            m.period = float(channel.metadata["period"])
            spatial = decoded.HasField("angle")
            rotation = [decoded.rotation_x, decoded.rotation_y, decoded.rotation_z]
            m.turns.append(rotation if spatial else decoded.theta0_change)
        elif kind == "joint_states":
            if not self.joint_names:
                self.joint_names = [j.name for j in decoded.joints]
            if decoded.joints and decoded.joints[0].HasField("effort"):
                m.torques.append([j.effort for j in decoded.joints])

    def frame_tree(self) -> tuple[tuple[str, ...], tuple[int, ...], tuple[int, ...]] | None:
        """Body names, parents and end effectors' bodies of the first ``/S/tf``: its frames are every body under
        the one it hangs from (the base under ``world``), then the end effectors under theirs."""
        if self.links is None or not self.tools:
            return None
        children = [child for _, child in self.links]
        bodies = len(children) - self.tools
        index = {child: k for k, child in enumerate(children[:bodies])}
        names = tuple(child.rsplit("/", 1)[-1] for child in children[:bodies])
        parents = tuple(index.get(parent, -1) for parent, _ in self.links[:bodies])
        return names, parents, tuple(index.get(parent, 0) for parent, _ in self.links[bodies:])

    def items(self, at: _Cursor) -> list[tuple[float, Record]]:
        """Every item read, in the order the run recorded them (by start time, then kind)."""
        items = list(self.events) + self._maps(at)
        for topic, (meta, iterates) in self.searches.items():
            at(topic)
            names = tuple(meta["parameters"].split(",")) if meta.get("parameters") else ()
            method, step = topic.removeprefix("/loop_search/"), float(meta["step"])
            search = SearchRecord(method, iterates, names, step, meta.get("quantity", "|ζ|"))
            items.append((float(meta["t0"]), search))
        for stage, m in self.motions.items():
            at(f"/{stage}/state")
            if m.states:
                items.append((m.t0, _motion(stage, m)))
        items.sort(key=lambda item: (item[0], _RANK[type(item[1])]))
        return items

    def _maps(self, at: _Cursor) -> list[tuple[float, Record]]:
        """The map (the grid and the first contours) and the loops over it (the last contours)."""
        if not self.contours:
            return []
        if self.grid is None:  # loops without a map (a spatial arm's, in the joints they move)
            return self._loops()
        at("/maps/grid")
        grid_when, g, meta = self.grid
        axis = np.array(json.loads(meta["axis"]))
        cells = np.frombuffer(g.data, dtype=GRID_CELL).reshape(-1, len(axis))
        lines = {e.id: _lines(e) for e in self.contours[0][1].entities}
        maps = CurvatureMap(
            plane=tuple(json.loads(meta["plane"])),
            axis=axis,
            curvature=cells["curvature"].copy(),
            singularity=cells["singularity"].copy(),
            curvature_zero=lines.get("curvature_zero", []),
            singular_set=lines.get("singular_set", []),
            start=tuple(json.loads(meta["start"])),
        )
        return [(grid_when, MapRecord(maps)), *self._loops()]

    def _loops(self) -> list[tuple[float, Record]]:
        """The loops of the last contours (the key loops and the traced ones with their clearance)."""
        out: list[tuple[float, Record]] = []
        when, last = self.contours[-1]
        loops = {e.id.removeprefix("loop_"): _lines(e)[0] for e in last.entities if e.id.startswith("loop_")}
        traced = tuple(
            (_lines(e)[0], float(next((m.value for m in e.metadata if m.key == "clearance"), "nan")))
            for e in last.entities
            if e.id.startswith("traced_")
        )
        if loops or traced:
            out.append((when, LoopCurves(loops, traced)))
        return out


__all__ = ["RecordedRun", "UnreadableRecord", "read_run"]
