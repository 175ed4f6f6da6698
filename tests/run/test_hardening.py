"""Hostile input, signals and full disks: a clear message, the right exit status, records that say what happened."""

import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

import pytest

from pipeline.cli import main

from arms import PAPER, write_urdf
from specs import ROOT, SHORT, read_mcap, rrd_verify, write_spec

ENV = {"RERUN_ANALYTICS": "false", "MPLBACKEND": "Agg", "PATH": os.environ.get("PATH", "")}


def refused(capsys, tmp_path, argv, needle):
    """The command exits 2 with ``needle`` in its message, no traceback, and no run directory."""
    out = tmp_path / "run"
    full = argv + (["--out", str(out), "--rerun", "off"] if argv[0] == "run" else [])
    assert main(full) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ("theta = [1.75, -0.15]", "theta = [nan, -0.15]", "start.theta[0] must be a finite number"),
        ("phi = 0.2", "phi = -inf", "loop.phi must be a finite number"),
        ("[maps]", "[search]\ntolerance = inf\n[maps]", "search.tolerance must be a finite number"),
        ("[maps]", "[search]\ntolerance = 1.0\n[maps]", "search.tolerance must be <= 0.0001"),
        ("zeta_initial = 1.621e-3", "zeta_initial = nan", "reference.zeta_initial must be a finite number"),
        ("[start]", "[start]\nbase = [0.0, inf, 0.0]", "start.base[1] must be a finite number"),
        ("circle_center", "gain = inf\ncircle_center", "tracking.gain must be a finite number"),
        ("circle_center", "gain = 1e12\ncircle_center", "tracking.gain must be <= 100"),
        ("grid = 24", "grid = 3000", "maps.grid must be <= 1024"),
        ("grid = 24", "grid = 1000000", "maps.grid must be <= 1024"),
        (
            "cycles = 2\nsamples_per_cycle = 20\n[tracking]",
            "cycles = 200000\nsamples_per_cycle = 20\n[tracking]",
            "simulation.cycles must be <= 2000",
        ),
        (
            "cycles = 2\nsamples_per_cycle = 20\n[tracking]",
            "cycles = 2000\nsamples_per_cycle = 1000\n[tracking]",
            "simulation.cycles × simulation.samples_per_cycle = 2000000 samples; at most 200000",
        ),
        ("a = 0.4", "a = 1e-300", "loop.a must be >= 0.001"),
        ("circle_center = [0.0, -0.05]", "circle_center = [0.0, 0.0]", "a circle of radius 0 is not a path"),
        (
            "[reference]\nzeta_initial = 1.621e-3\na = 0.49696",
            "[reference]\nzeta_initial = 1.621e-3\na = -1",
            "reference.a must be > 0",
        ),
        ("b = 0.25", "b = 0.25\nplane = 12", "loop.plane must be a non-empty list"),
        ("b = 0.25", "b = 0.25\nplane = [1, 12]", "loop.plane joint 12 is beyond start.theta's 2 joints"),
        ('name = "paper_short"', 'name = ".."', "experiment.name '..' does not match"),
        ('name = "paper_short"', 'name = "."', "experiment.name '.' does not match"),
        ('name = "paper_short"', 'name = ".hidden"', "experiment.name '.hidden' does not match"),
        ('name = "paper_short"', 'name = "-x"', "experiment.name '-x' does not match"),
        ('name = "paper_short"', f'name = "{"n" * 300}"', "does not match"),
        # astronomical values that are finite: every numeric key has a physical bound
        ("phi = -0.04531", "phi = 1e308", "reference.phi must be <= 1000"),
        ("zeta_initial = 1.621e-3", "zeta_initial = -1e300", "reference.zeta_initial must be >= -1000"),
        ("[start]", "[start]\nbase = [1e308, 0.0, 0.0]", "start.base[0] must be <= 1000"),
        ("theta = [1.75, -0.15]", "theta = [1.75, -1e200]", "start.theta[1] must be >= -1000"),
        ("circle_center = [0.0, -0.05]", "circle_center = [1e308, 0.0]", "tracking.circle_center[0] must be <= 100"),
        ("phi = 0.2", "phi = 1e300", "loop.phi must be <= 1000"),
        ("b = 0.25", "b = 0.25\nplane = [1, 100000000000000000000]", "loop.plane[1] must be <= 1000"),
    ],
)
def test_bad_numbers_and_names_are_refused_before_any_work(capsys, tmp_path, old, new, needle):
    assert old in SHORT
    refused(capsys, tmp_path, ["run", str(write_spec(tmp_path, SHORT.replace(old, new, 1)))], needle)


def test_a_start_outside_the_joint_limits_is_a_spec_error(capsys, tmp_path, no_figure_worker):
    text = SHORT.replace("[1.75, -0.15]", "[1.75, -7.0]")
    refused(
        capsys, tmp_path, ["run", str(write_spec(tmp_path, text))], "start.theta[1] = -7 rad is outside joint 'joint2'"
    )


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('type="revolute"', 'type="prismatic"', "joint 'joint1': a prismatic joint is not supported"),
        ('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', "joint 'joint1': axis 1 0 0 is not along ±z"),
        ('<mass value="10"/>', '<mass value="0"/>', "moves with joint 'joint2' but has no mass"),
        ('<mass value="10"/>', '<mass value="-1"/>', "mass must be between 1e-06 and 1e+09 kg"),
    ],
)
def test_a_run_on_a_bad_urdf_is_refused_before_any_process_starts(capsys, tmp_path, no_figure_worker, old, new, needle):
    """A planar spec (``robot.model = "planar"``) on a URDF the planar model cannot take."""
    text = (ROOT / "robots" / "paper_2link.urdf").read_text()
    assert old in text
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text.replace(old, new, 1))
    spec_text = SHORT.replace("{urdf}", str(urdf)).replace(
        'end_effector = "end_effector"\n', 'end_effector = "end_effector"\nmodel = "planar"\n'
    )
    assert 'model = "planar"' in spec_text
    spec = write_spec(tmp_path, spec_text)
    refused(capsys, tmp_path, ["run", str(spec)], needle)


@pytest.mark.parametrize(
    "edit, needle",
    [
        (
            lambda t: t.replace(
                '<joint name="joint2" type="revolute">', '<joint name="joint2" type="revolute"><mimic joint="joint1"/>'
            ),
            "<mimic> joints are not supported",
        ),
        (lambda t: re.sub(r'ixx="[^"]*"', 'ixx="-0.5"', t, count=1), "not positive semi-definite"),
        (lambda t: re.sub(r'ixy="0"', 'ixy="50"', t, count=1), "not positive semi-definite"),
        (lambda t: t.replace('lower="-10" upper="10"', 'lower="10" upper="-10"', 1), "must be below upper"),
        (lambda t: t.replace('<joint name="joint2"', '<joint name="joint1"', 1), "joint 'joint1' is declared twice"),
        (
            lambda t: t.replace('<joint name="joint2"', "<joint", 1),
            "joint number 2 (<joint> element 2 in the file) has no name",
        ),
    ],
)
def test_urdfs_that_pinocchio_would_accept_wrongly_are_refused(capsys, tmp_path, edit, needle):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    path.write_text(edit(path.read_text()))
    assert main(["robot", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_nan_joint_angles_are_refused(capsys):
    assert main(["robot", str(ROOT / "robots" / "paper_2link.urdf"), "--theta", "nan", "nan"]) == 2
    captured = capsys.readouterr()
    assert "--theta must be finite" in captured.err and "det J_G" not in captured.out


@pytest.mark.parametrize("where", ["file", "proc"])
def test_impossible_output_paths_are_bad_input(capsys, tmp_path, where):
    spec = write_spec(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker / "run" if where == "file" else "/proc/pipeline-run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: cannot create it" in err and "Traceback" not in err


def test_bench_checks_its_json_path_before_the_benchmark(capsys, tmp_path, monkeypatch):
    import pipeline.bench

    ran = []
    monkeypatch.setattr(pipeline.bench, "run_benchmarks", lambda *a, **k: ran.append(a))
    existing = tmp_path / "bench.json"
    existing.write_text("{}")
    assert main(["bench", "--quick", "--json", str(existing)]) == 2
    assert not ran and existing.read_text() == "{}"  # refused before the benchmark, not overwritten
    assert "exists; refusing to overwrite it" in capsys.readouterr().err
    assert main(["bench", "--quick", "--json", "/proc/bench.json"]) == 2
    assert "cannot write a file there" in capsys.readouterr().err


@pytest.mark.parametrize("damage", ["truncated", "empty", "random"])
def test_replay_of_a_damaged_mcap_fails_and_writes_nothing(capsys, tmp_path, short_run, damage):
    _, run, _ = short_run
    folder = tmp_path / "damaged"
    folder.mkdir()
    data = (run / "run.mcap").read_bytes()
    content = {"truncated": data[: len(data) // 2], "empty": b"", "random": os.urandom(5000)}[damage]
    (folder / "run.mcap").write_bytes(content)
    assert main(["replay", str(folder), "--rerun", "save"]) == 2
    err = capsys.readouterr().err
    assert "run.mcap" in err and "Traceback" not in err
    assert sorted(p.name for p in folder.iterdir()) == ["run.mcap"]


def test_a_replay_that_cannot_be_finished_leaves_no_replay_rrd(tmp_path, short_run):
    """A file-size limit below the replay's size: the replay fails naming the file and the limit, and no
    half-written replay.rrd is left to look whole."""
    _, run, _ = short_run
    folder = tmp_path / "copy"
    folder.mkdir()
    shutil.copy(run / "run.mcap", folder / "run.mcap")
    limit = (run / "run.rrd").stat().st_size // 3

    def small():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    command = [sys.executable, "-m", "pipeline", "replay", str(folder), "--rerun", "save"]
    proc = subprocess.run(command, capture_output=True, text=True, env=ENV, preexec_fn=small, timeout=300)
    assert proc.returncode == 2 and "replay.rrd: File too large" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["run.mcap"]


def _start_run(tmp_path, name, **kw):
    long = SHORT.replace("cycles = 2\nsamples_per_cycle = 20\ncircle", "cycles = 60\nsamples_per_cycle = 20\ncircle")
    spec = write_spec(tmp_path, long, f"{name}.toml")
    out = tmp_path / name
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "pipeline", "run", str(spec), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        **kw,
    )
    return proc, out


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)])
def test_a_signal_leaves_finished_records_that_say_so(tmp_path, sig, code):
    proc, out = _start_run(tmp_path, f"sig{sig}")
    for line in proc.stdout:  # wait until tracking (60 cycles of an ODE) is under way
        if line.startswith("[3/"):  # the cycle simulation is done: tracking runs next
            break
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "interrupted" and signal.Signals(sig).name in res["error"]
    counts, _, _ = read_mcap(out / "run.mcap")  # finished: summary and footer
    assert counts["/loop_search/newton"] > 0
    assert rrd_verify(out / "run.rrd").returncode == 0
    assert (out / "report.md").is_file()
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_a_full_disk_ends_the_run_promptly_with_one_message(tmp_path):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (400_000, 400_000))  # bytes per file

    proc, out = _start_run(tmp_path, "full", preexec_fn=limit)
    _, err = proc.communicate(timeout=300)  # promptly: a run that keeps writing into the limit never ends
    assert proc.returncode == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "cannot write" in res["error"] and "File too large" in res["error"]
    assert "run.mcap" in res["error"] or "run.rrd" in res["error"]
    assert len(err.splitlines()) < 20 and "Traceback" not in err  # no flood


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """`python -m pipeline robot … | head -1`: no traceback when the pipe closes."""
    import subprocess
    import sys

    from specs import ROOT

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipeline",
            "robot",
            str(ROOT / "robots" / "three_link.urdf"),
            "--theta",
            "2",
            "-0.5",
            "0.6",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout.readline().startswith(b"robot 'three_link'")
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err and proc.returncode == 0


def test_a_late_failure_still_ends_the_run_failed_with_its_message(tmp_path, capsys, monkeypatch):
    """What goes wrong after the stages (here the report: an OverflowError) fails the run; results.json
    says so and names it, never left at `running`."""
    from pipeline.run import runner

    def overflow(*args, **kwargs):
        raise OverflowError("(34, 'Numerical result out of range')")

    monkeypatch.setattr(runner, "write_report", overflow)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "off"]) == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "report.md: OverflowError" in res["error"]
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"
    assert "Traceback" not in capsys.readouterr().err


def test_results_that_cannot_be_written_whole_leave_the_status_and_the_error(tmp_path, monkeypatch):
    """A disk that fills as the last record is written: results.json holds the status and the error, not `running`."""
    from pipeline.records import results_json as results_module
    from pipeline.run import runner

    real = results_module.write_results

    def full(path, document):
        if document.get("status") != "running" and "loop_search" in document:
            raise OSError(28, "No space left on device", str(path))
        real(path, document)

    monkeypatch.setattr(runner, "write_results", full)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "off"]) == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "No space left on device" in res["error"] and "results.json" in res["error"]
    assert "loop_search" not in res


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "experiments/paper.toml", "--out", ""], "--out is empty"),
        (["run", " "], "spec is empty"),
        (["mjcf", "robots/paper_2link.urdf", "--out", ""], "--out is empty"),
        (["screenshot", "logs", "--rrd", ""], "--rrd is empty"),
        (["run", "experiments/paper.toml", "--out", "x" * 300], "(300 characters): File name too long"),
        (["sweep", "--resume", "/".join(["y" * 200] * 30)], "(6029 characters): File name too long"),
    ],
)
def test_an_empty_path_is_refused_not_taken_for_the_default(capsys, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(ROOT)
    before = sorted((ROOT / "logs").iterdir()) if (ROOT / "logs").exists() else []
    assert main(argv) == 2
    assert needle in capsys.readouterr().err
    assert (sorted((ROOT / "logs").iterdir()) if (ROOT / "logs").exists() else []) == before  # nothing written


def test_a_perturbed_plant_leaves_no_temporary_folder(tmp_path, monkeypatch):
    """The perturbed plant's URDF is written to a temporary folder, loaded, and the folder removed; the run keeps
    the plant's URDF as plant.urdf in its own directory."""
    import tempfile

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    spec = write_spec(tmp_path, SHORT + "[plant]\nmass = 0.05\ncom = 0.05\nseed = 3\n")
    out = tmp_path / "run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) in (0, 1)
    assert not [p for p in scratch.iterdir() if p.name.startswith("pipeline-plant-")]
    text = (out / "plant.urdf").read_text()
    assert "<robot" in text and text != (ROOT / "robots" / "paper_2link.urdf").read_text()
