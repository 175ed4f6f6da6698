"""The extension points, used from outside the package: a loop family, a recorder, a tracking law and an engine
(``tests/toys.py``), each registered (or handed to ``run_spec``) and run through ``run_spec`` with no change to
``pipeline/``. Each extension's numbers are checked against the arm's independent closed form (``tests/arms.py``)."""

import json
import math

import numpy as np
import pytest
from toys import Collector, Damped, Stepper, TiltedFamily, TiltedLoop

from pipeline.errors import SpecError
from pipeline.loops import FAMILIES
from pipeline.records.base import MotionRecord, ResultsRecord, SearchRecord, SummaryRecord
from pipeline.registry import ENGINES, LAWS
from pipeline.run.runner import run_spec
from pipeline.run.spec import describe_keys, load_spec

from arms import PAPER, closed_form_zeta
from specs import ROOT

A, B = math.sqrt(0.2), math.sqrt(0.05)  # b/a = 1/2 at ellipse I's area (ab = 0.1): a safe holonomic tilt exists

SPEC = f"""
[experiment]
name = "toys"
[robot]
urdf = "{ROOT / "robots" / "paper_2link.urdf"}"
[start]
theta = [1.75, -0.15]
[loop]
family = "tilted"
a = {A!r}
b = {B!r}
phi = 0.2
[search]
compare = false
[maps]
grid = 24
[simulation]
cycles = 3
samples_per_cycle = 40
engine = "stepper"
[tracking]
cycles = 2
samples_per_cycle = 40
law = "damped"
damping = 0.01
"""


@pytest.fixture
def registered(monkeypatch):
    """The toys in the registries for one test (the figure workers import them by module: tests/ on their path)."""
    FAMILIES.register("tilted", TiltedFamily)
    LAWS.register("damped", Damped)
    ENGINES.register("stepper", Stepper)
    monkeypatch.setenv("PYTHONPATH", str(ROOT / "tests"))
    yield
    FAMILIES.unregister("tilted")
    LAWS.unregister("damped")
    ENGINES.unregister("stepper")


def test_a_family_a_recorder_a_law_and_an_engine_of_ones_own_run_through_run_spec(registered, tmp_path):
    path = tmp_path / "toys.toml"
    path.write_text(SPEC)
    spec = load_spec(path)
    collected: list[Collector] = []

    def collector(context):
        collected.append(Collector(context))
        return collected[-1]

    outcome = run_spec(spec, tmp_path / "run", rerun="off", progress=lambda _: None, recorders=("mcap", collector))
    assert outcome.status == "complete", outcome.error
    doc = json.loads((tmp_path / "run" / "results.json").read_text())

    # the family: the search moved its one parameter to a holonomic tilt (the closed form says ζ = 0 there)
    search = doc["loop_search"]
    assert search["family"] == "tilted" and search["first"]["success"]
    phi = search["converged"]["phi"]
    loop = TiltedLoop((1.75, -0.15), (0, 1), A, B, phi)
    assert abs(closed_form_zeta(PAPER, loop, 256)) <= 1e-10
    assert abs(closed_form_zeta(PAPER, TiltedLoop((1.75, -0.15), (0, 1), A, B, 0.2), 256)) > 1e-4  # the start is not
    # no traced set for this family: the first root is selected, and the selection says so
    assert search["select"] == "first" and "no traced set" in search["message"]

    # the engine: its cycles turn the base by the closed form's ζ per cycle (the initial loop's, and ~0 after)
    sim = doc["simulation"]
    assert sim["engine"] == "stepper" and sim["initial"]["integrator"].startswith("stepper")
    initial = TiltedLoop((1.75, -0.15), (0, 1), A, B, 0.2)
    np.testing.assert_allclose(
        sim["initial"]["theta0_change_per_cycle"], closed_form_zeta(PAPER, initial, 256), atol=1e-10
    )
    assert max(abs(x) for x in sim["converged"]["theta0_change_per_cycle"]) <= 1e-9
    assert sim["initial"]["max_momentum"] <= 1e-5  # momentum from the rates of its motion, by Pinocchio

    # the law: it tracked C_W (its own key read), and less exactly than the pseudoinverse beside it
    trk = doc["tracking"]
    assert trk["law"] == "damped" and trk["success"] and trk["pseudoinverse"]["law"] == "pseudoinverse"
    assert trk["pseudoinverse"]["max_tracking_error"] <= 1e-9
    assert 1e-4 < trk["max_tracking_error"] <= 1e-2  # an error of order λ²: 2e-3 at λ = 0.01 (3e-5 at the default)

    # the recorder: it saw every stage's items, the overview and the final results, then was closed
    (recorder,) = collected
    kinds = {type(item) for _, item in recorder.items}
    assert recorder.closed and {MotionRecord, SearchRecord, SummaryRecord, ResultsRecord} <= kinds
    motions = [item.name for _, item in recorder.items if isinstance(item, MotionRecord)]
    assert {"simulation/initial", "simulation/converged", "tracking/C_W"} <= set(motions)
    final = [item for _, item in recorder.items if isinstance(item, ResultsRecord)]
    assert json.loads(final[-1].document)["status"] == "complete"
    assert recorder.context.run_id == json.loads((tmp_path / "run" / "manifest.json").read_text())["run_id"]


def test_a_registered_law_and_family_name_their_keys(registered):
    keys = describe_keys()
    assert 'law = "damped"' in keys and "tracking.damping = 0.001" in keys
    assert 'family = "tilted"' in keys and "loop.phi = (required)" in keys


def test_an_unknown_engine_or_law_is_refused_by_name(tmp_path):
    path = tmp_path / "toys.toml"
    path.write_text(SPEC.replace('family = "tilted"', 'family = "ellipse"'))
    with pytest.raises(SpecError, match=r"simulation\.engine must be one of kinematic, mujoco"):
        load_spec(path)
