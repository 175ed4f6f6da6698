"""The run's timeline: each stage's result as record items, laid end to end.

:func:`records_of` is dispatched on the stage result's *type* (a stage renamed in the progress
output still records); :class:`Timeline` gives each item its start time and hands it to every
recorder. Stages follow one another with a gap of :data:`GAP` seconds.
"""

from __future__ import annotations

from functools import singledispatch
from typing import Any

import numpy as np

from ..records.base import (
    EventRecord,
    LoopCurves,
    MapRecord,
    MotionRecord,
    Record,
    Recorder,
    SearchRecord,
    SummaryRecord,
)
from ..results.maps import CurvatureMap
from ..results.robustness import RobustnessResult
from ..results.rotation_search import RotationSearchStage
from ..results.search import SearchStage
from ..results.simulation import SimulationStage, SpatialCycleResult
from ..results.spatial_robustness import SpatialRobustnessResult
from ..results.spatial_tracking import SpatialTrackingResult
from ..results.tracking import TrackingStage

GAP = 1.0  #: seconds between items on the recorded timeline
ITERATE_STEP = 0.01  #: seconds per search iterate on the timeline
RING = np.linspace(0.0, 1.0, 200)  #: loop parameters at which recorded loops are drawn


@singledispatch
def records_of(result: Any) -> list[Record]:
    """The record items of one stage's result."""
    raise TypeError(f"no record items for {type(result).__name__}")


@records_of.register
def _(result: CurvatureMap) -> list[Record]:
    return [MapRecord(result)]


@records_of.register
def _(result: SearchStage) -> list[Record]:
    items: list[Record] = [
        SearchRecord(r.method, r.iterates, r.parameter_names, ITERATE_STEP)
        for r in (result.result, result.alternative)
        if r is not None
    ]
    loops = {"initial": result.result.initial_loop.plane_points(RING)}
    if result.selected is not None:
        loops["selected"] = result.selected.plane_points(RING)
    if result.result.success and result.result.loop != result.selected:
        loops["first_root"] = result.result.loop.plane_points(RING)
    if result.reference is not None:
        loops["note_ellipse_II"] = result.reference.loop.plane_points(RING)
    traced = []
    if result.curve is not None:  # every fifth traced loop, to show the set without hiding the map
        for branch in result.curve.branches:
            for p in branch[::5]:
                points = result.curve.loop_of(p).plane_points(RING)
                traced.append((points, p.clearance))
    events = [
        EventRecord(f"loop search ({r.method}): {r.message}", "Info" if r.success else "Warning")
        for r in (result.result, result.alternative)
        if r is not None
    ]
    if result.selection is not None:
        sel = result.selection
        named = ", ".join(f"{k} = {v:.5f}" for k, v in sel.loop.describe().items() if isinstance(v, float))
        text = (
            f"selected ({sel.mode}) {sel.loop.family} {named}: ζ = {sel.zeta:.2e} rad — {sel.summary}"
            if sel.runnable
            else f"no loop selected — {sel.summary}"
        )
        level = {"safe": "Info", "below_margin": "Warning"}.get(sel.outcome, "Error")
        events.append(EventRecord(text, level))
    return items + [LoopCurves(loops, tuple(traced))] + events


@records_of.register
def _(result: RotationSearchStage) -> list[Record]:
    first = result.result
    items: list[Record] = [
        SearchRecord(first.method, first.iterates, first.parameter_names, ITERATE_STEP, "|log R*ᵀR_net|")
    ]

    def drawn(loop: Any) -> np.ndarray:  # the loop in the joints it moves: a plane curve, or one in 3-D
        return loop.points(RING)[:, list(getattr(loop, "joints", None) or loop.plane)[:3]]

    loops = {"initial": drawn(first.initial_loop)}
    if result.selected is not None:
        loops["selected"] = drawn(result.selected)
    if first.success and first.loop != result.selected:
        loops["first_root"] = drawn(first.loop)
    traced = []
    if result.curve is not None:
        family = first.initial_loop.make_family()
        traced = [(drawn(family.loop(p.params)), p.clearance) for p in result.curve.points[::5]]
    events: list[Record] = [
        EventRecord(f"loop search ({first.method}): {first.message}", "Info" if first.success else "Warning")
    ]
    if result.selection is not None:
        sel = result.selection
        rotation = ", ".join(f"{x:.2e}" for x in sel.rotation)
        text = (
            f"selected ({sel.mode}) {sel.loop.family} loop: net rotation ({rotation}) rad — {sel.summary}"
            if sel.runnable
            else f"no loop selected — {sel.summary}"
        )
        events.append(EventRecord(text, {"safe": "Info", "below_margin": "Warning"}.get(sel.outcome, "Error")))
    return items + [LoopCurves(loops, tuple(traced))] + events


@records_of.register
def _(result: SimulationStage) -> list[Record]:
    return [
        MotionRecord(
            f"simulation/{r.name}",
            r.trajectory,
            period=r.period,
            turn_per_cycle=r.rotation_per_cycle if isinstance(r, SpatialCycleResult) else r.theta0_change_per_cycle,
            torques=getattr(r, "torques", None),
        )
        for r in result.runs
    ]


@records_of.register
def _(result: TrackingStage) -> list[Record]:
    items: list[Record] = [
        MotionRecord(
            f"tracking/{t.name}",
            t.trajectory,
            t.reference,
            t.tracking_error,
            t.stop,
            t.period,
            t.rotation_per_cycle if isinstance(t, SpatialTrackingResult) else t.theta0_change_per_cycle,
        )
        for t in result.runs
        if len(t.trajectory.t) > 1
    ]
    return items + [
        EventRecord(f"tracking {t.name} ({t.law}): {t.correction.summary}")
        for t in result.runs
        if t.correction is not None
    ]


@records_of.register
def _(result: RobustnessResult) -> list[Record]:
    items: list[Record] = [
        MotionRecord("robustness/open_loop", result.open_loop.trajectory),
        MotionRecord(
            "robustness/C_W_on_plant",
            result.tracking.trajectory,
            result.tracking.reference,
            result.tracking.tracking_error,
        ),
    ]
    if result.corrected is not None:
        items.append(MotionRecord("robustness/corrected", result.corrected))
    return items


@records_of.register
def _(result: SpatialRobustnessResult) -> list[Record]:
    o, c = result.open_loop, result.correction
    items: list[Record] = [
        MotionRecord(
            "robustness/open_loop",
            o.trajectory,
            period=o.period,
            turn_per_cycle=o.rotation_per_cycle,
            torques=o.torques,
        )
    ]
    if result.corrected is not None:
        turns = np.array([k.rotation for k in c.cycles])
        items.append(MotionRecord("robustness/corrected", result.corrected, period=o.period, turn_per_cycle=turns))
    steps = [
        EventRecord(
            f"robustness cycle {k.index} ({k.phase}): rotation ({', '.join(f'{x:.3e}' for x in k.rotation)}) rad, "
            f"aimed at ({', '.join(f'{x:.2e}' for x in k.target)}), attitude error "
            f"{np.linalg.norm(k.attitude_error):.2e} rad, loop step y = ({', '.join(f'{x:.4e}' for x in k.parameter)})"
        )
        for k in c.cycles
    ]
    return items + steps + [EventRecord(f"robustness: {c.summary}", "Info" if result.success else "Error")]


def motion_events(item: MotionRecord) -> list[Record]:
    """The events that go with a motion: it starts (its samples and span), and where a singularity stopped it."""
    traj = item.trajectory
    events: list[Record] = [EventRecord(f"{item.name}: {len(traj.t)} samples over {float(traj.t[-1]):.3f} s")]
    if item.stop is not None:
        events.append(EventRecord(f"{item.name}: {item.stop.message}", "Warning", item.stop.t))
    return events


def duration(item: Record) -> float:
    """How long an item occupies the timeline, s (its own time, then :data:`GAP`)."""
    if isinstance(item, MotionRecord):
        return float(item.trajectory.t[-1]) + GAP
    if isinstance(item, SearchRecord):
        return item.step * len(item.iterates.zeta) + GAP
    if isinstance(item, MapRecord):
        return GAP
    return 0.0  # loop curves are drawn over the maps, at the same time


class Timeline:
    """Feeds each finished stage's items to the recorders, end to end on one clock."""

    def __init__(self, recorders: list[Recorder]):
        self.recorders = recorders
        self.clock = 0.0

    def summary(self, lines: list[str]) -> None:
        """What ran and its headline numbers so far, to every recorder (it takes no time on the timeline)."""
        for recorder in self.recorders:
            recorder.record(SummaryRecord(tuple(lines)), self.clock)

    def __call__(self, result: Any) -> None:
        items = []
        for item in records_of(result):
            items += (motion_events(item) if isinstance(item, MotionRecord) else []) + [item]
        for item in items:
            for recorder in self.recorders:
                recorder.record(item, self.clock)
            self.clock += duration(item)
