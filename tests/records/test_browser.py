"""run.rrd and sweep.rrd in Rerun's web viewer, in a real browser (headless Chromium, 1600 × 1000),
tab by tab, when Chromium is installed.

Each tab's picture is checked view by view (pixel statistics of a rectangle inside each view of the
layout the blueprint gives that tab): a view that is blank or says "No data available" is almost one
colour, one with a plot, a text or the arm is not, and a plot or the arm has colour. The pictures are
kept in logs/browser-check/ for a person to look at (a CI artefact).
"""

import shutil

import numpy as np
import pytest
from matplotlib import image

from pipeline.cli import main
from pipeline.run.screenshot import find_chromium

from specs import ROOT

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(find_chromium() is None, reason="Chromium is not installed (Debian: apt-get install chromium)"),
]

TOP, BOTTOM, WIDTH = 90, 955, 1600  #: px: below the tab bar and the views' title bars, above the time panel
KEEP = ROOT / "logs" / "browser-check"


def _cells(columns, rows_right=1):
    """Rectangles (x0, y0, x1, y1) inside a two-column tab: the left view, and ``rows_right`` views stacked on
    the right; ``columns`` are the column shares."""
    split = int(WIDTH * columns[0] / sum(columns))
    height = (BOTTOM - TOP) / rows_right
    right = [
        (split + 30, int(TOP + k * height) + 30, WIDTH - 30, int(TOP + (k + 1) * height) - 30)
        for k in range(rows_right)
    ]
    return [(30, TOP, split - 30, BOTTOM)] + right


def _quarters():
    """The loop-search tab's four views: the whole map and the zoomed one on the left, the legend and the
    convergence plots on the right (x0, y0, x1, y1)."""
    half, middle = WIDTH // 2, (TOP + BOTTOM) // 2
    return [
        (30, TOP, half - 30, middle - 30),
        (30, middle + 30, half - 30, BOTTOM),
        (half + 30, TOP, WIDTH - 30, middle - 30),
        (half + 30, middle + 30, WIDTH - 30, BOTTOM),
    ]


def _look(path, rect):
    x0, y0, x1, y1 = rect
    pixels = image.imread(path)[y0:y1, x0:x1, :3]
    flat = (pixels * 255).astype(np.uint8).reshape(-1, 3)
    _, counts = np.unique(flat, axis=0, return_counts=True)
    drawn = 1 - counts.max() / len(flat)  # the share of pixels that are not the view's background
    coloured = int(np.sum(pixels.max(axis=2) - pixels.min(axis=2) > 0.25))
    return drawn, coloured


def _shots(run, rrd, name):
    out = run / "figures" / f"{name}.png"
    assert main(["screenshot", str(run), "--rrd", rrd, "--out", str(out), "--tabs"]) == 0
    tabs = sorted(out.parent.glob(f"{name}_*.png"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    KEEP.mkdir(parents=True, exist_ok=True)
    for p in [out, *tabs]:
        shutil.copyfile(p, KEEP / p.name)
    return out, tabs


def test_every_tab_of_the_run_draws_every_view(short_run):
    _, run, _ = short_run
    first, tabs = _shots(run, "run.rrd", "run_rrd")
    assert image.imread(first).shape[:2] == (1000, 1600)
    # overview, loop search, then a tab per motion: simulation initial and converged, tracking C_W and circle
    assert len(tabs) == 6, [p.name for p in tabs]
    layouts = [((3, 2), 1, "text"), (None, 0, "map")] + [((1, 1), 3, "motion")] * 4
    for path, (columns, rows, kind) in zip(tabs, layouts):
        for k, rect in enumerate(_cells(columns, rows) if columns else _quarters()):
            drawn, coloured = _look(path, rect)
            assert drawn > 0.01, f"{path.name}: view {k} is blank or has no data ({drawn:.4f} drawn)"
            if kind == "motion":  # the arm (URDF colours) and plots of coloured lines
                assert coloured > 40, f"{path.name}: view {k} has nothing in colour ({coloured} px)"
    # Fig. 2: F's red and blue halves under the loops
    pixels = image.imread(tabs[1])[..., :3]
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    assert np.sum((r > 0.6) & (g < 0.45) & (b < 0.45)) > 2000
    assert np.sum((b > 0.55) & (r < 0.4) & (g < 0.6)) > 2000
    # the zoomed view (bottom left) holds the selected loop, green (44, 160, 44), large: far more of it than
    # the whole map's view above it shows
    whole, zoomed = (_quarters()[k] for k in (0, 1))

    def green(rect):
        x0, y0, x1, y1 = rect
        p = pixels[y0:y1, x0:x1]
        return int(np.sum((p[..., 1] > 0.5) & (p[..., 0] < 0.3) & (p[..., 2] < 0.3)))

    assert green(zoomed) > 1500 and green(zoomed) > 5 * green(whole)


def test_the_sweep_opens_on_its_atlas(tmp_path):
    spec = tmp_path / "atlas.toml"
    text = (ROOT / "experiments" / "atlas.toml").read_text()
    spec.write_text(text.replace("../robots/", f"{ROOT}/robots/").replace(", 64]", ", 6]"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "sweep")]) == 0
    first, tabs = _shots(tmp_path / "sweep", "sweep.rrd", "sweep_rrd")
    assert len(tabs) == 2  # the atlas, and the headline numbers by task
    drawn, coloured = _look(first, _cells((3, 1))[0])  # what opens: the atlas, in viridis and its fixed colours
    assert drawn > 0.05 and coloured > 5000
    drawn, _ = _look(first, _cells((3, 1))[1])  # its legend
    assert drawn > 0.01
    drawn, coloured = _look(tabs[1], (30, TOP, WIDTH - 30, BOTTOM))
    assert drawn > 0.01 and coloured > 150
