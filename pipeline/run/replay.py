"""Replay a recorded run: stream its run.mcap into Rerun again.

Rerun's MCAP loader decodes the Foxglove protobuf messages (frame transforms, scene updates)
and the pipeline's own protobuf series; the stream goes to a spawned viewer, a gRPC server, or
an .rrd file.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import PipelineError
from ..records.sinks import check_destination, close_stream, open_stream


def replay(run_dir: Path, mode: str = "spawn", url: str | None = None, rrd: Path | None = None) -> Path | None:
    """Stream ``run_dir/run.mcap`` to Rerun; returns the .rrd written (mode ``save``) or None."""
    mcap = Path(run_dir) / "run.mcap"
    if not mcap.is_file():
        raise PipelineError(f"{run_dir}: no run.mcap to replay")
    if mode == "save":
        rrd = Path(rrd) if rrd else Path(run_dir) / "replay.rrd"
        if rrd.exists():
            raise PipelineError(f"{rrd} exists; refusing to overwrite it")
    else:
        rrd = None
    check_destination(mode, url)
    rec = open_stream("pipeline-replay", f"replay-{Path(run_dir).name}", mode, url, rrd)
    rec.log_file_from_path(mcap)
    close_stream(rec)
    return rrd
