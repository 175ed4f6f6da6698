"""Sweeps on Dask: rows as tasks finish, a row equal to the run of the same spec, resume, faults.

The servers are real: a local cluster on loopback, and a `dask scheduler` with `dask worker`
processes started here and stopped by their own process ids.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.run.runner import run_spec
from pipeline.run.spec import load_spec
from pipeline.sweep.engine import run_sweep
from pipeline.sweep.table import ROWS, TABLE
from pipeline.sweep.task import flatten

from servers import GrpcServer, free_port
from specs import ROOT, SHORT, SWEEP, write_spec

DASK = Path(sys.executable).parent / "dask"


def rows_of(folder: Path) -> list[dict]:
    return pq.read_table(folder / TABLE).to_pylist()


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The small sweep on a local cluster of two workers: (spec path, sweep directory, rows)."""
    folder = tmp_path_factory.mktemp("sweep")
    spec_path = write_spec(folder, SWEEP)
    outcome = run_sweep(load_spec(spec_path), folder / "local", workers=2, progress=lambda _: None, bar=lambda _: None)
    assert outcome.exit_code == 0 and outcome.status == "complete"
    return spec_path, folder / "local", rows_of(folder / "local")


def test_every_task_is_a_row_in_task_order(local_sweep):
    _, folder, rows = local_sweep
    assert [r["task"] for r in rows] == list(range(20))
    # a search that finds no loop is an answer, not a failure: every row is complete, with its outcome
    assert {r["status"] for r in rows} == {"complete"} and all(r["error"] is None for r in rows)
    outcomes = {r["loop_search.outcome"] for r in rows}
    assert (
        "safe" in outcomes
        and outcomes & {"no_root", "singular"}
        and outcomes
        <= {
            "safe",
            "below_margin",
            "no_root",
            "singular",
        }
    )
    for r in rows:
        clearance = r["loop_search.converged.clearance"]
        if r["loop_search.outcome"] in ("no_root", "singular"):  # no loop: no numbers, never the initial loop's
            assert clearance is None and r["loop_search.converged.a"] is None and r["loop_search.success"] is False
            assert r["loop_search.converged.zeta"] is None and r["loop_search.check.clearance"] is None
        else:
            assert (clearance >= 0.05) == (r["loop_search.outcome"] == "safe") == r["loop_search.success"], r
            assert abs(r["loop_search.converged.zeta"]) <= 1e-10 and clearance <= r["loop_search.start_clearance"]
    names = list(pq.read_table(folder / TABLE).column_names)
    assert names[:5] == ["task", "start.theta.0", "start.theta.1", "status", "error"]
    for name in ("report.md", "sweep.mcap", "sweep.rrd", "figures/atlas.png", "spec.toml"):
        assert (folder / name).is_file(), name
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["sessions"][0]["workers"] == 2


def test_a_row_equals_the_run_of_the_same_spec(local_sweep, tmp_path):
    spec_path, _, rows = local_sweep
    spec = load_spec(spec_path)
    none = next(r["task"] for r in rows if r["loop_search.outcome"] in ("no_root", "singular"))
    for index in (rows[7]["task"], none):
        _, task = spec.tasks()[index]  # the task's own spec, without [sweep]
        out = run_spec(task, tmp_path / f"run{index}", rerun="off", progress=lambda _: None)
        results = flatten(json.loads((out.run_dir / "results.json").read_text()))
        row = rows[index]
        # `run` runs every stage; the sweep ran the search: the row has every key of those stages
        shared = {k: v for k, v in results.items() if k.split(".")[0] not in ("maps", "simulation", "tracking")}
        assert results["status"] in ("complete", "failed")
        for key, value in shared.items():
            if key in ("status", "error") and results["status"] != row["status"]:
                continue  # a later stage of `run` may fail after a search that the row keeps as complete
            assert row[key] == value, key
        assert row["loop_search.converged.a"] == results["loop_search.converged.a"]


def test_the_atlas_records_hold_the_table(local_sweep):
    from mcap.reader import make_reader

    _, folder, rows = local_sweep
    with open(folder / "sweep.mcap", "rb") as f:
        messages = [(c.topic, json.loads(m.data)) for _, c, m in make_reader(f).iter_messages()]
    assert [m for t, m in messages if t == "/sweep/rows"] == rows
    assert sum(t == "/sweep/atlas" for t, _ in messages) == 1
    verify = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(folder / "sweep.rrd")])
    assert verify.returncode == 0
    report = (folder / "report.md").read_text()
    complete = sum(r["status"] == "complete" for r in rows)
    assert f"{complete} complete, {20 - complete} failed" in report
    from pipeline.sweep.outputs import OUTCOME_WORDS

    for outcome, words in OUTCOME_WORDS.items():  # the report counts what the searches found, not "failures"
        assert f"| {words} | {sum(r['loop_search.outcome'] == outcome for r in rows)} |" in report


def _interrupted_copy(folder: Path, partial: Path, keep) -> list[Path]:
    """``partial``: the sweep in ``folder`` as if interrupted, with the parts ``keep(parts)``; returns every part."""
    partial.mkdir()
    shutil.copy(folder / "spec.toml", partial / "spec.toml")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest.update(status="interrupted")
    (partial / "manifest.json").write_text(json.dumps(manifest))
    parts = sorted((folder / ROWS).glob("part-*.parquet"))
    (partial / ROWS).mkdir()
    for p in keep(parts):
        shutil.copy(p, partial / ROWS / p.name)
    return parts


def test_resume_runs_only_what_is_missing_and_gives_the_same_table(local_sweep, tmp_path):
    spec_path, folder, rows = local_sweep
    partial = tmp_path / "partial"
    _interrupted_copy(folder, partial, lambda parts: parts[: len(parts) // 2])
    kept = {p.name for p in (partial / ROWS).iterdir()}
    outcome = run_sweep(None, resume=partial, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert outcome.status == "complete"
    assert rows_of(partial) == rows
    assert kept <= {p.name for p in (partial / ROWS).iterdir()}  # nothing written before is replaced
    before = sum(pq.read_table(partial / ROWS / name).num_rows for name in kept)
    new = [p for p in (partial / ROWS).glob("part-*.parquet") if p.name not in kept]
    assert sum(pq.read_table(p).num_rows for p in new) == 20 - before > 0  # only the missing tasks ran
    again = run_sweep(load_spec(spec_path), resume=partial, progress=lambda _: None, bar=lambda _: None)
    assert again.exit_code == 0 and rows_of(partial) == rows


def _retasked(data: bytes, damage: str) -> bytes:
    """A valid Parquet part whose task column is not the plan's: beyond its tasks, strings, or nulls."""
    import io

    import pyarrow as pa

    table = pq.read_table(io.BytesIO(data))
    tasks = table.column("task").to_pylist()
    column = {
        "tasks beyond the plan": pa.array([t + 1000 for t in tasks]),
        "string tasks": pa.array([str(t) for t in tasks]),
        "null tasks": pa.array([None] * len(tasks), pa.int64()),
    }[damage]
    out = io.BytesIO()
    pq.write_table(table.set_column(table.column_names.index("task"), "task", column), out)
    return out.getvalue()


@pytest.mark.parametrize(
    "damage", ["truncated", "empty", "not parquet", "tasks beyond the plan", "string tasks", "null tasks"]
)
def test_resume_over_a_damaged_part_runs_its_tasks_again(local_sweep, tmp_path, damage):
    _spec_path, folder, rows = local_sweep
    partial = tmp_path / "damaged"
    parts = _interrupted_copy(folder, partial, lambda parts: parts)
    hit = partial / ROWS / parts[0].name
    data = hit.read_bytes()
    simple = {"truncated": data[: len(data) // 2], "empty": b"", "not parquet": b"PAR1 nothing"}
    broken = simple[damage] if damage in simple else _retasked(data, damage)
    hit.write_bytes(broken)
    said = []
    outcome = run_sweep(None, resume=partial, workers=1, progress=said.append, bar=lambda _: None)
    assert outcome.status == "complete" and rows_of(partial) == rows  # its tasks ran again, with the same rows
    assert any(parts[0].name in line and "set aside" in line for line in said), said
    assert hit.with_name(hit.name + ".damaged").read_bytes() == broken and not hit.exists()  # kept, not read


def test_resume_refuses_another_spec(local_sweep, tmp_path):
    _, folder, _ = local_sweep
    other = write_spec(tmp_path, SWEEP.replace("[-1.0, 1.0, 5]", "[-1.0, 1.0, 6]"))
    code = subprocess.run(
        [sys.executable, "-m", "pipeline", "sweep", str(other), "--resume", str(folder)], capture_output=True, text=True
    )
    assert code.returncode == 2 and "different spec" in code.stderr


def _wait_for(predicate, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            os.kill(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()


def _external_cluster(count: int, env: dict) -> tuple[str, subprocess.Popen, list[subprocess.Popen]]:
    """A `dask scheduler` on loopback and ``count`` `dask worker` processes of one thread each: (address,
    scheduler, workers), stopped by the caller by their process ids."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler = subprocess.Popen(
        [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], **quiet
    )
    worker = [
        str(DASK),
        "worker",
        address,
        "--nworkers",
        "1",
        "--nthreads",
        "1",
        "--no-dashboard",
        "--host",
        "127.0.0.1",
    ]
    return address, scheduler, [subprocess.Popen(worker, **quiet) for _ in range(count)]


def _remote_sweep(procs: list, spec_path: Path, out: Path, address: str, env: dict, *extra: str) -> subprocess.Popen:
    """The sweep of ``spec_path`` on the scheduler at ``address``, started (and added to ``procs``, which the
    caller stops) and under way: once its first part of rows is on disk."""
    command = [sys.executable, "-m", "pipeline", "sweep", str(spec_path), "--out", str(out), "--scheduler", address]
    sweep = subprocess.Popen([*command, *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    procs.append(sweep)
    _wait_for(lambda: (out / ROWS).is_dir() and any((out / ROWS).glob("part-*.parquet")), 120, "a first row")
    return sweep


@pytest.mark.slow
def test_a_scheduler_started_separately_gives_the_local_table_even_when_a_worker_dies(local_sweep, tmp_path):
    spec_path, _, rows = local_sweep
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    address, scheduler, workers = _external_cluster(2, env)
    procs = [scheduler, *workers]
    out = tmp_path / "remote"
    try:
        from distributed import Client

        _wait_for(lambda: _scheduler_has(Client, address, 2), 60, "two workers on the scheduler")
        sweep = _remote_sweep(procs, spec_path, out, address, env)
        os.kill(workers[0].pid, signal.SIGKILL)  # mid-sweep: its batches are run again on the other worker
        output, _ = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, output
        assert rows_of(out) == rows
        assert len(list((out / ROWS).glob("part-*.parquet"))) >= 1
    finally:
        _stop(procs)


@pytest.mark.slow
def test_a_scheduler_that_dies_ends_the_sweep_interrupted_and_resume_finishes_it(local_sweep, tmp_path):
    """The external scheduler killed mid-sweep: the sweep ends `interrupted` (exit 130), the tasks the cluster
    held are no rows (never 'failed' answers), and --resume on a local cluster gives the local table."""
    spec_path, _, rows = local_sweep
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False", "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "3s"}
    address, scheduler, workers = _external_cluster(1, env)
    procs = [scheduler, *workers]
    out = tmp_path / "remote"
    try:
        from distributed import Client

        _wait_for(lambda: _scheduler_has(Client, address, 1), 60, "a worker on the scheduler")
        sweep = _remote_sweep(procs, spec_path, out, address, env)
        os.kill(scheduler.pid, signal.SIGKILL)
        output, _ = sweep.communicate(timeout=300)
        assert sweep.returncode == 130, output
        assert "scheduler's connection was lost" in output and "--resume" in output
        assert "Traceback" not in output, output
        assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
        kept = [r for p in (out / ROWS).glob("part-*.parquet") for r in pq.read_table(p).to_pylist()]
        assert kept and not any("scheduler-connection-lost" in (r["error"] or "") for r in kept)
    finally:
        _stop(procs)
    outcome = run_sweep(None, resume=out, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert outcome.status == "complete" and rows_of(out) == rows


def _scheduler_has(client_cls, address: str, count: int) -> bool:
    try:
        with client_cls(address, timeout="2s") as c:
            return len(c.scheduler_info()["workers"]) >= count
    except (OSError, TimeoutError):
        return False


@pytest.mark.slow
def test_ctrl_c_keeps_the_rows_and_marks_the_sweep_interrupted(local_sweep, tmp_path):
    """Ctrl-C as a terminal sends it, to the sweep's whole process group (its local workers too): exit 130,
    no worker's traceback, the rows kept."""
    spec_path, _, rows = local_sweep
    out = tmp_path / "stopped"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "sweep", str(spec_path), "--out", str(out), "--workers", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_for(lambda: (out / ROWS).is_dir() and any((out / ROWS).glob("part-*.parquet")), 120, "a first row")
        os.killpg(sweep.pid, signal.SIGINT)
        output, _ = sweep.communicate(timeout=120)
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
    if sweep.returncode == 0:
        pytest.skip("the sweep finished before the signal arrived")
    assert sweep.returncode == 130 and "Traceback" not in output, output
    assert not (out / TABLE).exists()
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert "--resume" in output
    done = run_sweep(None, resume=out, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert done.status == "complete" and rows_of(out) == rows


def test_an_unreachable_scheduler_is_bad_input(tmp_path):
    spec = write_spec(tmp_path, SWEEP)
    port = free_port()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipeline",
            "sweep",
            str(spec),
            "--out",
            str(tmp_path / "x"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "no Dask scheduler answers" in proc.stderr


def test_connect_streams_the_atlas_as_rows_arrive(local_sweep, tmp_path):
    spec_path, _, rows = local_sweep
    server = GrpcServer(tmp_path)
    try:
        out = tmp_path / "live"
        outcome = run_sweep(
            load_spec(spec_path),
            out,
            workers=1,
            rerun="connect",
            rerun_url=server.url,
            progress=lambda _: None,
            bar=lambda _: None,
        )
        assert outcome.status == "complete" and rows_of(out) == rows
        summary = server.received_summary()
    finally:
        server.stop()
    line = next(x for x in summary.splitlines() if x.strip().startswith("/atlas/clearance"))
    batches = len(list((out / ROWS).glob("part-*.parquet")))
    assert f"rows={batches} " in line and "tasks_done" in line  # one image per batch, as it arrived
    assert "/atlas/singular_set" in summary


def test_tasks_share_the_arm_until_its_urdf_changes(tmp_path):
    """One model per worker thread for every task of a URDF; an edited URDF is a new model. The rows are
    those of a model loaded afresh (the cache cleared)."""
    from pipeline.sweep import task

    urdf = tmp_path / "arm.urdf"
    shutil.copyfile(ROOT / "robots" / "paper_2link.urdf", urdf)
    spec = load_spec(write_spec(tmp_path, SHORT)).replace({"robot.urdf": str(urdf)})
    task._arm.cache_clear()
    first, again = task.task_row(spec, ["search"]), task.task_row(spec, ["search"])
    assert task._arm.cache_info().hits == 1 and first == again
    text = urdf.read_text()
    assert text.count('<mass value="10"/>') == 1  # the second link
    urdf.write_text(text.replace('<mass value="10"/>', '<mass value="8"/>'))
    edited = task.task_row(spec, ["search"])
    assert task._arm.cache_info().misses == 2
    with ThreadPoolExecutor(1) as other:  # another thread of the worker: its own arm
        assert other.submit(task.task_row, spec, ["search"]).result() == edited
    assert task._arm.cache_info().misses == 3
    task._arm.cache_clear()
    assert edited == task.task_row(spec, ["search"])
    assert edited["loop_search.initial.zeta"] != first["loop_search.initial.zeta"]
    urdf.unlink()
    gone = task.task_row(spec, ["search"])
    assert gone["status"] == "failed" and "arm.urdf" in gone["error"]


@pytest.mark.slow
def test_a_cluster_whose_only_worker_is_gone_ends_the_sweep_interrupted_after_the_timeout(local_sweep, tmp_path):
    """The external cluster's one worker killed mid-sweep: the sweep says it is waiting for a worker, ends
    `interrupted` (exit 130) after --worker-timeout, and --resume on a local cluster gives the local table."""
    spec_path, _, rows = local_sweep
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    address, scheduler, workers = _external_cluster(1, env)
    procs = [scheduler, *workers]
    out = tmp_path / "remote"
    try:
        from distributed import Client

        _wait_for(lambda: _scheduler_has(Client, address, 1), 60, "a worker on the scheduler")
        sweep = _remote_sweep(procs, spec_path, out, address, env, "--worker-timeout", "3")
        os.kill(workers[0].pid, signal.SIGKILL)
        output, _ = sweep.communicate(timeout=120)
        if sweep.returncode == 0:
            pytest.skip("the sweep finished before the worker was killed")
        assert sweep.returncode == 130, output
        assert "no worker; waiting up to 3 s" in output and "had no worker for 3 s" in output, output
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["status"] == "interrupted" and "no worker" in manifest["sessions"][-1]["error"]
        assert not (out / TABLE).exists()
    finally:
        _stop(procs)
    outcome = run_sweep(None, resume=out, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert outcome.status == "complete" and rows_of(out) == rows


def _ending(local_sweep, tmp_path, monkeypatch, fault, *, rerun="save"):
    """A copy of the local sweep's rows (no table), resumed with ``fault`` patched in: (outcome, manifest, said)."""
    import pipeline.sweep.engine as engine

    copy = _resumable(local_sweep, tmp_path)
    for name, value in fault.items():
        monkeypatch.setattr(engine, name, value)
    said: list[str] = []
    outcome = run_sweep(None, resume=copy, rerun=rerun, progress=said.append, bar=lambda _: None)
    return outcome, json.loads((copy / "manifest.json").read_text()), "\n".join(said)


def test_records_that_cannot_be_written_fail_the_sweep_and_resume_writes_them(local_sweep, tmp_path, monkeypatch):
    import errno

    _, _, rows = local_sweep

    def full(spec, sweep_dir, sweep_id, rrd=True):
        raise OSError(errno.EFBIG, "File too large", str(sweep_dir / "sweep.mcap"))

    outcome, manifest, said = _ending(local_sweep, tmp_path, monkeypatch, {"write_sweep_records": full})
    assert (outcome.status, outcome.exit_code, manifest["status"]) == ("failed", 1, "failed")
    assert "sweep.mcap: File too large" in manifest["sessions"][-1]["error"] and "--resume" in said
    monkeypatch.undo()
    again = run_sweep(None, resume=outcome.sweep_dir, progress=lambda _: None, bar=lambda _: None)
    assert again.status == "complete" and rows_of(outcome.sweep_dir) == rows
    assert (outcome.sweep_dir / "sweep.mcap").is_file() and (outcome.sweep_dir / "report.md").is_file()
    assert json.loads((outcome.sweep_dir / "manifest.json").read_text())["status"] == "complete"


def test_a_signal_while_the_records_are_written_leaves_the_sweep_interrupted(local_sweep, tmp_path, monkeypatch):
    from pipeline.errors import RunInterrupted

    def stopped(spec, sweep_dir, sweep_id, rrd=True):
        raise RunInterrupted(signal.SIGTERM)

    outcome, manifest, said = _ending(local_sweep, tmp_path, monkeypatch, {"write_sweep_records": stopped})
    assert (outcome.status, outcome.exit_code, manifest["status"]) == ("interrupted", 143, "interrupted")
    assert manifest["sessions"][-1]["status"] == "interrupted" and "--resume" in said


def test_a_live_stream_lost_after_the_tasks_keeps_the_table_and_records_and_fails(local_sweep, tmp_path, monkeypatch):
    """The viewer gone when the stream is closed: every row and record is written, the sweep is `failed`
    (exit 1, not the bad-input status) naming the stream."""
    from pipeline.errors import PipelineError

    class Lost:
        def __init__(self, *args):
            pass

        def add(self, rows):
            pass

        def close(self):
            raise PipelineError("the Rerun stream did not drain in 5 s")

    _, _, rows = local_sweep
    outcome, manifest, said = _ending(
        local_sweep, tmp_path, monkeypatch, {"LiveAtlas": Lost, "check_destination": lambda *a: None}, rerun="connect"
    )
    assert (outcome.status, outcome.exit_code, manifest["status"]) == ("failed", 1, "failed")
    assert "live atlas" in manifest["sessions"][-1]["error"] and "did not drain" in said
    assert rows_of(outcome.sweep_dir) == rows and (outcome.sweep_dir / "report.md").is_file()


def _resumable(local_sweep, tmp_path) -> Path:
    """Every row of the local sweep in a new directory, its manifest saying `interrupted` (no table, no records)."""
    copy = tmp_path / "copy"
    _interrupted_copy(local_sweep[1], copy, lambda parts: parts)
    return copy


@pytest.mark.parametrize(
    "content, needle",
    [
        ('{"kind": "sweep", "sweep_id"', "cannot be read"),
        ("[1, 2]", "not a JSON object"),
        ('{"kind": "sweep"}', "no sweep_id or sessions list"),
        ('{"kind": "sweep", "sweep_id": "x", "sessions": 3}', "no sweep_id or sessions list"),
    ],
)
def test_a_damaged_manifest_is_refused_naming_it_and_the_rows_stay(local_sweep, tmp_path, content, needle):
    from pipeline.errors import PipelineError

    copy = _resumable(local_sweep, tmp_path)
    parts = sorted(p.name for p in (copy / ROWS).iterdir())
    (copy / "manifest.json").write_text(content)
    with pytest.raises(PipelineError, match=needle):
        run_sweep(None, resume=copy, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert sorted(p.name for p in (copy / ROWS).iterdir()) == parts and (copy / "manifest.json").read_text() == content


def test_a_second_session_on_a_running_sweep_is_refused(local_sweep, tmp_path):
    """While one session holds the sweep directory, a resume of it is bad input that writes nothing."""
    import pipeline.sweep.engine as engine
    from pipeline.errors import PipelineError

    copy = _resumable(local_sweep, tmp_path)
    before = (copy / "manifest.json").read_text()
    with engine._one_session(copy), pytest.raises(PipelineError, match="another session is running this sweep"):
        run_sweep(None, resume=copy, workers=1, progress=lambda _: None, bar=lambda _: None)
    assert (copy / "manifest.json").read_text() == before
    outcome = run_sweep(None, resume=copy, workers=1, progress=lambda _: None, bar=lambda _: None)  # then it runs
    assert outcome.status == "complete"
