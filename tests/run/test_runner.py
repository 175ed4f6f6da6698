"""The runner: a short paper run end to end, its run directory, failures and interruptions."""

import json
import resource
import subprocess
import sys
import time

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.run import runner as runner_module
from pipeline.run.spec import load_spec

from specs import ROOT, SHORT, SWEEP, read_mcap, write_spec

SHORTER = {
    "simulation.cycles": 2,
    "simulation.samples_per_cycle": 20,
    "tracking.cycles": 2,
    "tracking.samples_per_cycle": 20,
    "maps.grid": 24,
}


def run_short(path, out, extra=None):
    """A shipped spec with short stages, run without Rerun and without progress lines."""
    spec = load_spec(path).replace({**SHORTER, **(extra or {})})
    return runner_module.run_spec(spec, out, rerun="off", progress=lambda _: None)


def test_short_run_completes_with_every_record(short_run):
    code, run, res = short_run
    assert code == 0 and res["status"] == "complete" and res["error"] is None
    for name in ("spec.toml", "manifest.json", "report.md", "run.mcap", "run.rrd"):
        assert (run / name).is_file(), name
    for fig in ("fig2_curvature_map", "fig3_end_effector", "fig4_tracking"):
        assert (run / "figures" / f"{fig}.png").stat().st_size > 10_000
    ls = res["loop_search"]
    assert f"{ls['initial']['zeta']:.3e}" == "1.621e-03" and ls["initial"]["family"] == "ellipse"
    assert set(ls["initial"]) == {"family", "a", "b", "phi", "zeta", "area", "simple"} and ls["initial"]["simple"]
    assert ls["outcome"] == "safe" and ls["start_clearance"] >= ls["converged"]["clearance"] >= 0.05
    assert abs(ls["converged"]["zeta"]) <= 1e-10 and ls["success"] and ls["check"]["encloses_curvature_zero"]
    assert ls["converged"]["area"] == pytest.approx(ls["initial"]["area"], rel=1e-12)
    assert abs(ls["reference"]["zeta"]) < 1e-7
    assert res["simulation"]["initial"]["theta0_drift_per_cycle"] == pytest.approx(ls["initial"]["zeta"], abs=1e-9)
    assert abs(res["simulation"]["converged"]["theta0_drift_per_cycle"]) <= 1e-9
    assert len(res["tracking"]["joint_drift"]) == 3 and max(map(abs, res["tracking"]["joint_drift"])) <= 1e-7
    assert res["robot"]["singularity_margin"] == {"quantity": "det J_G", "unit": "m²/rad²"}
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["packages"]["pin"] and manifest["status"] == "complete"
    assert load_spec(run / "spec.toml").initial_loop() == load_spec(run / "spec.toml").initial_loop()


def test_the_manifest_gives_each_process_its_cpu(tmp_path):
    """cpu_seconds against the kernel's own totals, taken here: the workers' sum is what this process's
    waited-for children used meanwhile (the git lookup of the manifest aside), the run's own share what
    this process used."""

    def children() -> float:
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        return used.ru_utime + used.ru_stime

    spec = load_spec(ROOT / "experiments" / "paper.toml").replace(SHORTER)
    before, own = children(), time.process_time()
    outcome = runner_module.run_spec(spec, tmp_path / "run", rerun="save", progress=lambda _: None)
    waited, own = children() - before, time.process_time() - own
    assert outcome.status == "complete", outcome.error
    cpu = json.loads((tmp_path / "run" / "manifest.json").read_text())["cpu_seconds"]
    assert set(cpu) == {"run", "figures", "mcap", "rerun"}
    workers = cpu["figures"] + cpu["mcap"] + cpu["rerun"]
    assert min(cpu.values()) > 0 and cpu["figures"] > 0.3  # matplotlib's import alone
    assert waited - 0.3 <= workers <= waited + 1e-6
    assert 0 < cpu["run"] <= own + 1e-6


def test_the_fourier_spec_runs_end_to_end(tmp_path):
    out = tmp_path / "run"
    outcome = run_short(ROOT / "experiments" / "paper_fourier.toml", out)
    assert outcome.status == "complete", outcome.error
    ls = outcome.results["loop_search"]
    assert ls["family"] == "fourier" and abs(ls["converged"]["zeta"]) <= 1e-10
    assert len(ls["converged"]["cos"]) == 2 and len(ls["converged"]["cos"][0]) == 2
    assert ls["converged"]["area"] == pytest.approx(ls["initial"]["area"], rel=1e-12)
    assert abs(outcome.results["simulation"]["converged"]["theta0_drift_per_cycle"]) <= 1e-9
    assert "Fourier, K = 2" in (out / "report.md").read_text()


def test_same_spec_same_numbers(tmp_path, short_run):
    _, _, first = short_run
    spec = write_spec(tmp_path)
    main(["run", str(spec), "--out", str(tmp_path / "again"), "--rerun", "off"])
    second = json.loads((tmp_path / "again" / "results.json").read_text())
    assert first == second


def test_refuses_to_overwrite(tmp_path, short_run, capsys, no_figure_worker):
    """A taken --out (a run, a file) is refused before any worker process starts."""
    _, run, _ = short_run
    before = (run / "results.json").read_bytes()
    assert main(["run", str(write_spec(tmp_path)), "--out", str(run)]) == 2
    assert "refusing" in capsys.readouterr().err
    assert (run / "results.json").read_bytes() == before
    taken = tmp_path / "notes.txt"
    taken.write_text("mine")
    assert main(["run", str(write_spec(tmp_path)), "--out", str(taken)]) == 2
    assert f"--out {taken} exists and is not an empty directory" in capsys.readouterr().err
    assert taken.read_text() == "mine"


def test_default_run_directories_never_collide(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    a, _ = runner_module.new_run_dir(spec, None, tmp_path / "logs")
    b, _ = runner_module.new_run_dir(spec, None, tmp_path / "logs")
    assert a != b and a.parent == b.parent == tmp_path / "logs" / "paper_short"


def test_interrupted_run_leaves_a_finished_mcap_and_says_so(tmp_path, monkeypatch):
    from pipeline.stages import plants

    real = plants.simulate_cycles
    calls = []

    def interrupt(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(plants, "simulate_cycles", interrupt)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "off"]) == 130
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "interrupted" and "Ctrl-C" in res["error"]
    counts, _, _ = read_mcap(out / "run.mcap")  # the footer and summary are there
    assert "/loop_search/newton" in counts and "/simulation/initial/tf" not in counts


def test_a_failed_first_root_fails_the_run_only_when_it_is_the_selection(tmp_path):
    capped = SHORT.replace(
        "[maps]", '[search]\nmethod = "steepest-descent"\nmax_iterations = 2\nselect = "first"\n[maps]'
    )
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path, capped)), "--out", str(out), "--rerun", "off"]) == 1
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "no convergence in 2 iterations" in res["error"]
    first = res["loop_search"]["first"]
    assert first["success"] is False and res["loop_search"]["outcome"] == "no_root"
    assert first["converged"]["zeta"] is None and abs(first["last_iterate"]["zeta"]) > 1e-10
    assert res["loop_search"]["converged"]["a"] is None  # not the last iterate's, nor the initial loop's
    # the same capped method with the default selection: the traced set still gives a safe loop
    nearest = capped.replace('select = "first"\n', "")
    out = tmp_path / "nearest"
    assert main(["run", str(write_spec(tmp_path, nearest, "nearest.toml")), "--out", str(out), "--rerun", "off"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["loop_search"]["first"]["success"] is False and res["loop_search"]["check"]["clearance"] >= 0.05


def test_the_example_script_records_one_run_per_start(tmp_path):
    script = ROOT / "experiments" / "search_from_several_starts.py"
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env={"RERUN_ANALYTICS": "false", "MPLBACKEND": "Agg", "PATH": ""},
    )
    assert proc.returncode == 0, proc.stderr
    runs = sorted((tmp_path / "logs").glob("paper_start_*/*/results.json"))
    assert len(runs) == 3
    for path in runs:
        res = json.loads(path.read_text())
        assert res["status"] == "complete" and abs(res["loop_search"]["converged"]["zeta"]) <= 1e-10
        assert str(path.parent.relative_to(tmp_path)) in proc.stdout


def test_the_robust_spec_runs_end_to_end(tmp_path):
    out = tmp_path / "robust"
    outcome = run_short(ROOT / "experiments" / "robust.toml", out, {"robustness.cycles": 3})
    assert outcome.status == "complete", outcome.error
    rob = outcome.results["robustness"]
    assert abs(rob["open_loop"]["theta0_drift_per_cycle"]) > 1e-7  # the model's loop drifts on the plant
    assert rob["corrected"]["success"] and abs(rob["corrected"]["theta0_drift_per_cycle"]) <= 1e-10
    assert abs(rob["corrected"]["final_attitude_error"]) <= 1e-10 and len(rob["corrected"]["loops"]) >= 3
    assert (out / "plant.urdf").is_file() and (out / "figures" / "robustness.png").is_file()
    counts, _, _ = read_mcap(out / "run.mcap")
    assert counts["/robustness/corrected/state"] > 40 and "/robustness/open_loop/tf" in counts
    assert "Repeatable motion on the plant" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    "table, needle",
    [
        ('[plant]\nurdf = "x.urdf"\nmass = 0.05', "not both"),
        ("[plant]\nseed = 3", "needs urdf, or a standard deviation"),
    ],
)
def test_a_plant_needs_one_kind_of_truth(tmp_path, table, needle):
    from pipeline.errors import SpecError

    with pytest.raises(SpecError, match=needle):
        load_spec(write_spec(tmp_path, SHORT + "\n" + table + "\n"))


def _start_distance(theta):
    """The distance [rad] from θ to det J_G = 0 of the closed-form model of the paper's arm (contourpy)."""
    import contourpy

    from arms import PAPER, closed_form

    x, y = np.arange(theta[0] - 0.2, theta[0] + 0.2, 0.002), np.arange(theta[1] - 0.2, theta[1] + 0.2, 0.002)
    det = np.array([[np.linalg.det(closed_form(PAPER, (xi, yj))[1]) for xi in x] for yj in y])
    contour = np.vstack(contourpy.contour_generator(x, y, det, line_type=contourpy.LineType.Separate).lines(0.0))
    return float(np.min(np.linalg.norm(contour - np.asarray(theta), axis=1)))


@pytest.mark.slow
def test_a_search_below_the_margin_completes_but_is_no_success(tmp_path, capsys):
    """A start 0.035 rad from det J_G = 0: no loop through it keeps 0.05 rad. The run completes on the
    clearest loop, and says what it is: outcome below_margin, success false, the start's own clearance (its
    distance to the closed form's contour, to the contour's 2e-5 rad)."""
    near = SHORT.replace("theta = [1.75, -0.15]", "theta = [1.5, 0.1]").replace(
        "a = 0.4\nb = 0.25\nphi = 0.2", "a = 0.2\nb = 0.1\nphi = 0.3"
    )
    near = near[: near.index("[reference]")]
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path, near)), "--out", str(out), "--rerun", "off"]) == 0
    ls = json.loads((out / "results.json").read_text())["loop_search"]
    assert ls["outcome"] == "below_margin" and ls["success"] is False
    start = _start_distance((1.5, 0.1))
    assert ls["start_clearance"] == pytest.approx(start, abs=2e-5)  # a distance (the first order: 1.2e-4 more)
    assert 0 < ls["converged"]["clearance"] <= ls["start_clearance"] < 0.05  # no loop through the start keeps more
    line = next(x for x in capsys.readouterr().out.splitlines() if "loop search:" in x)
    assert "below the 0.05 rad margin: the clearest loop keeps" in line and "the start itself is 0.0352" in line
    assert "**below_margin**" in (out / "report.md").read_text()


def test_no_loop_clear_of_the_singular_set_fails_the_run_with_no_loop_numbers(tmp_path):
    far = SHORT.replace("theta = [1.75, -0.15]", "theta = [2.2, 0.1]").replace(
        "a = 0.4\nb = 0.25\nphi = 0.2", "a = 0.2\nb = 0.1\nphi = 0.3"
    )
    far = far[: far.index("[reference]")]
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path, far)), "--out", str(out), "--rerun", "off"]) == 1
    res = json.loads((out / "results.json").read_text())
    ls = res["loop_search"]
    assert res["status"] == "failed" and ls["outcome"] == "singular" and ls["success"] is False
    assert set(ls["converged"]) == {"family", "a", "b", "phi", "zeta", "area", "simple", "clearance"}
    assert all(v is None for k, v in ls["converged"].items() if k != "family")
    assert all(v is None for v in ls["check"].values())
    assert "singular:" in res["error"] and "simulation" not in res


def test_run_on_a_sweep_spec_says_the_sweep_is_not_run(tmp_path, capsys):
    """`run` on a spec with [sweep] runs the base spec once, and its first line says so and how to run the sweep."""
    spec = write_spec(tmp_path, SWEEP)
    out = tmp_path / "run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) == 0
    err = capsys.readouterr().err
    assert f"note: {spec} has a [sweep] of 20 tasks; `run` runs its base spec once" in err
    assert f"python -m pipeline sweep {spec}" in err
    assert json.loads((out / "results.json").read_text())["status"] == "complete"


def test_a_long_stage_says_it_is_still_running_and_stops_saying_so_when_it_ends():
    """The heartbeat of run_stages: lines while the block runs, none after it (its thread stopped)."""
    from pipeline.run.experiment import _still_running

    said: list[str] = []
    with _still_running(said.append, "[3/5] cycle simulation", every=0.02):
        time.sleep(0.2)
    count = len(said)
    time.sleep(0.1)
    assert count >= 2 and len(said) == count
    assert said[0].strip().startswith("[3/5] cycle simulation: still running after")
    with _still_running(None, "quiet", every=0.01):
        time.sleep(0.05)
