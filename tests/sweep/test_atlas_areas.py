"""Several areas in one atlas sweep (``[[sweep.vary]] key = "loop.area"``): one atlas per area, as
panels of atlas.png, sections of report.md and layers (tabs) of sweep.rrd; each row's loops have its
area."""

import math
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from rerun.chunk import RrdReader

from pipeline.run.spec import load_spec
from pipeline.sweep.atlas import atlas_vary, build_atlases
from pipeline.sweep.engine import run_sweep
from pipeline.sweep.table import TABLE

from specs import SWEEP, write_spec

AREAS = SWEEP + '[[sweep.vary]]\nkey = "loop.area"\nvalues = [0.2, 0.5]\n'

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def two_areas(tmp_path_factory):
    folder = tmp_path_factory.mktemp("areas")
    spec = load_spec(write_spec(folder, AREAS))
    outcome = run_sweep(spec, folder / "sweep", workers=1, progress=lambda _: None, bar=lambda _: None)
    assert outcome.exit_code == 0 and outcome.tasks == 40
    return spec, folder / "sweep", pq.read_table(folder / "sweep" / TABLE).to_pylist()


def test_each_area_is_an_atlas_of_the_whole_grid(two_areas):
    spec, _, rows = two_areas
    assert atlas_vary(spec.sweep, spec.plane) is not None
    atlases = build_atlases(spec.sweep, spec.plane, rows, spec.search.min_clearance)
    assert [a.layer for a in atlases] == [0.2, 0.5] and [a.label for a in atlases] == ["area 0.2 rad²", "area 0.5 rad²"]
    for atlas in atlases:
        assert atlas.kind.shape == (5, 4) and (atlas.kind != 0).all()  # every cell of every layer has its row
    for row in rows:  # the loops searched have the row's area: a and b scaled together, b/a kept
        assert row["loop_search.area"] == pytest.approx(row["loop.area"], rel=1e-12)
        a, b = row["loop_search.initial.a"], row["loop_search.initial.b"]
        assert b / a == pytest.approx(0.25 / 0.4, rel=1e-12) and math.pi * a * b == pytest.approx(row["loop.area"])


def test_the_records_have_a_layer_per_area(two_areas):
    _, folder, _ = two_areas
    report = (folder / "report.md").read_text()
    assert "## Atlas, area 0.2 rad²" in report and "## Atlas, area 0.5 rad²" in report
    assert (folder / "figures" / "atlas.png").stat().st_size > 10_000
    summary = str(RrdReader(folder / "sweep.rrd").store().summary())
    for layer in ("area_0.2", "area_0.5"):
        assert f"/atlas/{layer}/clearance " in summary and f"/atlas/{layer}/legend " in summary
    verify = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(folder / "sweep.rrd")])
    assert verify.returncode == 0


def test_an_area_the_axes_cannot_reach_is_a_spec_error(tmp_path):
    from pipeline.errors import SpecError

    with pytest.raises(SpecError, match=r"loop.area = 30 rad² makes the semi-axes a = 3.909, b = 2.443 rad"):
        load_spec(write_spec(tmp_path, AREAS.replace("values = [0.2, 0.5]", "values = [0.2, 30.0]")))
