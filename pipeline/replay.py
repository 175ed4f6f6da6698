"""Replay a recorded run: stream its run.mcap into Rerun again.

Rerun's MCAP loader decodes the Foxglove protobuf messages (frame transforms, scene updates)
and the pipeline's own protobuf series; the stream goes to a spawned viewer, a gRPC server, or
an .rrd file.
"""

from __future__ import annotations

from pathlib import Path

import rerun as rr

from .errors import PipelineError
from .records.rerun_recorder import DEFAULT_URL


def replay(run_dir: Path, mode: str = "spawn", url: str | None = None, rrd: Path | None = None) -> Path | None:
    """Stream ``run_dir/run.mcap`` to Rerun; returns the .rrd written (mode ``save``) or None."""
    mcap = Path(run_dir) / "run.mcap"
    if not mcap.is_file():
        raise PipelineError(f"{run_dir}: no run.mcap to replay")
    rec = rr.RecordingStream("pipeline-replay", recording_id=f"replay-{Path(run_dir).name}")
    if mode == "save":
        rrd = Path(rrd) if rrd else Path(run_dir) / "replay.rrd"
        if rrd.exists():
            raise PipelineError(f"{rrd} exists; refusing to overwrite it")
        rec.set_sinks(rr.FileSink(str(rrd)))
    elif mode == "connect":
        rec.set_sinks(rr.GrpcSink(url or DEFAULT_URL))
    elif mode == "spawn":
        rec.spawn()
    else:
        raise PipelineError(f"--rerun must be spawn, connect or save (got '{mode}')")
    rec.log_file_from_path(mcap)
    rec.flush()
    rec.disconnect()
    return rrd if mode == "save" else None
