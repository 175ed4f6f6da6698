"""The loop-search tab of run.rrd: Fig. 2 whole and zoomed on the key loops, its legend, and the searches'
convergence, each method against its own iterations.

Entities (pixel coordinates of the map image, θ_q up):

- ``maps/curvature``: F as an image; ``maps/curvature_zero`` (F = 0, black) and ``maps/singular_set``
  (det J_G = 0, magenta), thinner than the key loops; ``maps/axes``: ticks at whole radians, their
  values and the axes' names;
- ``maps/traced``: the traced ζ = target set, thin, pale grey to steel blue by clearance;
  ``maps/loops/<name>``: the key loops, thick, in the figures' colours and named in the legend (no
  label on the map, where labels of loops a few pixels apart would print over each other);
- ``maps/legend``: what this run drew, and only that;
- ``loop_search/<method>/plot``: log₁₀ of the search's residual against iteration, drawn in a plot
  box of its own (:data:`PLOT`) with its ticks, so that a search of five Newton steps and one of
  three hundred descent steps each fill their own x axis.

The zoomed view's bounds (:attr:`LoopSearchTab.zoom`) hold every key loop with a margin: the loops
of the note are a few pixels across at the whole map's scale.

Loops in three joints (a spatial arm's) are 3-D curves in ``joint_space`` instead of the map.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..words import counted
from .base import LoopCurves, MapRecord, SearchRecord
from .colormap import curvature_limit, curvature_rgb8

#: the key loops of Fig. 2: their colour (as in fig2_curvature_map.png) and name
KEY_LOOPS = {
    "initial": ((255, 127, 14), "the initial loop"),
    "first_root": ((214, 39, 40), "the search's first root"),
    "selected": ((44, 160, 44), "the selected loop"),
    "note_ellipse_II": ((148, 103, 189), "the note's ellipse II"),
}
COLOUR_WORDS = {
    (255, 127, 14): "orange",
    (214, 39, 40): "red",
    (44, 160, 44): "green",
    (148, 103, 189): "purple",
}
PLOT = (200.0, 64.0)  #: the convergence plot's box, width × height, in its view's units
#: line widths in the viewer's UI points (a negative radius in Rerun): the same on screen whole and zoomed
KEY_WIDTH, LINE_WIDTH, TRACED_WIDTH = -2.5, -0.8, -0.6
METHOD_COLOURS = {"newton": (31, 119, 180), "gauss-newton": (31, 119, 180), "steepest-descent": (255, 127, 14)}
ZOOM_MARGIN = 0.35  #: the zoomed view's margin around the key loops, a share of their extent


class Pixels:
    """Joint-plane coordinates (θ_p, θ_q) [rad] to the map image's pixels (θ_q up)."""

    def __init__(self, axis: np.ndarray):
        self.start, self.step, self.count = float(axis[0]), float(axis[1] - axis[0]), len(axis)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        x = (points[:, 0] - self.start) / self.step + 0.5
        y = self.count - 0.5 - (points[:, 1] - self.start) / self.step
        return np.stack([x, y], -1)


def inside_runs(strip: np.ndarray, size: float) -> list[np.ndarray]:
    """The runs of a polyline (N, 2) [px] that lie inside the square image [0, size]²: a loop that leaves
    the map is drawn up to its edge, not over the axes."""
    inside = np.all((strip >= 0.0) & (strip <= size), axis=1)
    runs, start = [], None
    for k, keep in enumerate([*inside.tolist(), False]):
        if keep and start is None:
            start = k
        elif not keep and start is not None:
            if k - start > 1:
                runs.append(strip[start:k])
            start = None
    return runs


def nice_ticks(low: float, high: float, most: int = 6) -> np.ndarray:
    """Tick values in [low, high] at a step of 1, 2 or 5 × 10ᵏ, at most ``most`` of them."""
    span = max(high - low, 1e-12)
    for exponent in range(int(np.floor(np.log10(span / most))) - 1, 20):
        for m in (1, 2, 5):
            step = m * 10.0**exponent
            ticks = np.arange(np.ceil(low / step) * step, high + 1e-9 * span, step)
            if len(ticks) <= most:
                return ticks
    return np.array([low, high])


class LoopSearchTab:
    """What the loop-search tab draws, and its views; one per recording."""

    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.pixels: Pixels | None = None
        self.joint_space = False  #: the loops are drawn in three joints (a 3-D view in place of the map's)
        self.zoom: tuple[float, float, float, float] | None = None  #: x0, x1, y0, y1 [px] of the zoomed view
        self.methods: list[str] = []  #: the searches plotted, in order
        self._map_words: list[str] = []  #: the legend's lines about the map itself
        self._drawn: list[str] = []  #: the legend's lines about the loops drawn
        self._legend_written = False

    def map(self, item: MapRecord) -> None:
        """F as an image, its zero lines and the singular set, the axes, and the legend so far."""
        maps = item.maps
        self.pixels = pixels = Pixels(maps.axis)
        lim = curvature_limit(maps.curvature)
        image = curvature_rgb8(maps.curvature)[::-1]  # row i_q = 0 (the lowest θ_q) at the bottom
        self.rec.log("maps/curvature", rr.Image(image), static=True)
        lines = [("maps/curvature_zero", maps.curvature_zero, [0, 0, 0], "black: F = 0")]
        lines.append(("maps/singular_set", maps.singular_set, [200, 0, 200], "magenta: det J_G = 0 (the singular set)"))
        drawn = []
        for path, strips, colour, words in lines:
            if strips:
                self.rec.log(
                    path, rr.LineStrips2D([pixels(x) for x in strips], colors=colour, radii=LINE_WIDTH), static=True
                )
                drawn.append(words)
        p, q = (i + 1 for i in maps.plane)
        lo, hi = float(maps.axis[0]), float(maps.axis[-1])
        self._map_words = [
            f"**Fig. 2** on the plane of joints {p} and {q} ({len(maps.axis)} × {len(maps.axis)} samples); the "
            "left view whole, the one below it zoomed on the key loops.\n",
            f"- x: θ{p} from {lo:.3f} to {hi:.3f} rad, left to right; y: θ{q}, bottom to top",
            f"- colour: F from −{lim:.3g} (blue) through 0 (white) to +{lim:.3g} rad⁻¹ (red), clipped",
            *(f"- {w}" for w in drawn),
        ]
        if len(maps.start) > 2:
            held = ", ".join(f"θ{k + 1} = {v:.3g}" for k, v in enumerate(maps.start) if k not in maps.plane)
            self._map_words.append(f"- a slice: {held} rad held")
        self._axes(maps, p, q)

    def _axes(self, maps: Any, p: int, q: int) -> None:
        """Tick marks at whole radians along the image's bottom and left edges, their values, and the axes'
        names: the 2D view draws no axes of its own."""
        assert self.pixels is not None
        pixels, count = self.pixels, len(maps.axis)
        tick = count / 60
        lo, hi = float(maps.axis[0]), float(maps.axis[-1])
        values = np.arange(np.ceil(lo), np.floor(hi) + 1)
        bottom = pixels(np.column_stack([values, np.full_like(values, lo)]))[:, 0]
        left = pixels(np.column_stack([np.full_like(values, lo), values]))[:, 1]
        marks = [[[x, count], [x, count + tick]] for x in bottom] + [[[0, y], [-tick, y]] for y in left]
        self.rec.log("maps/axes/ticks", rr.LineStrips2D(marks, colors=[60, 60, 60], radii=0.2 * tick), static=True)
        labels = [f"{v:g}".replace("-", "−") for v in values]
        at = np.concatenate(
            [
                np.column_stack([bottom, np.full_like(bottom, count + 2.5 * tick)]),
                np.column_stack([np.full_like(left, -2.5 * tick), left]),
            ]
        )
        values_2d = rr.Points2D(at, labels=labels + labels, radii=0.01, colors=[60, 60, 60], show_labels=True)
        self.rec.log("maps/axes/values", values_2d, static=True)
        names = [[count / 2, count + 7.5 * tick], [-2.5 * tick, -5 * tick]]  # θ_q's name above its axis
        self.rec.log(
            "maps/axes/names",
            rr.Points2D(
                names, labels=[f"θ{p} [rad]", f"θ{q} [rad]"], radii=0.01, colors=[20, 20, 20], show_labels=True
            ),
            static=True,
        )

    def loops(self, item: LoopCurves) -> None:
        """The traced set and the key loops over the map (or in joint space), and the zoomed view's bounds."""
        if any(pts.shape[1] == 3 for pts in item.loops.values()):
            self._loops_in_space(item)
            return
        pixels = self.pixels

        def place(pts: np.ndarray) -> list[np.ndarray]:
            if pixels is None:
                return [pts * np.array([1.0, -1.0])]
            return inside_runs(pixels(pts), float(pixels.count))

        drawn = []
        if item.traced:  # the traced set: thin, unnamed, from pale grey (no clearance) to steel blue (the most)
            raw = np.array([c for _, c in item.traced], float)  # inf: its plane holds no singular configuration
            top = float(np.max(raw[np.isfinite(raw)], initial=0.0)) or 1.0
            clearances = np.where(np.isposinf(raw), top, np.where(np.isfinite(raw), np.maximum(raw, 0.0), 0.0))
            share = clearances / clearances.max() if clearances.max() > 0 else clearances
            pale, blue = np.array([205, 205, 210]), np.array([70, 110, 160])
            shades = np.round(pale + np.outer(share, blue - pale)).astype(np.uint8)
            shaded = [(run, shade) for (pts, _), shade in zip(item.traced, shades) for run in place(pts)]
            if shaded:
                strips, colors = [r for r, _ in shaded], np.array([c for _, c in shaded])
                self.rec.log("maps/traced", rr.LineStrips2D(strips, radii=TRACED_WIDTH, colors=colors), static=True)
                drawn.append(
                    f"- thin, pale grey to steel blue by clearance (0 to {clearances.max():.3g} rad): "
                    f"{counted(len(item.traced), 'loop')} of the traced ζ = target set"
                )
        extent = []
        for name, pts in item.loops.items():  # the key loops: thick, in the figure's colours, named in the legend
            color, label = KEY_LOOPS.get(name, ((0, 0, 0), name.replace("_", " ")))
            runs = place(pts)
            if not runs:
                continue
            self.rec.log(f"maps/loops/{name}", rr.LineStrips2D(runs, radii=KEY_WIDTH, colors=[color]), static=True)
            drawn.append(f"- {COLOUR_WORDS.get(color, 'black')}, thick: {label}")
            extent += runs
        self._drawn = drawn
        if extent and pixels is not None:
            self.zoom = _bounds(np.concatenate(extent), float(pixels.count))
        self._legend()

    def _loops_in_space(self, item: LoopCurves) -> None:
        """Loops in three joints as 3-D curves (x, y, z = the joints' values [rad]): the key loops thick and
        labelled, the traced ones thin and grey."""
        self.joint_space = True
        drawn = []
        if item.traced:
            strips = [pts for pts, _ in item.traced]
            self.rec.log(
                "joint_space/traced", rr.LineStrips3D(strips, radii=0.003, colors=[190, 190, 200]), static=True
            )
            drawn.append(f"- thin, grey: {counted(len(item.traced), 'loop')} of the traced set")
        for name, pts in item.loops.items():
            color, label = KEY_LOOPS.get(name, ((0, 0, 0), name.replace("_", " ")))
            strip = rr.LineStrips3D([pts], radii=0.008, colors=[color], labels=[label], show_labels=True)
            self.rec.log(f"joint_space/loops/{name}", strip, static=True)
            drawn.append(f"- {COLOUR_WORDS.get(color, 'black')}, thick and labelled: {label}")
        self._map_words = [
            "**The loops in joint space**: x, y and z are the angles [rad] of the three joints the loop moves "
            "(the base's attitude has no map to draw on).\n"
        ]
        self._drawn = drawn
        self._legend()

    def _legend(self) -> None:
        """The legend, once: when the loops are drawn (or, without loops, as the recording ends): a replay
        of the run's MCAP writes the same document."""
        if self._map_words and not self._legend_written:
            text = "\n".join([*self._map_words, *self._drawn])
            self.rec.log("maps/legend", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)
            self._legend_written = True

    def finish(self) -> None:
        """As the recording ends: the legend of a map whose loops never came."""
        self._legend()

    def search(self, item: SearchRecord) -> None:
        """log₁₀ of the residual against iteration, in a plot box of the method's own: the line, a frame,
        ticks with their values and the axes' names."""
        z = np.log10(np.maximum(np.abs(np.asarray(item.iterates.zeta, float)), 1e-300))
        if not z.size:
            return
        width, height = PLOT
        last = max(len(z) - 1, 1)
        top, bottom = float(np.ceil(z.max())), float(np.floor(z.min()))
        if top == bottom:
            top, bottom = top + 1, bottom - 1

        def across(v: Any) -> Any:  # an iteration to the box's x
            return v / last * width

        def up(v: Any) -> Any:  # a value of log₁₀ to the box's y, down in a 2D view: larger values higher
            return (top - v) / (top - bottom) * height

        x, y = across(np.arange(len(z))), up(z)
        root = f"loop_search/{item.method}/plot"
        colour = METHOD_COLOURS.get(item.method, (44, 160, 44))
        self.rec.log(
            f"{root}/line", rr.LineStrips2D([np.column_stack([x, y])], radii=0.6, colors=[colour]), static=True
        )
        self.rec.log(f"{root}/iterates", rr.Points2D(np.column_stack([x, y]), radii=1.0, colors=[colour]), static=True)
        frame = np.array([[0, 0], [width, 0], [width, height], [0, height], [0, 0]])
        self.rec.log(f"{root}/frame", rr.LineStrips2D([frame], radii=0.25, colors=[90, 90, 90]), static=True)
        xt = nice_ticks(0.0, float(last))
        xt = xt[xt == np.round(xt)]  # iterations are whole
        yt = nice_ticks(bottom, top)
        tick = 2.0
        marks = [[[across(v), height], [across(v), height + tick]] for v in xt]
        marks += [[[0, up(v)], [-tick, up(v)]] for v in yt]
        self.rec.log(f"{root}/ticks", rr.LineStrips2D(marks, radii=0.25, colors=[90, 90, 90]), static=True)
        at = [[across(v), height + 3.5 * tick] for v in xt] + [[-4.5 * tick, up(v)] for v in yt]
        labels = [f"{int(v)}" for v in xt] + [f"{v:g}".replace("-", "−") for v in yt]
        self.rec.log(
            f"{root}/values",
            rr.Points2D(at, labels=labels, radii=0.01, colors=[60, 60, 60], show_labels=True),
            static=True,
        )
        # the x axis's name after its last tick, on the ticks' line; the y axis's name above it
        names = [[width + 13 * tick, height + 3.5 * tick], [6 * tick, -6 * tick]]
        self.rec.log(
            f"{root}/names",
            rr.Points2D(
                names, labels=["iteration", f"log₁₀ {item.quantity}"], radii=0.01, colors=[20, 20, 20], show_labels=True
            ),
            static=True,
        )
        if item.method not in self.methods:
            self.methods.append(item.method)

    def view(self) -> Any:
        """The tab: the whole map over its zoomed view on the left; the legend over the convergence plots,
        one per method, on the right."""
        if self.joint_space:
            left: Any = rrb.Spatial3DView(origin="/joint_space", name="the loops in joint space [rad]")
        else:
            whole = rrb.Spatial2DView(
                origin="/maps", contents=["/maps/**", "- /maps/legend"], name="Fig. 2: F on the joint plane"
            )
            bounds = None
            if self.zoom is not None:
                x0, x1, y0, y1 = self.zoom
                bounds = rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1])
            zoomed = rrb.Spatial2DView(
                origin="/maps",
                contents=["/maps/**", "- /maps/legend"],
                name="Fig. 2, zoomed on the key loops",
                visual_bounds=bounds,
            )
            left = rrb.Vertical(whole, zoomed, row_shares=[1, 1])
        width, height = PLOT
        plot_bounds = rrb.VisualBounds2D(x_range=[-16.0, width + 50.0], y_range=[-20.0, height + 16.0])
        plots = [
            rrb.Spatial2DView(
                origin=f"/loop_search/{method}/plot",
                name=f"{method}: log₁₀ of the residual per iteration",
                visual_bounds=plot_bounds,
            )
            for method in self.methods
        ]
        legend = rrb.TextDocumentView(origin="/maps/legend", name="legend")
        below: Any = rrb.Vertical(*plots) if plots else rrb.TextDocumentView(origin="/loop_search", name="no search")
        right = rrb.Vertical(legend, below, row_shares=[1, 1])
        return rrb.Horizontal(left, right, column_shares=[1, 1], name="loop search")


def _bounds(points: np.ndarray, size: float) -> tuple[float, float, float, float]:
    """A square around ``points`` [px] with :data:`ZOOM_MARGIN` of their extent on each side (at least a
    twentieth of the map), inside the image [0, size]²: (x0, x1, y0, y1)."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    half = max(float(np.max(high - low)) * (0.5 + ZOOM_MARGIN), size / 40)
    half = min(half, size / 2)
    x0, y0 = (float(np.clip(c - half, 0.0, size - 2 * half)) for c in centre)
    return x0, x0 + 2 * half, y0, y0 + 2 * half
