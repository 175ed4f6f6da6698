import os
from pathlib import Path

import pytest

from pipeline.model.planar import PlanarArm

# The suite's environment, whoever runs it: no Rerun analytics from the CLIs the tests start, and
# matplotlib without a display (subprocesses inherit both).
os.environ.setdefault("RERUN_ANALYTICS", "false")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def paper_arm():
    return PlanarArm(ROOT / "robots" / "paper_2link.urdf")


@pytest.fixture(scope="session")
def short_run(tmp_path_factory):
    """One short paper run, shared by the tests that read its records: (exit code, run dir, results)."""
    import json

    from pipeline.cli import main

    from specs import write_spec

    folder = tmp_path_factory.mktemp("short")
    spec = write_spec(folder)
    code = main(["run", str(spec), "--out", str(folder / "run")])
    return code, folder / "run", json.loads((folder / "run" / "results.json").read_text())


@pytest.fixture
def no_figure_worker(monkeypatch):
    """Fail the test if a figure worker is started (for runs refused as bad input)."""

    def no_worker(*args, **kwargs):
        raise AssertionError("a figure worker started for a run that is refused")

    monkeypatch.setattr("pipeline.records.figure_worker.FigureWorker", no_worker)
