"""The atlas streamed to a running Rerun viewer as rows arrive (``--rerun connect``).

Logging only: each batch's rows are classified into the atlas grid (:mod:`pipeline.sweep.atlas`)
and the image is sent again, on the ``tasks_done`` timeline, so the viewer shows it filling in.
"""

from __future__ import annotations

from typing import Any

from ..records.sinks import close_stream, open_stream
from ..run.spec import Spec
from .atlas import add_rows, atlases_with_lines
from .outputs import atlas_view, log_atlas, top_clearance


class LiveAtlas:
    """Streams the growing atlas of an atlas sweep (nothing for other sweeps)."""

    def __init__(self, spec: Spec, sweep_id: str, mode: str, url: str | None):

        self.spec = spec
        self.atlases = atlases_with_lines(spec, [])
        self.rec = open_stream("pipeline", sweep_id, mode, url, rrd=None) if self.atlases else None
        self.done = 0
        if self.rec is not None:  # the file's atlas tabs, on the timeline of tasks done
            import rerun.blueprint as rrb

            blueprint = rrb.Blueprint(
                rrb.Tabs(*(atlas_view(a) for a in self.atlases)),
                rrb.TimePanel(timeline="tasks_done", state="collapsed"),
                collapse_panels=True,
            )
            self.rec.send_blueprint(blueprint)

    def add(self, rows: list[dict[str, Any]]) -> None:
        if not self.atlases or self.rec is None:
            return

        add_rows(self.atlases, rows, len(self.spec.theta), self.spec.search.min_clearance)
        self.done += len(rows)
        self.rec.set_time("tasks_done", sequence=self.done)
        top = top_clearance(self.atlases)
        for atlas in self.atlases:
            log_atlas(self.rec, atlas, top=top)

    def close(self) -> None:
        if self.rec is not None:
            close_stream(self.rec)
