"""The recorders' curvature colours are matplotlib's RdBu_r, as in the figures, without importing matplotlib."""

import subprocess
import sys

import matplotlib
import numpy as np

from pipeline.records.colormap import curvature_colors, curvature_rgb8, rdbu_r

from specs import ROOT, write_spec


def test_the_colours_are_matplotlibs_rdbu_r_between_the_98th_percentiles():
    f = np.random.default_rng(3).normal(size=(40, 70)) * 2.5
    f[0, :5] = [0.0, 1e3, -1e3, np.percentile(np.abs(f), 98), 0.0]
    lim = np.percentile(np.abs(f), 98)
    ref = matplotlib.colormaps["RdBu_r"](np.clip(0.5 + 0.5 * f / lim, 0, 1))[..., :3]
    np.testing.assert_allclose(curvature_colors(f), ref, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(curvature_rgb8(f), np.round(255 * ref).astype(np.uint8))
    x = np.linspace(0.0, 1.0, 20001)  # every entry of the table, and its edges
    np.testing.assert_allclose(rdbu_r(x), matplotlib.colormaps["RdBu_r"](x)[:, :3], rtol=0, atol=1e-15)


def test_a_run_imports_matplotlib_rerun_and_mcap_only_in_its_workers(tmp_path):
    """The run's own process never imports matplotlib (the colours come from this module, the figures
    from the workers), nor Rerun and the MCAP writer (each recorder runs in a process of its own)."""
    spec = write_spec(tmp_path)
    code = (
        "import sys; from pipeline.cli import main; "
        f"code = main(['run', {str(spec)!r}, '--out', {str(tmp_path / 'run')!r}]); "
        "print(code, *(m in sys.modules for m in ('matplotlib', 'rerun', 'mcap', 'foxglove')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-5:] == ["0", "False", "False", "False", "False"]
    assert (tmp_path / "run" / "figures" / "fig2_curvature_map.png").is_file()  # drawn, by the workers
    assert (tmp_path / "run" / "run.rrd").stat().st_size > 0 and (tmp_path / "run" / "run.mcap").stat().st_size > 0
