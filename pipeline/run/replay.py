"""Replay a recorded run: run.mcap into Rerun again, with the same views as the run's own run.rrd.

The file is decoded with its own embedded schemas back into the record items that wrote it
(:mod:`pipeline.records.mcap_reader`), and those go to the same Rerun recorder the run used, with
the URDF attached to the file; so the replay draws the arm from its URDF, the map as an image, the
series by unit and the events, exactly as run.rrd does. The stream goes to a spawned viewer, a
gRPC server, or an .rrd file.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from ..errors import PipelineError
from ..model.urdf import drop_meshes
from ..records.base import EventRecord, LoopCurves, MapRecord, MotionRecord, SearchRecord
from ..records.mcap_reader import UnreadableRecord, read_run
from ..records.rerun import RerunRecorder
from ..records.sinks import check_destination
from .out_paths import writable_new_file

URDF_NAME = "robot.urdf"  #: the name the replay gives the attached URDF in its scratch folder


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

    try:
        run = read_run(mcap)
    except UnreadableRecord as exc:
        raise PipelineError(f"{mcap}: {exc}; it was not written by this pipeline, or it is damaged") from None
    try:
        _, urdf = run.urdf
    except KeyError:
        raise PipelineError(f"{mcap}: no URDF attached to the file; it was not written by this pipeline") from None
    with tempfile.TemporaryDirectory() as folder:
        # a name of our own: the attachment's name is the file's to say, and may be a path anywhere
        urdf_path = Path(folder) / URDF_NAME
        urdf_path.write_bytes(urdf)
        drop_meshes(urdf_path)  # a mesh may name any file of this machine: the replay reads none
        run_id = run.metadata.get("run_id", Path(run_dir).name)
        recorder = RerunRecorder(
            run_id, mode, rrd, url, urdf=urdf_path, joint_names=run.joint_names, tree=run.frame_tree
        )
        try:
            try:
                for t0, item in run.items:
                    try:
                        recorder.record(item, t0)
                    except Exception as exc:  # what the file holds does not make a record (crafted or damaged)
                        raise PipelineError(
                            f"{mcap}: {_channel_of(item)} at t = {t0:.6g} s cannot be replayed "
                            f"({type(exc).__name__}: {exc})"
                        ) from None
            finally:
                recorder.close()  # a file that cannot be finished (a full disk, a file-size limit) raises here
        except BaseException:
            if rrd is not None:
                rrd.unlink(missing_ok=True)  # no half replay that looks whole
            raise
    return rrd


def _channel_of(item: object) -> str:
    """The channel a record item was read from, in words."""

    if isinstance(item, MotionRecord):
        return f"the motion on /{item.name}/state"
    if isinstance(item, SearchRecord):
        return f"the iterates on /loop_search/{item.method}"
    if isinstance(item, MapRecord):
        return "the map on /maps/grid"
    if isinstance(item, LoopCurves):
        return "the loops on /maps/contours"
    if isinstance(item, EventRecord):
        return "an event on /events"
    return type(item).__name__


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
