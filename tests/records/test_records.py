"""The records of a short run read back with independent readers: mcap + protobuf, Rerun's RRD reader."""

import shutil

import numpy as np
import pytest

from pipeline.run.cli import main

from specs import read_mcap, rrd_verify


def test_mcap_reads_back_to_the_results(short_run):
    _, run, res = short_run
    counts, schemas, (messages, metadata) = read_mcap(run / "run.mcap")
    samples = 2 * 20 + 1
    for stage in ("simulation/initial", "simulation/converged", "tracking/C_W"):
        assert counts[f"/{stage}/tf"] == counts[f"/{stage}/state"] == samples
        assert schemas[f"/{stage}/tf"] == "foxglove.FrameTransforms"
        assert schemas[f"/{stage}/arm"] == "foxglove.SceneUpdate"
        assert schemas[f"/{stage}/state"] == "pipeline.ArmState"
    assert schemas["/maps/contours"] == "foxglove.SceneUpdate"
    states = messages["/simulation/initial/state"]
    theta0 = np.array([m.theta0 for m in states])
    per_cycle = np.diff(theta0[::20])
    np.testing.assert_allclose(per_cycle, res["simulation"]["initial"]["theta0_change_per_cycle"], rtol=0, atol=1e-15)
    assert max(abs(m.angular_momentum_z) for m in states) == pytest.approx(0.0, abs=1e-5)
    iterates = messages["/loop_search/newton"]
    assert iterates[-1].zeta == res["loop_search"]["first"]["converged"]["zeta"]
    assert metadata["/loop_search/newton"] == {"parameters": "a,b,phi"}
    c = res["loop_search"]["first"]["converged"]
    assert list(iterates[-1].params) == [c["a"], c["b"], c["phi"]]
    assert len(iterates) == len({m.iteration for m in iterates})
    tf = messages["/tracking/C_W/tf"][-1].transforms
    assert {t.child_frame_id for t in tf} >= {"tracking/C_W/base", "tracking/C_W/link1", "tracking/C_W/end_effector"}


def test_rrd_verifies_and_holds_the_story(short_run):
    _, run, _ = short_run
    proc = rrd_verify(run / "run.rrd")
    assert proc.returncode == 0, proc.stderr
    from rerun.chunk import RrdReader

    summary = str(RrdReader(run / "run.rrd").store().summary())
    for entity in ("simulation_initial", "tracking_C_W", "series", "loop_search", "maps"):
        assert entity in summary, entity


def test_replay_to_an_rrd(short_run, tmp_path):
    _, run, _ = short_run
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    assert main(["replay", str(copy), "--rerun", "save"]) == 0
    from rerun.chunk import RrdReader

    assert "tracking/C_W/tf" in str(RrdReader(copy / "replay.rrd").store().summary())


def test_the_report_follows_the_numbers(short_run):
    _, run, res = short_run
    report = (run / "report.md").read_text()
    c = res["loop_search"]["converged"]
    assert f"a = {c['a']:.5f}, b = {c['b']:.5f}, φ = {c['phi']:.5f}" in report
    assert "negligible, as the note says" in report
    for line in report.splitlines():  # no table row broken by an unescaped '|'
        if line.startswith("| ") and "---" not in line:
            assert line.replace("\\|", "").count("|") in (4, 5, 6), line
