"""``--rerun connect`` against a real ``rerun --serve-grpc`` process on loopback (no viewer).

The server saves what it receives (``--save``); what arrived must be what the run wrote to its
own run.rrd, entity by entity and row by row.
"""

import json
import os
import sys

import pytest
from rerun.chunk import RrdReader

from pipeline.cli import main

from servers import GrpcServer, free_port
from specs import rrd_verify, write_spec

pytestmark = pytest.mark.slow


@pytest.fixture
def server(tmp_path):
    srv = GrpcServer(tmp_path)
    yield srv
    srv.stop()


def _rows(summary: str) -> list[str]:
    """Per entity and kind of chunk (static or not, timelines, columns): the rows summed over its chunks,
    sorted (a file and a stream cut the same rows into chunks differently)."""
    totals: dict[str, int] = {}
    for line in summary.splitlines():
        line = line.strip()
        if line.startswith("/"):
            path, rest = line.split(" rows=", 1)
            count, kind = rest.split(" ", 1)
            totals[f"{path} {kind}"] = totals.get(f"{path} {kind}", 0) + int(count)
    return sorted(f"{key} rows={n}" for key, n in totals.items())


def test_connect_streams_the_run_to_a_server(server, tmp_path):
    out = tmp_path / "run"
    assert (
        main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "connect", "--rerun-url", server.url])
        == 0
    )
    assert json.loads((out / "results.json").read_text())["status"] == "complete"
    received = _rows(server.received_summary())
    written = _rows(str(RrdReader(out / "run.rrd").store().summary()))
    assert received == written
    assert any(line.startswith("/tracking_C_W/tf/") for line in received)
    assert any(line.startswith("/series/simulation_converged/angles/theta0 ") for line in received)
    assert any(line.startswith("/events ") and line.endswith("rows=7") for line in received)


def test_replay_connects_to_a_server(server, tmp_path):
    """The replay of run.mcap streams what the run wrote to run.rrd: the same entities, row for row."""
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "save"]) == 0
    assert main(["replay", str(out), "--rerun", "connect", "--rerun-url", server.url]) == 0
    received = _rows(server.received_summary())
    assert received == _rows(str(RrdReader(out / "run.rrd").store().summary()))
    assert any(line.startswith("/tracking_C_W/tf/") for line in received)
    assert any(line.startswith("/maps/curvature ") for line in received)


def test_connect_without_a_server_is_refused_before_any_work(tmp_path, capsys, no_figure_worker):
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "connect", "--rerun-url", url]) == 2
    assert f"no Rerun viewer or gRPC server answers at {url}" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    "url",
    [
        "http://127.0.0.1:9876/proxy",
        "rerun+http://127.0.0.1:9876/",
        "rerun+http://:9876/proxy",
        "rerun+http://127.0.0.1:port/proxy",
    ],
)
def test_a_bad_url_is_refused(tmp_path, capsys, url):
    assert (
        main(
            ["run", str(write_spec(tmp_path)), "--out", str(tmp_path / "run"), "--rerun", "connect", "--rerun-url", url]
        )
        == 2
    )
    assert f"--rerun-url '{url}' is not a Rerun gRPC URL" in capsys.readouterr().err


def test_a_server_that_goes_away_fails_the_run(server, tmp_path, monkeypatch):
    from pipeline.records import sinks as rerun_sinks
    from pipeline.stages import plants

    real = plants.simulate_cycles

    def server_dies(*args, **kw):
        server.stop()
        return real(*args, **kw)

    monkeypatch.setattr(plants, "simulate_cycles", server_dies)
    monkeypatch.setattr(rerun_sinks, "FLUSH_TIMEOUT", 3.0)
    out = tmp_path / "run"
    assert (
        main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "connect", "--rerun-url", server.url])
        == 1
    )
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "the Rerun stream did not drain" in res["error"]
    proc = rrd_verify(out / "run.rrd")
    assert proc.returncode == 0, proc.stderr  # the file sink still finished its file


def test_a_viewer_that_does_not_start_is_named(tmp_path, monkeypatch):
    """``spawn`` with a display said to be there and a ``rerun`` that exits at once (a viewer that cannot start)."""
    from pipeline.records import sinks as rerun_sinks

    fake = tmp_path / "bin" / "rerun"
    fake.parent.mkdir()
    fake.write_text(f"#!/bin/sh\ntouch {tmp_path}/spawned\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ['PATH']}")  # the run's workers see it too
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(rerun_sinks, "SPAWN_TIMEOUT", 1.0)
    out = tmp_path / "run"
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "spawn", "--rerun-url", url]) == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and f"the spawned Rerun viewer did not start listening at {url}" in res["error"]
    assert (tmp_path / "spawned").exists()  # the stand-in ran, not a real viewer


@pytest.mark.parametrize("missing", ["display", "executable"])
def test_spawn_where_no_viewer_can_start_is_refused_before_any_work(tmp_path, monkeypatch, capsys, missing):
    """No display (DISPLAY and WAYLAND_DISPLAY unset, on Linux), or no ``rerun`` executable: exit 2 before the run
    directory exists, the message naming what is missing and what to do instead."""
    from pipeline.records import sinks as rerun_sinks

    if missing == "display":
        monkeypatch.delenv("DISPLAY", raising=False)
        monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
        if not sys.platform.startswith("linux"):
            pytest.skip("the display check is Linux's")
    else:
        monkeypatch.setenv("DISPLAY", ":99")
        monkeypatch.setattr(rerun_sinks, "viewer_executable", lambda: None)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "spawn"]) == 2
    err = capsys.readouterr().err
    assert ("no display" if missing == "display" else "no `rerun` executable") in err
    assert "--rerun save" in err and "screenshot" in err and not out.exists()
