"""Replay a recorded run: stream its run.mcap into Rerun again.

Rerun's MCAP loader decodes the Foxglove protobuf messages (frame transforms, scene updates)
and the pipeline's own protobuf series; the stream goes to a spawned viewer, a gRPC server, or
an .rrd file.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import PipelineError
from ..records.sinks import check_destination, close_stream, open_stream
from .paths import writable_new_file


def replay(run_dir: Path, mode: str = "spawn", url: str | None = None, rrd: Path | None = None) -> Path | None:
    """Stream ``run_dir/run.mcap`` to Rerun; returns the .rrd written (mode ``save``) or None."""
    mcap = Path(run_dir) / "run.mcap"
    if not mcap.is_file():
        raise PipelineError(f"{run_dir}: no run.mcap to replay")
    if mode == "save":
        rrd = Path(rrd) if rrd else Path(run_dir) / "replay.rrd"
        writable_new_file(rrd, "--rrd")
    else:
        rrd = None
    check_mcap(mcap)
    check_destination(mode, url)
    rec = open_stream("pipeline-replay", f"replay-{Path(run_dir).name}", mode, url, rrd)
    rec.log_file_from_path(mcap)
    close_stream(rec)
    return rrd


def check_mcap(path: Path) -> int:
    """Read every record of an MCAP file; its message count, or PipelineError naming the damage.

    A file without its footer (a run killed hard, a truncated copy), an empty file, or one that is
    not MCAP at all is refused before anything is written.
    """
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise PipelineError(f"{path}: the MCAP file has no summary (it was not finished); nothing to replay")
            count = sum(1 for _ in reader.iter_messages())
    except PipelineError:
        raise
    except Exception as exc:  # the mcap reader raises its own types for each kind of damage
        raise PipelineError(f"{path}: not a readable MCAP file ({type(exc).__name__}: {exc})") from None
    if count == 0:
        raise PipelineError(f"{path}: the MCAP file holds no messages; nothing to replay")
    return count
