"""The atlas streamed to a running Rerun viewer as rows arrive (``--rerun connect``).

Logging only: each batch's rows are classified into the atlas grid (:mod:`pipeline.sweep.atlas`)
and the image is sent again, on the ``tasks_done`` timeline, so the viewer shows it filling in.
"""

from __future__ import annotations

from typing import Any

from ..run.spec import Spec


class LiveAtlas:
    """Streams the growing atlas of an atlas sweep (nothing for other sweeps)."""

    def __init__(self, spec: Spec, sweep_id: str, mode: str, url: str | None):
        from ..records.sinks import open_stream
        from .atlas import atlas_with_lines

        self.spec = spec
        self.atlas = atlas_with_lines(spec, [])
        self.rec = open_stream("pipeline", sweep_id, mode, url, None) if self.atlas else None
        self.done = 0
        if self.rec is not None:  # the file's atlas tab, on the timeline of tasks done
            import rerun.blueprint as rrb

            from .records import atlas_view

            blueprint = rrb.Blueprint(
                rrb.Tabs(atlas_view()), rrb.TimePanel(timeline="tasks_done", state="collapsed"), collapse_panels=True
            )
            self.rec.send_blueprint(blueprint)

    def add(self, rows: list[dict[str, Any]]) -> None:
        if self.atlas is None or self.rec is None:
            return
        from .records import log_atlas

        for row in rows:
            theta = tuple(row[f"start.theta.{e}"] for e in range(len(self.spec.theta)))
            self.atlas.add(theta, row, self.spec.search.min_clearance)
        self.done += len(rows)
        self.rec.set_time("tasks_done", sequence=self.done)
        log_atlas(self.rec, self.atlas)

    def close(self) -> None:
        if self.rec is not None:
            from ..records.sinks import close_stream

            close_stream(self.rec)
