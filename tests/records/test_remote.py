"""Recorders in processes of their own: the same file as recorded in the run's own process, errors that
reach the run, and a finished file whichever process dies."""

import os
import pickle
import signal
import subprocess
import sys
import time

import pytest

from pipeline.errors import PipelineError
from pipeline.records.mcap import McapRecorder
from pipeline.records.remote import RemoteRecorder
from pipeline.run.experiment import build, run_stages
from pipeline.run.spec import load_spec
from pipeline.run.timeline import Timeline, records_of

from specs import ROOT, read_mcap, rrd_verify, write_spec

MCAP = "pipeline.records.mcap:McapRecorder"


def wait_for(condition, timeout=120.0):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    res = build(load_spec(write_spec(tmp_path_factory.mktemp("spec"))))
    return run_stages(res, progress=lambda s: None)


def record_all(res, recorder):
    timeline = Timeline([recorder])
    for result in res.stage_results:
        timeline(result)


def test_the_child_writes_the_file_this_process_writes(tmp_path, short_run):
    names, joints = short_run.arm.body_names, short_run.arm.joint_names
    here = McapRecorder(
        tmp_path / "here.mcap",
        names,
        joint_names=joints,
        start_ns=1_000,
        metadata={"run_id": "x"},
        attachments=[("a.txt", "text/plain", b"a")],
    )
    record_all(short_run, here)
    here.attach("results.json", "application/json", b"{}")
    here.close()
    there = RemoteRecorder(
        "there.mcap",
        MCAP,
        tmp_path / "there.mcap",
        names,
        joint_names=joints,
        start_ns=1_000,
        metadata={"run_id": "x"},
        attachments=[("a.txt", "text/plain", b"a")],
    )
    record_all(short_run, there)
    there.call("attach", "results.json", "application/json", b"{}")
    there.close()
    assert (tmp_path / "there.mcap").read_bytes() == (tmp_path / "here.mcap").read_bytes()
    counts, _, _ = read_mcap(tmp_path / "there.mcap")
    assert counts["/simulation/initial/state"] > 0


def test_the_rerun_child_writes_a_valid_recording(tmp_path, short_run):
    rec = RemoteRecorder(
        "run.rrd",
        "pipeline.records.rerun:RerunRecorder",
        "test",
        "save",
        tmp_path / "run.rrd",
        None,
        urdf=ROOT / "robots" / "paper_2link.urdf",
        joint_names=short_run.arm.joint_names,
    )
    record_all(short_run, rec)
    rec.close()
    assert rrd_verify(tmp_path / "run.rrd").returncode == 0


def test_the_items_reach_the_child_without_scipy_or_pinocchio(short_run):
    """What a recorder's process unpickles, with both recorders' modules, imports neither scipy nor
    Pinocchio (about 1.6 s each) nor matplotlib."""
    items = [item for result in short_run.stage_results for item in records_of(result)]
    code = (
        "import pickle, sys; import pipeline.records.remote, pipeline.records.mcap, pipeline.records.rerun; "
        "pickle.loads(sys.stdin.buffer.read()); "
        "print(','.join(m for m in ('scipy', 'pinocchio', 'matplotlib') if m in sys.modules))"
    )
    data = pickle.dumps(items)
    proc = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.decode().strip() == ""


def test_an_error_in_the_child_reaches_the_next_call_and_close(tmp_path, short_run):
    path = tmp_path / "missing" / "run.mcap"  # no such folder: the recorder cannot open its file
    rec = RemoteRecorder("run.mcap", MCAP, path, short_run.arm.body_names)
    wait_for(lambda: rec._error is not None)
    item = records_of(short_run.stage_results[0])[0]
    with pytest.raises(FileNotFoundError) as first:
        rec.record(item, 0.0)
    with pytest.raises(FileNotFoundError) as last:
        rec.close()
    assert first.value.filename == last.value.filename == str(path)
    assert not path.parent.exists()


def test_a_child_that_dies_fails_the_close(tmp_path, short_run):
    rec = RemoteRecorder("run.mcap", MCAP, tmp_path / "run.mcap", short_run.arm.body_names)
    record_all(short_run, rec)
    os.killpg(rec.proc.pid, signal.SIGKILL)  # its own process group
    with pytest.raises(PipelineError, match=r"run.mcap ended \(exit status -9\) before the file was finished"):
        rec.close()


def test_the_file_is_finished_when_the_run_process_dies(tmp_path):
    """The child closes its recorder when its input ends: a run killed outright still leaves a readable
    MCAP file, with its summary and footer."""
    path = tmp_path / "run.mcap"
    code = f"""
import os, signal, sys
from pipeline.records.remote import RemoteRecorder
from pipeline.run.experiment import build, run_stages
from pipeline.run.spec import load_spec
from pipeline.run.timeline import Timeline
res = run_stages(build(load_spec({str(write_spec(tmp_path))!r})), progress=lambda s: None, only=["maps", "search"])
rec = RemoteRecorder("run.mcap", {MCAP!r}, {str(path)!r}, res.arm.body_names)
timeline = Timeline([rec])
for result in res.stage_results:
    timeline(result)
rec._calls.put(None)  # what was sent reaches the child; then this process is killed, close() never called
rec._writer.join()
os.kill(os.getpid(), signal.SIGKILL)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == -signal.SIGKILL, proc.stderr

    def readable() -> bool:
        try:
            return read_mcap(path)[0]["/loop_search/newton"] > 0
        except Exception:
            return False

    wait_for(readable)
