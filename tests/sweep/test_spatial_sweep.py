"""A Monte Carlo of the correction on SO(3) over spatial plants, as a sweep on a local Dask cluster: every
task's row holds the correction's cycles and final rotation, equal to the same task run alone, and the sweep
has no atlas (the loop is in three joints, no joint plane)."""

import json

import numpy as np
import pyarrow.parquet as pq

from pipeline.run.runner import run_spec
from pipeline.run.spec import load_spec
from pipeline.sweep.engine import run_sweep
from pipeline.sweep.table import TABLE
from pipeline.sweep.task import flatten

from specs import ROOT

SPEC = ROOT / "experiments" / "spatial_robust_montecarlo.toml"


def test_a_spatial_monte_carlo_sweep_gives_each_plants_correction(tmp_path):
    text = SPEC.read_text().replace("../robots/", f"{ROOT / 'robots'}/")
    text = text.replace("values = [0.01, 0.05, 0.1]", "values = [0.05]").replace(
        "range = [1, 20, 20]", "range = [1, 3, 3]"
    )
    path = tmp_path / "mc.toml"
    path.write_text(text)
    spec = load_spec(path)
    outcome = run_sweep(spec, tmp_path / "sweep", workers=2, progress=lambda _: None, bar=lambda _: None)
    assert outcome.exit_code == 0 and outcome.status == "complete"
    rows = pq.read_table(tmp_path / "sweep" / TABLE).to_pylist()
    assert [r["plant.seed"] for r in rows] == [1, 2, 3] and all(r["status"] == "complete" for r in rows)
    assert not (tmp_path / "sweep" / "figures" / "atlas.png").exists()
    for row in rows:
        assert row["robustness.open_loop.rotation_drift_per_cycle"] > 5e-4  # each plant's own open-loop turn
        assert row["robustness.corrected.success"] and row["robustness.corrected.cycles"] <= 8
        assert row["robustness.corrected.final_rotation"] <= 1e-10
    _, task = spec.tasks()[1]
    out = run_spec(task, tmp_path / "alone", rerun="off", progress=lambda _: None)
    alone = flatten(json.loads((out.run_dir / "results.json").read_text()))
    for key in ("robustness.corrected.cycles", "robustness.corrected.final_rotation"):
        assert np.isclose(rows[1][key], alone[key], rtol=0, atol=1e-15), key


def test_a_sweep_leaves_nothing_in_the_temporary_folder(tmp_path, monkeypatch):
    """The local cluster's scratch space and the perturbed plants' folders go with the sweep: TMPDIR (the
    workers' too) holds nothing of it afterwards."""
    import tempfile

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))
    monkeypatch.setattr(tempfile, "tempdir", None)  # read TMPDIR again
    text = SPEC.read_text().replace("../robots/", f"{ROOT / 'robots'}/")
    text = text.replace("values = [0.01, 0.05, 0.1]", "values = [0.05]").replace(
        "range = [1, 20, 20]", "range = [1, 2, 2]"
    )
    path = tmp_path / "mc.toml"
    path.write_text(text)
    outcome = run_sweep(load_spec(path), tmp_path / "sweep", workers=1, progress=lambda _: None, bar=lambda _: None)
    assert outcome.exit_code == 0
    assert sorted(p.name for p in scratch.iterdir()) == []
