"""What recorders record, and the one protocol every recorder implements.

The runner turns each stage's result into a few **record items** (plain data that already
exist in the results: a trajectory, the search iterates, the maps, loops drawn in the joint
plane) and lays them on one timeline; every recorder receives the same items with their start
times. A recorder draws or writes; it never computes physics, and it never sees a stage result.
A new recorder is one module with a class that implements :class:`Recorder`, and one line in
:data:`pipeline.registry.RECORDERS` (or a factory handed to :func:`pipeline.run.runner.run_spec`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ..results.maps import CurvatureMap
    from ..results.rotation_search import RotationIterates
    from ..results.search import SearchIterates
    from ..results.spatial_tracking import SpatialSingularityStop
    from ..results.tracking import SingularityStop
    from ..results.trajectory import Trajectory
    from .visuals import Visual


@dataclass(frozen=True)
class MotionRecord:
    """A motion of the whole system (a simulated or tracked cycle sequence)."""

    name: str  #: "simulation/initial", "tracking/C_W", ...
    trajectory: Trajectory
    reference: np.ndarray | None = None  #: (T, 3) the tracked path x_d, m
    error: np.ndarray | None = None  #: (T,) ‖x_E − x_d‖, m
    stop: SingularityStop | SpatialSingularityStop | None = None  #: where a dynamic singularity ended it
    period: float | None = None  #: s per cycle
    #: the base's turn over each whole cycle [rad]: (cycles,) Δθ0 of a planar base, (cycles, 3) the
    #: rotation vector of a spatial one
    turn_per_cycle: np.ndarray | None = None
    torques: np.ndarray | None = None  #: (T, n) joint torques [N·m] of a plant driven by torques (MuJoCo)


@dataclass(frozen=True)
class EventRecord:
    """A notable event, said in words: the selected loop, a search that did not converge."""

    text: str
    level: str = "Info"  #: "Info", "Warning" or "Error"
    at: float = 0.0  #: when, in seconds after the item's start on the timeline


@dataclass(frozen=True)
class SearchRecord:
    """The iterates of one loop search."""

    method: str
    iterates: SearchIterates | RotationIterates  #: its ``zeta``: the residual the search drives to zero, per iterate
    parameter_names: tuple[str, ...]
    step: float  #: timeline seconds per iterate
    quantity: str = "|ζ|"  #: what the residual's size is: |ζ| (planar) or |log R*ᵀR_net| (spatial) [rad]


@dataclass(frozen=True)
class MapRecord:
    """The maps of Fig. 2."""

    maps: CurvatureMap


@dataclass(frozen=True)
class LoopCurves:
    """Loops drawn in the joint plane (x = θ_p, y = θ_q): the key loops by name, and the traced set's
    loops with their clearance (drawn thin, unnamed, coloured by clearance)."""

    loops: dict[str, np.ndarray]  #: name → (N, 2) points [rad] (a loop in three joints: (N, 3))
    traced: tuple[tuple[np.ndarray, float], ...] = ()  #: ((N, 2) points [rad], clearance [rad]) per loop


@dataclass(frozen=True)
class ResultsRecord:
    """results.json as the run ends (its status is the run's): a recorder that keeps it (run.mcap attaches it)
    does so; the others pass it by."""

    document: bytes  #: the JSON text, UTF-8


@dataclass(frozen=True)
class SummaryRecord:
    """What ran and its headline numbers, in words: a line for the run, then one per finished stage
    (each replaces the last: the overview as it stands)."""

    lines: tuple[str, ...]


Record = MotionRecord | SearchRecord | MapRecord | LoopCurves | EventRecord | SummaryRecord | ResultsRecord


@dataclass(frozen=True)
class RecordingContext:
    """What a recorder of a run is built from (:meth:`Recorder.from_context`; :data:`pipeline.registry.RECORDERS`):
    where the run's records go, its clock and identity, and the arm it draws. Plain data: a recorder in a
    process of its own is sent it."""

    folder: Path  #: the run directory
    run_id: str
    start_ns: int  #: the run's start (ns since the epoch): the timeline's t = 0
    urdf: Path  #: the model's URDF
    body_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    body_parents: tuple[int, ...]  #: the body each body hangs from (-1 for the base)
    end_effector_bodies: tuple[int, ...]  #: the body that carries each end effector
    visuals: dict[str, list[Visual]] = field(default_factory=dict)  #: the URDF's visuals, by body
    metadata: dict[str, str] = field(default_factory=dict)  #: the run's identity and versions
    attachments: tuple[tuple[str, str, bytes], ...] = ()  #: (name, media type, bytes): the spec, the URDFs
    rerun: str = "save"  #: the Rerun sink: save, spawn or connect
    rerun_url: str | None = None
    flush_timeout: float = 60.0  #: s a stream's flush may wait (:data:`~pipeline.records.sinks.FLUSH_TIMEOUT`)


class Recorder(Protocol):
    """Receives every record item of a run at its start time on the run's timeline. A recorder of the registry
    (:data:`pipeline.registry.RECORDERS`) is a class with a classmethod ``from_context(context)``."""

    def record(self, item: Record, t0: float) -> None:
        """Record ``item``, whose timeline starts at ``t0`` [s]."""
        ...

    def close(self) -> None:
        """Finish the file or stream (called once, also after a failure)."""
        ...
