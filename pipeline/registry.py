"""The pipeline's extension points, by name: tracking laws, engines (plants), recorders.

A :class:`Registry` maps a name (what a spec or a command line says) to an implementation, given as
the object itself or as ``"module:attribute"``, which is imported the first time it is asked for:
so naming what exists (a spec's choices, ``python -m pipeline keys``) imports nothing, and a spec
is validated without the stages, Pinocchio or the recorders' SDKs. A new implementation is one
module and one line here, or :meth:`Registry.register` at run time (a script's own law, recorder
or plant). Loop families have their registry beside them (:data:`pipeline.loops.FAMILIES`).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from typing import Any


class Registry(Mapping[str, Any]):
    """Names of one kind of extension (``kind``: for messages) and what each stands for."""

    def __init__(self, kind: str, entries: dict[str, Any], about: dict[str, str] | None = None):
        self.kind = kind
        self._entries = dict(entries)
        self._about = dict(about or {})

    def __getitem__(self, name: str) -> Any:
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attribute = entry.partition(":")
            entry = self._entries[name] = getattr(importlib.import_module(module), attribute)
        return entry

    def __contains__(self, name: object) -> bool:
        return name in self._entries  # without importing what it names

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def path(self, name: str) -> str | None:
        """``"module:attribute"`` of an entry not imported yet (a process of its own can import it), else None."""
        entry = self._entries[name]
        return entry if isinstance(entry, str) else None

    def about(self, name: str) -> str | None:
        """What an entry is or makes, in a few words (for messages), where the registry says."""
        return self._about.get(name)

    def register(self, name: str, entry: Any, about: str | None = None) -> None:
        """Add (or replace) ``name``: an object, or ``"module:attribute"``; ``about``: what it is, in words."""
        self._entries[name] = entry
        if about is not None:
            self._about[name] = about

    def unregister(self, name: str) -> None:
        del self._entries[name]

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._entries)})"


#: tracking laws (:class:`~pipeline.motion.laws.TrackingLaw`), by ``tracking.law``
LAWS = Registry(
    "tracking law",
    {"pseudoinverse": "pipeline.motion.laws:Pseudoinverse", "repetitive": "pipeline.motion.repetitive:Repetitive"},
)

#: engines that run a loop's cycles on a plant (:class:`~pipeline.stages.plants.Engine`), by
#: ``simulation.engine`` and ``plant.engine``
ENGINES = Registry(
    "engine",
    {"kinematic": "pipeline.stages.plants:KinematicEngine", "mujoco": "pipeline.stages.dynamics:MujocoEngine"},
)

#: recorders of a run (:class:`~pipeline.records.base.Recorder`), each built from the run's
#: :class:`~pipeline.records.base.RecordingContext` (``from_context``) in a process of its own; ``about``: the file
RECORDERS = Registry(
    "recorder",
    {"mcap": "pipeline.records.mcap:McapRecorder", "rerun": "pipeline.records.rerun:RerunRecorder"},
    about={"mcap": "run.mcap", "rerun": "run.rrd"},
)
