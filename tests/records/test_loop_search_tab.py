"""The loop-search tab of run.rrd, from what it logs: labels that do not overlap at the size the viewer
draws them, a zoomed view that holds every key loop, and each search's convergence on its own x axis
of iterations."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.records.base import LoopCurves, MapRecord, SearchRecord
from pipeline.records.loop_search_tab import PLOT, LoopSearchTab
from pipeline.settings import SearchSettings
from pipeline.stages.maps import curvature_map
from pipeline.stages.search import search_loop

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)
ELLIPSE_II = EllipseLoop((1.75, -0.15), (0, 1), 0.49696, 0.20122, -0.04531)
#: the viewer's label text: about 7 px a character and 14 px a line (Rerun's UI font at 12 pt)
CHAR_PX, LINE_PX = 7.0, 14.0


class Logged:
    """A stand-in for the recording stream: every archetype logged, by entity path."""

    def __init__(self):
        self.entities = {}

    def log(self, path, archetype, static=False):
        self.entities[path] = archetype


@pytest.fixture(scope="module")
def tab(paper_arm):
    logged = Logged()
    tab = LoopSearchTab(logged)
    maps = curvature_map(paper_arm, ELLIPSE_I.start)
    tab.map(MapRecord(maps))
    t = np.arange(256) / 256
    newton = search_loop(paper_arm, ELLIPSE_I)
    steepest = search_loop(paper_arm, ELLIPSE_I, SearchSettings(method="steepest-descent"))
    loops = {"initial": ELLIPSE_I, "first_root": newton.loop, "selected": newton.loop, "note_ellipse_II": ELLIPSE_II}
    tab.loops(LoopCurves({name: loop.plane_points(t) for name, loop in loops.items()}))
    for result in (newton, steepest):
        tab.search(SearchRecord(result.method, result.iterates, ("a", "b", "phi"), 0.01))
    return tab, logged.entities, maps, loops, {"newton": newton, "steepest-descent": steepest}


def _labels(entities, prefix):
    """(positions (N, 2), texts) of every labelled point under ``prefix``."""
    at, texts = [], []
    for path, archetype in entities.items():
        if path.startswith(prefix) and getattr(archetype, "labels", None) is not None:
            positions = archetype.positions.as_arrow_array().to_pylist()
            at += positions
            texts += archetype.labels.as_arrow_array().to_pylist()
    return np.array(at), texts


def _overlaps(at, texts, units_per_px):
    """The pairs of labels whose boxes (centred on their points, as the viewer draws them) intersect."""
    half = np.array([[len(s) * CHAR_PX / 2, LINE_PX / 2] for s in texts]) * units_per_px
    return [
        (texts[i], texts[j])
        for i in range(len(texts))
        for j in range(i + 1, len(texts))
        if np.all(np.abs(at[i] - at[j]) < half[i] + half[j])
    ]


def test_no_two_labels_of_the_map_or_of_a_plot_overlap(tab):
    _, entities, maps, _, _ = tab
    count = len(maps.axis)
    # the whole map at the browser check's size: the image and its margins in a view about 380 px tall
    at, texts = _labels(entities, "maps/")
    assert len(texts) >= 14 and not [t for t in texts if "loop" in t or "root" in t]  # loops are named in the legend
    assert _overlaps(at, texts, units_per_px=1.2 * count / 380) == []
    for method in ("newton", "steepest-descent"):  # a plot box and its margins in a view about 180 px tall
        at, texts = _labels(entities, f"loop_search/{method}/plot")
        assert "iteration" in texts and _overlaps(at, texts, units_per_px=(PLOT[1] + 36) / 180) == []


def test_the_zoomed_view_holds_every_key_loop_and_is_a_zoom(tab):
    tab_, _, maps, loops, _ = tab
    x0, x1, y0, y1 = tab_.zoom
    start, step, count = maps.axis[0], maps.axis[1] - maps.axis[0], len(maps.axis)
    for loop in loops.values():  # the image's pixels of each loop, from the map's own axis (θ_q up)
        pts = loop.plane_points(np.arange(512) / 512)
        px = (pts[:, 0] - start) / step + 0.5
        py = count - 0.5 - (pts[:, 1] - start) / step
        assert x0 <= px.min() and px.max() <= x1 and y0 <= py.min() and py.max() <= y1
    assert x1 - x0 == pytest.approx(y1 - y0) and x1 - x0 < 0.3 * count  # square, and a real zoom


def test_each_search_is_plotted_against_its_own_iterations(tab):
    _, entities, _, _, results = tab
    for method, result in results.items():
        z = np.log10(np.abs(result.iterates.zeta))
        line = np.array(entities[f"loop_search/{method}/plot/line"].strips.as_arrow_array().to_pylist()[0])
        n = len(z)
        np.testing.assert_allclose(line[:, 0], np.arange(n) / (n - 1) * PLOT[0])  # x: the iteration, to the box
        assert line[0, 1] < line[-1, 1] and np.all(np.diff(line[:, 1]) * np.diff(z) <= 0)  # y: log |ζ|, up
        _, texts = _labels(entities, f"loop_search/{method}/plot/values")
        ticks = [int(t) for t in texts if t.isdigit()]
        assert ticks[0] == 0 and max(ticks) <= n - 1 < 2.5 * max(ticks)  # its own x axis: 0 to its last iteration
    assert len(results["steepest-descent"].iterates.zeta) > 5 * len(results["newton"].iterates.zeta)


def test_loops_in_three_joints_get_a_legend_of_what_was_drawn():
    logged = Logged()
    tab = LoopSearchTab(logged)
    ring = np.column_stack([np.cos(np.linspace(0, 6, 50)), np.sin(np.linspace(0, 6, 50)), np.zeros(50)])
    tab.loops(LoopCurves({"initial": ring, "selected": 0.5 * ring}, ((0.2 * ring, 0.1),)))
    text = logged.entities["maps/legend"].text.as_arrow_array().to_pylist()[0]
    assert tab.joint_space and "joint space" in text and "the initial loop" in text and "the selected loop" in text
    assert "thin, grey: 1 loop of the traced set" in text
