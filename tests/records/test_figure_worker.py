"""The figures drawn in the worker process: the same files as drawn in the run's own, and a run that
loses its worker still has every figure."""

import os
import pickle
import signal
import subprocess
import sys
import time

import pytest

from pipeline.records.figure_kinds import FIGURES
from pipeline.records.figure_worker import FigureWorker
from pipeline.records.figures import draw_figures
from pipeline.run.experiment import build, run_stages
from pipeline.run.spec import load_spec

from specs import ROOT, write_spec


def wait_for(condition, timeout=120.0):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


def short_result(tmp_path):
    res = build(load_spec(write_spec(tmp_path)))
    return run_stages(res, progress=lambda s: None).snapshot()


def test_the_worker_draws_what_this_process_draws(tmp_path):
    res = short_result(tmp_path)
    worker = FigureWorker(tmp_path / "worker")
    worker.update(res)
    names = [k.name for k in FIGURES if k.ready(res)]
    wait_for(lambda: len(worker.submitted) == len(names))  # the worker took every figure
    group = worker.proc.pid
    drawn = worker.finish(res)
    assert [p.name for p in drawn] == names and len(names) >= 6 and not worker.pending
    with pytest.raises(ProcessLookupError):  # the worker and its copy have ended (and were reaped)
        os.killpg(group, 0)
    here = draw_figures(res, tmp_path / "here", names)
    for a, b in zip(drawn, here):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_workers_that_die_leave_their_figures_to_the_run(tmp_path):
    res = short_result(tmp_path)
    worker = FigureWorker(tmp_path / "figures")
    assert worker.proc is not None and len(worker.channels) == 2
    os.killpg(worker.proc.pid, signal.SIGKILL)  # the worker and its copy, by their process group
    worker.proc.wait()
    worker.update(res)
    wait_for(lambda: len(worker.lost) == 2)  # a job each dead worker could not take
    drawn = worker.finish(res)
    assert [p.name for p in drawn] == [k.name for k in FIGURES if k.ready(res)]
    assert all(p.stat().st_size > 10_000 for p in drawn)


def test_when_one_worker_dies_the_other_draws_the_rest(tmp_path):
    res = short_result(tmp_path)
    worker = FigureWorker(tmp_path / "figures")
    worker.update(res)
    first, copy = worker.channels
    wait_for(lambda: first.submitted and copy.submitted)  # both workers exist and each holds a figure
    assert worker.proc is not None
    worker.proc.kill()  # the process itself; its forked copy goes on
    worker.proc.wait()
    names = [k.name for k in FIGURES if k.ready(res)]
    drawn = worker.finish(res)
    assert [p.name for p in drawn] == names
    assert len(copy.submitted) >= len(names) - 2 and len(worker.lost) <= 2  # at most the jobs the first held


def test_a_script_without_a_main_guard_runs_once(tmp_path):
    """The worker is a plain subprocess: a researcher's script that runs the pipeline at import level is
    not run again by it (a multiprocessing child would import the script's __main__ again)."""
    spec = write_spec(tmp_path)
    marker = tmp_path / "ran.txt"
    script = tmp_path / "script.py"
    script.write_text(
        "from pipeline.cli import main\n"
        f"open({str(marker)!r}, 'a').write('ran\\n')\n"
        f"main(['run', {str(spec)!r}, '--out', {str(tmp_path / 'run')!r}, '--rerun', 'off'])\n"
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert marker.read_text() == "ran\n"
    assert (tmp_path / "run" / "figures" / "fig4_tracking.png").is_file()


def test_the_results_reach_the_worker_without_scipy_or_pinocchio(tmp_path):
    """What the worker unpickles names no module that imports scipy or Pinocchio (their imports would
    cost the worker more than a figure), and still draws every figure (the first test compares them)."""
    res = short_result(tmp_path)
    data = pickle.dumps(res)
    code = (
        "import pickle, sys; pickle.loads(sys.stdin.buffer.read()); "
        "print(','.join(m for m in ('scipy', 'pinocchio', 'matplotlib') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.decode().strip() == ""
    copy = pickle.loads(data)  # the stages' own objects, methods and properties included
    assert copy.tracking.c_w.max_tracking_error == res.tracking.c_w.max_tracking_error
    assert copy.search.selected.describe() == res.search.selected.describe()


def test_log_axes_are_labelled_in_plain_text(tmp_path, monkeypatch):
    """10ⁿ and short numbers instead of mathtext (whose parser costs a tenth of a figure's time)."""
    import matplotlib.mathtext

    from pipeline.records.figures import _decade, _number

    assert [_decade(v) for v in (1e-15, 1.0, 1e3, 2e-3)] == ["10⁻¹⁵", "10⁰", "10³", "0.002"]
    assert [_number(v) for v in (0.1, 0.2, 0.3, 0.4, 0.5, 0.9, 1.0, 20.0)] == [
        "0.1",
        "0.2",
        "0.3",
        "",
        "0.5",
        "",
        "1",
        "20",
    ]
    parsed = []
    original = matplotlib.mathtext.MathTextParser.parse
    monkeypatch.setattr(
        matplotlib.mathtext.MathTextParser,
        "parse",
        lambda self, s, *a, **k: parsed.append(s) or original(self, s, *a, **k),
    )
    res = short_result(tmp_path)
    drawn = draw_figures(res, tmp_path / "figures", ["search_convergence.png", "search_curve.png"])
    assert len(drawn) == 2 and parsed == []
