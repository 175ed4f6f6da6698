"""The spatial loop search: the paper's arm in the 3-D model ends on the planar path's loop; a found loop's
net rotation, integrated again without the pipeline, is the target; each outcome where it is due."""

import json

import numpy as np
import pytest

from pipeline.errors import SpecError
from pipeline.run.experiment import build, run_stages
from pipeline.run.spec import load_spec, parse_spec

from spatial_trees import TreeModel, ode_net_rotation
from specs import ROOT

EXPERIMENTS = ROOT / "experiments"


def _searched(spec):
    res = build(spec)
    run_stages(res, progress=lambda _: None, only=["search"])
    return res


def independent_net_rotation(urdf, loop) -> np.ndarray:
    """R_net's rotation vector [rad] of a loop by the textbook sums (tests/spatial_trees.py) and scipy's
    DOP853 on the attitude's quaternion: nothing of the pipeline but the loop's own points."""
    return ode_net_rotation(TreeModel(urdf).connection, loop, tol=1e-12)


def test_the_papers_arm_in_the_3d_model_ends_on_the_planar_paths_loop():
    """Ellipse I on the paper's arm with robot.model = "spatial": R_net = (0, 0, ζ), one equation, two free
    parameters at its area, so the loops with the identity form a curve, traced and selected on as the planar
    search does. The selected loop is the planar run's (tests/data/results/paper.json) to 1e-3: both stop where
    the clearance reaches the 0.05 rad margin, the planar run's clearance being the distance to det J_G = 0 and
    the spatial model's still the first-order |w|/‖∇w‖ (0.5 % more there), which the planar first-order
    estimate of the spatial loop equals to 1e-5."""
    spec = load_spec(EXPERIMENTS / "paper.toml")
    res = _searched(spec.replace({"robot.model": "spatial"}))
    stage = res.search
    first = stage.result
    assert first.equations == 1 and first.parameters == 2 and stage.curve is not None
    assert np.all(np.abs(first.initial_rotation[:2]) <= 1e-12) and round(first.initial_rotation[2], 7) == 1.621e-3
    planar = json.loads((ROOT / "tests" / "data" / "results" / "paper.json").read_text())["loop_search"]["converged"]
    selected = stage.selection.loop.describe()
    assert stage.selection.outcome == "safe" and stage.selection.mode == "nearest"
    for key in ("a", "b", "phi"):
        assert abs(selected[key] - planar[key]) <= 1e-3, (key, selected[key], planar[key])
    assert abs(stage.selection.clearance - planar["clearance"]) <= 1e-5  # both at the margin
    from pipeline.model.clearance import margin_and_gradient
    from pipeline.model.planar import PlanarArm

    arm = PlanarArm(ROOT / "robots" / "paper_2link.urdf")
    margin, gradient = margin_and_gradient(arm, stage.selection.loop.points(np.arange(256) / 256), (0, 1))
    first_order = np.min(np.abs(margin) / np.linalg.norm(gradient, axis=1))
    assert abs(stage.selection.clearance - first_order) <= 1e-5


def test_the_found_loop_brings_the_bus_back_by_an_independent_integration():
    spec = load_spec(EXPERIMENTS / "spatial.toml")
    res = _searched(spec)
    sel = res.search.selection
    assert sel.outcome == "safe" and res.search.result.equations == 3
    assert np.linalg.norm(sel.rotation) <= spec.search.tolerance
    assert np.linalg.norm(independent_net_rotation(spec.urdf, sel.loop)) <= 1e-9
    initial = independent_net_rotation(spec.urdf, res.initial_loop)
    assert np.max(np.abs(initial - res.search.result.initial_rotation)) <= 1e-9 and np.linalg.norm(initial) > 0.1


@pytest.mark.slow
def test_the_reorienting_loop_turns_the_bus_by_its_target():
    spec = load_spec(EXPERIMENTS / "spatial_reorient.toml")
    res = _searched(spec)
    sel = res.search.selection
    assert sel.outcome == "safe"
    got = independent_net_rotation(spec.urdf, sel.loop)
    assert np.linalg.norm(got - np.array(spec.search.target_rotation)) <= 1e-9


def test_no_loop_of_the_twin_rotors_area_brings_it_back():
    """F = c² e_z never changes sign: at a fixed area every loop turns the body (no root), and the run says
    so rather than giving the last iterate."""
    spec = load_spec(EXPERIMENTS / "twin_rotor.toml").replace({"search.target_rotation": [0.0, 0.0, 0.0]})
    res = build(spec)
    with pytest.raises(Exception, match="no root"):
        run_stages(res, progress=lambda _: None, only=["search"])
    assert res.search.selection.outcome == "no_root" and res.search.selected is None
    assert res.results("failed", "x")["loop_search"]["converged"]["cos"] is None


def test_a_loop_near_the_singular_set_is_below_the_margin():
    spec = load_spec(EXPERIMENTS / "spatial.toml").replace(
        {
            "start.theta": [0.4, 0.6, -1.2, 0.3],
            "loop.cos": [[0.3], [0.0], [0.1]],
            "loop.sin": [[0.0], [0.25], [0.2]],
        }
    )
    res = _searched(spec)
    sel = res.search.selection
    assert sel.outcome == "below_margin" and 0 < sel.clearance < spec.search.min_clearance


def test_an_ellipse_has_too_few_parameters_for_a_spatial_arm():
    """The ellipse keeps its area on two coordinates: fewer than the three equations of a spatial arm's net
    rotation, refused when the arm is loaded, before any stage."""
    spec = load_spec(EXPERIMENTS / "spatial.toml")
    data = {k: dict(v) for k, v in spec.data.items()}
    data["loop"] = {"family": "ellipse", "plane": ["shoulder_pitch", "elbow_pitch"], "a": 0.3, "b": 0.2, "phi": 0.1}
    with pytest.raises(SpecError, match="2 free parameters at its size, fewer than the 3 equations"):
        build(parse_spec(data, spec.path))
