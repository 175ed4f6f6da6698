"""Specs, the runner and its records: a short paper run, read back from MCAP and .rrd."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from pipeline import runner as runner_module
from pipeline.cli import main
from pipeline.errors import SpecError
from pipeline.spec import load_spec

RERUN = Path(sys.executable).parent / "rerun"
SHORT = """
[experiment]
name = "paper_short"
[robot]
urdf = "{urdf}"
end_effector = "end_effector"
[start]
theta = [1.75, -0.15]
[loop]
a = 0.4
b = 0.25
phi = 0.2
[maps]
grid = 24
[simulation]
cycles = 2
samples_per_cycle = 20
[tracking]
cycles = 2
circle_center = [0.0, -0.05]
[reference]
zeta_initial = 1.621e-3
a = 0.49696
b = 0.20122
phi = -0.04531
"""


def write_spec(folder: Path, text: str = SHORT) -> Path:
    path = folder / "spec.toml"
    path.write_text(text.format(urdf=ROOT / "robots" / "paper_2link.urdf"))
    return path


def test_the_paper_spec_is_valid():
    spec = load_spec(ROOT / "experiments" / "paper.toml")
    assert spec.theta == (1.75, -0.15) and (spec.a, spec.b, spec.phi) == (0.4, 0.25, 0.2)
    assert spec.simulation_cycles == 20 and spec.tracking_cycles == 10 and spec.search.tolerance == 1e-10
    assert spec.urdf == (ROOT / "robots" / "paper_2link.urdf").resolve()


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("a = 0.4", "a = 0.4\nc = 1", "unknown key loop.c"),
        ("a = 0.4", "a = -0.4", "loop.a must be > 0"),
        ("a = 0.4", "a = \"wide\"", "loop.a must be a number"),
        ("a = 0.4\n", "", "missing required key loop.a"),
        ("cycles = 2\nsamples", "cycles = 0\nsamples", "simulation.cycles must be >= 1"),
        ("cycles = 2\ncircle", "cycles = 1.5\ncircle", "tracking.cycles must be an integer"),
        ("[maps]", "[mapz]", "unknown section [mapz]"),
        ("grid = 24", "grid = 24\nmethod = \"newton\"", "unknown key maps.method"),
    ],
)
def test_bad_specs_name_the_key(tmp_path, old, new, message):
    path = write_spec(tmp_path, SHORT.replace(old, new, 1))
    with pytest.raises(SpecError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_spec(path)


def test_theta_of_the_wrong_length_stops_before_any_work(tmp_path, capsys):
    path = write_spec(tmp_path, SHORT.replace("[1.75, -0.15]", "[1.75, -0.15, 0.3]"))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--rerun", "off"]) == 2
    assert "start.theta has 3 values but the arm paper_2link.urdf has 2 joints" in capsys.readouterr().err
    assert not out.exists()


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("short")
    spec = write_spec(folder)
    code = main(["run", str(spec), "--out", str(folder / "run")])
    return code, folder / "run", json.loads((folder / "run" / "results.json").read_text())


def test_short_run_completes_with_every_record(short_run):
    code, run, res = short_run
    assert code == 0 and res["status"] == "complete" and res["error"] is None
    for name in ("spec.toml", "manifest.json", "report.md", "run.mcap", "run.rrd"):
        assert (run / name).is_file(), name
    for fig in ("fig2_curvature_map", "fig3_end_effector", "fig4_tracking"):
        assert (run / "figures" / f"{fig}.png").stat().st_size > 10_000
    ls = res["loop_search"]
    assert f"{ls['initial']['zeta']:.3e}" == "1.621e-03"
    assert abs(ls["converged"]["zeta"]) <= 1e-10 and ls["success"] and ls["encloses_curvature_zero"]
    assert abs(ls["reference"]["zeta"]) < 1e-7
    assert res["simulation"]["initial"]["theta0_drift_per_cycle"] == pytest.approx(ls["initial"]["zeta"], abs=1e-9)
    assert abs(res["simulation"]["converged"]["theta0_drift_per_cycle"]) <= 1e-9
    assert len(res["tracking"]["joint_drift"]) == 3 and max(map(abs, res["tracking"]["joint_drift"])) <= 1e-7
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["packages"]["pin"] and manifest["status"] == "complete"


def _read_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        schemas = {summary.channels[cid].topic: summary.schemas[summary.channels[cid].schema_id].name
                   for cid in summary.channels}
        messages = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            messages.setdefault(channel.topic, []).append(msg)
    return counts, schemas, messages


def test_mcap_reads_back_to_the_results(short_run):
    _, run, res = short_run
    counts, schemas, messages = _read_mcap(run / "run.mcap")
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
    assert max(abs(m.angular_momentum_z) for m in states) == pytest.approx(0.0, abs=1e-10)
    iterates = messages["/loop_search/newton"]
    assert iterates[-1].zeta == res["loop_search"]["converged"]["zeta"]
    assert len(iterates) == len({m.iteration for m in iterates})
    tf = messages["/tracking/C_W/tf"][-1].transforms
    assert {t.child_frame_id for t in tf} >= {"tracking/C_W/base", "tracking/C_W/link1", "tracking/C_W/end_effector"}


def test_rrd_verifies_and_holds_the_story(short_run):
    _, run, _ = short_run
    proc = subprocess.run([str(RERUN), "rrd", "verify", str(run / "run.rrd")], capture_output=True, text=True,
                          env={"RERUN_ANALYTICS": "false", "PATH": ""}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    from rerun.chunk import RrdReader

    summary = str(RrdReader(run / "run.rrd").store().summary())
    for entity in ("simulation_initial", "tracking_C_W", "series", "loop_search", "maps"):
        assert entity in summary, entity


def test_same_spec_same_numbers(tmp_path, short_run):
    _, _, first = short_run
    spec = write_spec(tmp_path)
    main(["run", str(spec), "--out", str(tmp_path / "again"), "--rerun", "off"])
    second = json.loads((tmp_path / "again" / "results.json").read_text())
    assert first == second


def test_refuses_to_overwrite(tmp_path, short_run, capsys):
    _, run, _ = short_run
    before = (run / "results.json").read_bytes()
    assert main(["run", str(write_spec(tmp_path)), "--out", str(run)]) == 2
    assert "refusing" in capsys.readouterr().err
    assert (run / "results.json").read_bytes() == before


def test_default_run_directories_never_collide(tmp_path, monkeypatch):
    spec = load_spec(write_spec(tmp_path))
    a, _ = runner_module.new_run_dir(spec, None, tmp_path / "logs")
    b, _ = runner_module.new_run_dir(spec, None, tmp_path / "logs")
    assert a != b and a.parent == b.parent == tmp_path / "logs" / "paper_short"


def test_interrupted_run_leaves_a_finished_mcap_and_a_failed_status(tmp_path, monkeypatch):
    from pipeline import experiment

    real = experiment.simulate_cycles
    calls = []

    def interrupt(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(experiment, "simulate_cycles", interrupt)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "off"]) == 130
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "interrupted" in res["error"]
    counts, _, _ = _read_mcap(out / "run.mcap")  # the footer and summary are there
    assert counts["/simulation/initial/tf"] == 41 and "/tracking/C_W/tf" not in counts


def test_failed_search_fails_the_run(tmp_path):
    spec = write_spec(tmp_path, SHORT.replace("[maps]", "[search]\nmethod = \"steepest-descent\"\nmax_iterations = 2\n[maps]"))
    out = tmp_path / "run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "no convergence in 2 iterations" in res["error"]
    assert res["loop_search"]["success"] is False


def test_replay_to_an_rrd(short_run, tmp_path):
    _, run, _ = short_run
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    assert main(["replay", str(copy), "--rerun", "save"]) == 0
    from rerun.chunk import RrdReader

    assert "tracking/C_W/tf" in str(RrdReader(copy / "replay.rrd").store().summary())


def test_the_example_script_records_one_run_per_start(tmp_path):
    script = ROOT / "experiments" / "search_from_several_starts.py"
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env={"RERUN_ANALYTICS": "false", "MPLBACKEND": "Agg", "PATH": ""})
    assert proc.returncode == 0, proc.stderr
    runs = sorted((tmp_path / "logs").glob("paper_start_*/*/results.json"))
    assert len(runs) == 3
    for path in runs:
        res = json.loads(path.read_text())
        assert res["status"] == "complete" and abs(res["loop_search"]["converged"]["zeta"]) <= 1e-10
        assert str(path.parent.relative_to(tmp_path)) in proc.stdout
