"""run.mcap: every trajectory of every stage, for Foxglove and Rerun.

Written with foxglove-sdk (one ``foxglove.Context`` per run, protobuf encoding, zstd chunks).
Topics, per stage ``S`` (``simulation/initial``, ``simulation/converged``, ``tracking/C_W``,
``tracking/circle``):

- ``/S/tf`` — ``foxglove.FrameTransforms``: world → ``S/<body>`` for every body frame, and
  world → ``S/end_effector``;
- ``/S/arm`` — ``foxglove.SceneUpdate``: a cube per body, locked to its frame;
- ``/S/state`` — ``pipeline.ArmState``: θ, θ̇, base pose, end effector, CoM, momentum
  (and for tracking the reference and the error);
- ``/loop_search/<method>`` — ``pipeline.SearchIterate`` per iterate (the channel's metadata
  ``parameters`` names the entries of ``params``);
- ``/maps/contours`` — ``foxglove.SceneUpdate`` in frame ``joint_plane`` (x = θ_p, y = θ_q):
  F = 0 (black), det J_G = 0 (magenta), the loops.

Stages follow one another on one timeline starting at t = 0 (the runner gives each item its start).
The writer is closed in ``close()``, which the runner calls in ``finally``: the file always has
its footer.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import singledispatchmethod
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
from foxglove import channels as fch
from foxglove import messages as fm

from .base import LoopCurves, MapRecord, MotionRecord, Record, SearchRecord
from .messages import FILE_DESCRIPTOR_SET, ArmState, SearchIterate

_COLORS = [(0.6, 0.6, 0.65), (0.2, 0.4, 0.8), (0.9, 0.5, 0.1), (0.2, 0.7, 0.3), (0.7, 0.2, 0.6)]


def _ns(t: float) -> int:
    return round(t * 1e9)


def _stamp(t: float) -> fm.Timestamp:
    ns = _ns(t)
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _yaw(angle: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=float(np.sin(angle / 2)), w=float(np.cos(angle / 2)))


def body_lengths(link_poses: np.ndarray, end_effector: np.ndarray) -> np.ndarray:
    """Drawing length of each body: from its frame origin to the next frame (or the end effector)."""
    ends = np.vstack([link_poses[1:, :2], end_effector[None]])
    return np.linalg.norm(ends - link_poses[:, :2], axis=1)


class McapRecorder:
    """run.mcap through foxglove-sdk; implements :class:`~pipeline.records.base.Recorder`."""

    def __init__(self, path: Path, body_names: Sequence[str]) -> None:
        self.context = foxglove.Context()
        self.writer = foxglove.open_mcap(str(path), context=self.context)
        self.body_names = list(body_names)
        self._schema = {
            name: foxglove.Schema(name=f"pipeline.{name}", encoding="protobuf", data=FILE_DESCRIPTOR_SET)
            for name in ("ArmState", "SearchIterate")
        }
        self._channels: dict[str, object] = {}
        self._curves: list = []  #: the scene entities of the joint plane, redrawn as loops are added

    def _raw(self, topic: str, kind: str, metadata: dict[str, str] | None = None) -> Any:
        if topic not in self._channels:
            self._channels[topic] = foxglove.Channel(
                topic, schema=self._schema[kind], message_encoding="protobuf", context=self.context, metadata=metadata
            )
        return self._channels[topic]

    def _typed(self, topic: str, cls: type) -> Any:
        if topic not in self._channels:
            self._channels[topic] = cls(topic, context=self.context)
        return self._channels[topic]

    @singledispatchmethod
    def record(self, item: Record, t0: float) -> None:
        raise TypeError(f"McapRecorder cannot record {type(item).__name__}")

    @record.register
    def _(self, item: MapRecord, t0: float) -> None:
        maps = item.maps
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
        self._plane(t0)

    def _plane(self, t0: float) -> None:
        self._typed("/maps/contours", fch.SceneUpdateChannel).log(
            fm.SceneUpdate(entities=self._curves), log_time=_ns(t0)
        )

    @staticmethod
    def _lines_entity(
        name: str, lines: list[np.ndarray], color: tuple[float, float, float], t0: float
    ) -> fm.SceneEntity:
        prims = [
            fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip,
                pose=fm.Pose(position=fm.Vector3(x=0.0, y=0.0, z=0.0), orientation=_yaw(0.0)),
                thickness=2.0,
                scale_invariant=True,
                points=[fm.Point3(x=float(x), y=float(y), z=0.0) for x, y in line],
                color=fm.Color(r=color[0], g=color[1], b=color[2], a=1.0),
            )
            for line in lines
        ]
        return fm.SceneEntity(timestamp=_stamp(t0), frame_id="joint_plane", id=name, lines=prims, frame_locked=True)

    @record.register
    def _(self, item: SearchRecord, t0: float) -> None:
        channel = self._raw(
            f"/loop_search/{item.method}", "SearchIterate", {"parameters": ",".join(item.parameter_names)}
        )
        it = item.iterates
        for k in range(len(it.zeta)):
            msg = SearchIterate(
                iteration=k,
                params=it.params[k].tolist(),
                zeta=it.zeta[k],
                abs_zeta=abs(it.zeta[k]),
                evaluations=it.evaluations[k],
            )
            channel.log(msg.SerializeToString(), log_time=_ns(t0 + k * item.step))

    @record.register
    def _(self, item: MotionRecord, t0: float) -> None:
        stage, traj, reference, error = item.name, item.trajectory, item.reference, item.error
        tf = self._typed(f"/{stage}/tf", fch.FrameTransformsChannel)
        state = self._raw(f"/{stage}/state", "ArmState")
        lengths = body_lengths(traj.link_poses[0], traj.end_effector[0])
        cubes = []
        for b, (name, length) in enumerate(zip(self.body_names, lengths)):
            color = _COLORS[b % len(_COLORS)]
            size = (2 * length, 2 * length, 0.1) if b == 0 else (length, 0.06, 0.06)
            center = 0.0 if b == 0 else length / 2
            cubes.append(
                fm.SceneEntity(
                    timestamp=_stamp(t0),
                    frame_id=f"{stage}/{name}",
                    id=name,
                    frame_locked=True,
                    cubes=[
                        fm.CubePrimitive(
                            pose=fm.Pose(position=fm.Vector3(x=center, y=0.0, z=0.0), orientation=_yaw(0.0)),
                            size=fm.Vector3(x=size[0], y=size[1], z=size[2]),
                            color=fm.Color(r=color[0], g=color[1], b=color[2], a=1.0),
                        )
                    ],
                )
            )
        self._typed(f"/{stage}/arm", fch.SceneUpdateChannel).log(fm.SceneUpdate(entities=cubes), log_time=_ns(t0))
        for k, t in enumerate(traj.t):
            when = t0 + float(t)
            stamp = _stamp(when)
            transforms = [
                fm.FrameTransform(
                    timestamp=stamp,
                    parent_frame_id="world",
                    child_frame_id=f"{stage}/{name}",
                    translation=fm.Vector3(x=float(p[0]), y=float(p[1]), z=0.0),
                    rotation=_yaw(float(p[2])),
                )
                for name, p in zip(self.body_names, traj.link_poses[k])
            ]
            ee = traj.end_effector[k]
            transforms.append(
                fm.FrameTransform(
                    timestamp=stamp,
                    parent_frame_id="world",
                    child_frame_id=f"{stage}/end_effector",
                    translation=fm.Vector3(x=float(ee[0]), y=float(ee[1]), z=0.0),
                    rotation=_yaw(0.0),
                )
            )
            tf.log(fm.FrameTransforms(transforms=transforms), log_time=_ns(when))
            msg = ArmState(
                t=float(t),
                theta=traj.theta[k].tolist(),
                theta_rate=traj.theta_rate[k].tolist(),
                x0=traj.base[k, 0],
                y0=traj.base[k, 1],
                theta0=traj.base[k, 2],
                ee_x=ee[0],
                ee_y=ee[1],
                com_x=traj.center_of_mass[k, 0],
                com_y=traj.center_of_mass[k, 1],
                momentum_x=traj.momentum[k, 0],
                momentum_y=traj.momentum[k, 1],
                angular_momentum_z=traj.momentum[k, 2],
            )
            if reference is not None and error is not None:
                msg.reference_x, msg.reference_y, msg.tracking_error = reference[k, 0], reference[k, 1], error[k]
            state.log(msg.SerializeToString(), log_time=_ns(when))

    def close(self) -> None:
        self.writer.close()
