"""Nonzero angular momentum L0: the base turns by θ̇0 = g·θ̇ + L0/I(θ), the search targets the net turn.

Checked against a model written without Pinocchio (tests/arms.py: the locked inertia as the closed
form's denominator, g by the closed form), integration by another rule (scipy's adaptive quad in time),
conservation (L = L0 by Pinocchio from the computed motion), and the limit L0 → 0."""

import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad

from pipeline.cli import main
from pipeline.loops import EllipseLoop
from pipeline.loops.ellipse_set import trace_zeta_curve
from pipeline.loops.timing import timing_law
from pipeline.loops.turn import NetTurn
from pipeline.model.planar import PlanarArm
from pipeline.motion.workspace_paths import LoopImage
from pipeline.serialize import to_json
from pipeline.settings import Conditions, SearchSettings, SimulationSettings, TrackingSettings
from pipeline.stages.search import search_loop
from pipeline.stages.selection import select_loop
from pipeline.stages.simulation import simulate_cycles
from pipeline.stages.tracking import track

from arms import OFFSET, PAPER, THREE, closed_form_locked_inertia, closed_form_zeta, write_urdf
from specs import ROOT, SHORT, write_spec

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)
ELLIPSE_II = EllipseLoop((1.75, -0.15), (0, 1), 0.49696, 0.20122, -0.04531)
L0 = 0.05  #: kg·m²/s


def dynamic_by_quad(params, loop, momentum, period):
    """L0 ∫₀ᵀ dt / I(θ(t)) with the closed-form inertia, by scipy's adaptive quadrature in t."""
    value, _ = quad(
        lambda t: 1.0 / closed_form_locked_inertia(params, loop.points(timing_law(t / period)[0])),
        0.0,
        period,
        epsabs=1e-14,
        epsrel=1e-13,
    )
    return momentum * value


@pytest.mark.parametrize("params", [PAPER, OFFSET, THREE], ids=lambda p: p.name)
def test_the_locked_inertia_is_the_closed_forms_and_pinocchios(tmp_path, params):
    arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf"))
    theta = np.random.default_rng(3).uniform(-2.5, 2.5, (6, arm.n))
    inertia = arm.locked_inertia(theta)
    for th, value in zip(theta, inertia):
        assert value == pytest.approx(closed_form_locked_inertia(params, th), rel=1e-12)
        centroidal = pin.computeCentroidalMap(arm.model, arm.data, arm.configuration(th, np.array([0.4, -1.0, 2.0])))
        assert value == pytest.approx(centroidal[5, 2], rel=1e-12)  # the angular row's base-yaw entry


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return PlanarArm(write_urdf(PAPER, tmp_path_factory.mktemp("arm") / "paper.urdf"))


@pytest.mark.parametrize("integrator", ["quadrature", "ode"])
def test_each_cycle_turns_by_zeta_plus_the_spin(paper, integrator):
    run = simulate_cycles(
        paper, ELLIPSE_II, SimulationSettings(cycles=3, integrator=integrator), conditions=Conditions(momentum=L0)
    )
    geometric = closed_form_zeta(PAPER, ELLIPSE_II, 256)
    dynamic = dynamic_by_quad(PAPER, ELLIPSE_II, L0, 1.0)
    assert dynamic > 5e-4  # the note's holonomic loop now drifts ...
    assert run.geometric_per_cycle == pytest.approx(geometric, abs=1e-13)
    assert run.dynamic_per_cycle == pytest.approx(dynamic, rel=1e-11)
    np.testing.assert_allclose(run.theta0_change_per_cycle, geometric + dynamic, rtol=0, atol=1e-11)
    traj = run.trajectory
    assert np.max(np.abs(traj.momentum[:, 5] - L0)) < 1e-6 and np.max(np.abs(traj.momentum[:, :5])) < 1e-6
    assert run.trajectory.max_momentum < 1e-6 and traj.max_com_drift < 1e-11  # ... and L stays L0, the CoM put


def test_the_dynamic_part_is_linear_in_the_momentum_and_vanishes_with_it(paper):
    runs = [
        simulate_cycles(paper, ELLIPSE_I, SimulationSettings(cycles=1), conditions=Conditions(momentum=m))
        for m in (L0, 2 * L0)
    ]
    assert runs[1].dynamic_per_cycle == pytest.approx(2 * runs[0].dynamic_per_cycle, rel=1e-12)
    still = simulate_cycles(paper, ELLIPSE_I, settings=SimulationSettings(cycles=1))
    tiny = simulate_cycles(paper, ELLIPSE_I, SimulationSettings(cycles=1), conditions=Conditions(momentum=1e-12))
    assert tiny.theta0_change_per_cycle[0] == pytest.approx(still.theta0_change_per_cycle[0], abs=1e-13)
    assert still.dynamic_per_cycle is None and "dynamic_per_cycle" not in to_json(still)


def test_the_search_finds_a_loop_whose_net_turn_cancels_the_spin(paper):
    turn = NetTurn(paper, L0, 1.0)
    s = SearchSettings()
    first = search_loop(paper, ELLIPSE_I, s, turn=turn)
    assert abs(first.zeta) <= 1e-10  # the method's root (here near det J_G = 0: the selection moves on)
    net = closed_form_zeta(PAPER, first.loop, 256) + dynamic_by_quad(PAPER, first.loop, L0, 1.0)
    assert abs(net) < 1e-9  # by the independent model and another quadrature
    curve = trace_zeta_curve(paper, ELLIPSE_I, s, [first.loop], turn=turn)
    chosen = select_loop(paper, ELLIPSE_I, first, curve, settings=s, turn=turn)
    assert chosen.outcome == "safe"
    net = closed_form_zeta(PAPER, chosen.loop, 256) + dynamic_by_quad(PAPER, chosen.loop, L0, 1.0)
    assert abs(net) < 1e-9 and abs(closed_form_zeta(PAPER, chosen.loop, 256)) > 4e-4  # not holonomic: it cancels
    run = simulate_cycles(paper, chosen.loop, SimulationSettings(cycles=5), conditions=Conditions(momentum=L0))
    assert np.max(np.abs(run.theta0_change_per_cycle)) < 1e-9
    # tracking its end-effector image with the spin: the arm retraces the loop
    image = LoopImage(paper, chosen.loop, conditions=Conditions(momentum=L0))
    tracked = track(paper, image, chosen.loop.start, TrackingSettings(cycles=2), conditions=Conditions(momentum=L0))
    assert tracked.success and tracked.max_tracking_error < 1e-9 and np.max(np.abs(tracked.joint_drift)) < 1e-8
    assert tracked.trajectory.max_momentum < 1e-5


def test_the_net_turns_gradient_is_its_derivative(paper):
    family = ELLIPSE_I.make_family()
    turn = NetTurn(paper, L0, 2.0)
    p = ELLIPSE_I.params
    h = 1e-6
    fd = [(turn.dynamic(family.loop(p + h * e)) - turn.dynamic(family.loop(p - h * e))) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(turn.gradient(family, p), fd, rtol=1e-6, atol=1e-12)


def test_a_spec_without_momentum_and_with_zero_momentum_give_the_same_file(tmp_path):
    outs = []
    for k, text in enumerate((SHORT, SHORT.replace("theta = [1.75, -0.15]", "theta = [1.75, -0.15]\nmomentum = 0.0"))):
        out = tmp_path / f"run{k}"
        assert main(["run", str(write_spec(tmp_path, text, f"s{k}.toml")), "--out", str(out), "--rerun", "off"]) == 0
        outs.append((out / "results.json").read_text())
    assert outs[0] == outs[1]


def test_the_spinning_base_spec_cancels_the_spin(tmp_path):
    text = (ROOT / "experiments" / "spinning_base.toml").read_text()
    text = text.replace('urdf = "../robots/paper_2link.urdf"', f'urdf = "{ROOT / "robots" / "paper_2link.urdf"}"')
    text = text.replace("cycles = 20", "cycles = 3").replace("cycles = 10", "cycles = 2")
    spec = tmp_path / "spinning.toml"
    spec.write_text(text + "\n[maps]\ngrid = 24\n")
    out = tmp_path / "run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) == 0
    res = json.loads((out / "results.json").read_text())
    sim, ref = res["simulation"], res["loop_search"]["reference"]
    assert abs(ref["zeta"]) < 1e-9 and ref["net_turn"] > 5e-4  # the note's ellipse II drifts with the spin
    assert abs(sim["converged"]["theta0_drift_per_cycle"]) < 1e-10  # the selected loop cancels it
    assert sim["converged"]["geometric_per_cycle"] == pytest.approx(-sim["converged"]["dynamic_per_cycle"], abs=1e-10)
    assert res["tracking"]["success"] and res["tracking"]["max_tracking_error"] < 1e-9


def test_robot_json_reports_the_locked_inertia(capsys):
    assert main(["robot", str(ROOT / "robots" / "paper_2link.urdf"), "--theta", "1.75", "-0.15", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["locked_inertia"] == pytest.approx(closed_form_locked_inertia(PAPER, (1.75, -0.15)), rel=1e-9)
    f = np.array(doc["F"])
    assert np.allclose(f, -f.T) and set(doc["J_G"]) == {"end_effector"} and doc["joints"] == ["joint1", "joint2"]


def test_a_spinning_base_reports_zeta_and_the_net_turn_apart(tmp_path):
    """Under angular momentum the selected loop's ``zeta`` is ζ alone, equal to the surface integral of F
    over it (Stokes), and ``net_turn`` is what the search drove to zero: the base's turn per cycle."""
    from pipeline.run.experiment import build, run_stages
    from pipeline.run.spec import load_spec

    res = build(load_spec(ROOT / "experiments" / "spinning_base.toml"))
    run_stages(res, progress=lambda _: None, only=("maps", "search"))
    doc = json.loads(json.dumps(res.results("complete", None)))["loop_search"]
    chosen = doc["converged"]
    assert chosen["zeta"] == pytest.approx(doc["zeta_surface"], abs=1e-15) and abs(chosen["zeta"]) > 1e-4
    assert abs(chosen["net_turn"]) <= 1e-10
