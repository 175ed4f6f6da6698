"""The loop under full dynamics: MuJoCo's plant against the kinematic engine and independent models.

MuJoCo integrates the floating-base dynamics of the MJCF built from the URDF; the checks here never
hold MuJoCo against itself: its mass matrix against Pinocchio's, its base turn per cycle against ζ by
the independent closed form (tests/arms.py) and the kinematic engine, its momentum (by Pinocchio,
from MuJoCo's states) against conservation.
"""

import itertools
import json

import numpy as np
import pinocchio as pin
import pytest

from pipeline.cli import main
from pipeline.loops import EllipseLoop
from pipeline.model.mjcf import mjcf_xml
from pipeline.model.planar import PlanarArm
from pipeline.serialize import to_json
from pipeline.settings import SimulationSettings
from pipeline.stages.dynamics import Controller, MujocoArm, MujocoEngine
from pipeline.stages.search import search_loop
from pipeline.stages.simulation import simulate_cycles

from arms import OFFSET, PAPER, THREE, closed_form_zeta, plant_params, write_urdf
from specs import ROOT, SHORT, read_mcap, write_spec
from trees import random_tree, write_tree_urdf

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)


@pytest.mark.parametrize("params", [PAPER, OFFSET, THREE, "dual_arm", "tree"], ids=str)
def test_the_mjcf_has_pinocchios_mass_matrix(tmp_path, params):
    """MuJoCo's M(q) of the generated model equals Pinocchio's (CRBA) of the URDF on the planar dofs; for trees
    (whose Pinocchio velocity order is not the depth-first one), in the arm's own joint order."""
    import mujoco

    if params == "dual_arm":
        arm = PlanarArm(ROOT / "robots" / "dual_arm.urdf", ["right_tool", "left_tool"])
    elif params == "tree":
        tree = random_tree(np.random.default_rng(11), 5)
        arm = PlanarArm(write_tree_urdf(tree, tmp_path / "tree.urdf"), ["tool1", "tool2"])
    else:
        arm = PlanarArm(write_urdf(params, tmp_path / "arm.urdf"))
    plant = MujocoArm(arm)
    rng = np.random.default_rng(7)
    for _ in range(5):
        base, theta = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, arm.n)
        plant.reset(base, theta, np.zeros(arm.n))
        mass = np.zeros((plant.model.nv, plant.model.nv))
        mujoco.mj_fullM(plant.model, plant.data, mass)
        q = arm.configuration(theta, base)
        reference = pin.crba(arm.model, arm.data, q)
        reference = np.triu(reference) + np.triu(reference, 1).T
        # Pinocchio's planar root has its velocity in the base frame; MuJoCo's slides are world x, y
        c, s = np.cos(base[2]), np.sin(base[2])
        frame = np.eye(arm.model.nv)
        frame[:2, :2] = [[c, s], [-s, c]]  # world (ẋ, ẏ) → base-frame (v_x, v_y)
        order, columns = np.r_[0:3, plant.v], np.r_[0:3, arm.velocity_columns]
        np.testing.assert_allclose(
            mass[np.ix_(order, order)], (frame.T @ reference @ frame)[np.ix_(columns, columns)], rtol=1e-10, atol=1e-10
        )


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    arm = PlanarArm(write_urdf(PAPER, tmp_path_factory.mktemp("arm") / "paper.urdf"))
    return arm, search_loop(arm, ELLIPSE_I).loop


def mujoco_cycles(arm, loop, cycles, *, period=10.0, samples=50, controller=Controller(), damping=0.0, friction=0.0):
    """``cycles`` cycles of ``loop`` on ``arm`` in MuJoCo (RK4 at 1 ms) from the base at the origin."""
    engine = MujocoEngine(arm, controller, 1e-3, period, samples, damping, friction)
    return engine(loop, (0.0, 0.0, 0.0), cycles, "loop")


def test_ellipse_i_turns_the_base_by_zeta_under_full_dynamics(paper):
    """10 s cycles, RK4 at 1 ms, computed torque: Δθ0 per cycle is ζ_I (the closed form, and the kinematic
    engine) to 1e-7; the joints follow the loop to 2e-6 rad; the momentum stays zero."""
    arm, _ = paper
    run = mujoco_cycles(arm, ELLIPSE_I, 2)
    zeta = closed_form_zeta(PAPER, ELLIPSE_I, 256)
    np.testing.assert_allclose(run.theta0_change_per_cycle, zeta, atol=1e-7)
    kinematic = simulate_cycles(arm, ELLIPSE_I, settings=SimulationSettings(cycles=2, period=10.0))
    np.testing.assert_allclose(run.theta0_change_per_cycle, kinematic.theta0_change_per_cycle, atol=1e-7)
    assert run.max_joint_error < 2e-6 and len(run.peak_torque) == 2 and max(run.peak_torque) > 1
    assert run.trajectory.max_momentum < 1e-8  # by Pinocchio from MuJoCo's states: no external force acts


def test_the_holonomic_loop_comes_back_under_full_dynamics(paper):
    arm, loop = paper
    run = mujoco_cycles(arm, loop, 2)
    assert abs(closed_form_zeta(PAPER, loop, 256)) < 1e-12
    assert np.max(np.abs(run.theta0_change_per_cycle)) <= 1e-7
    assert np.max(run.ee_closure_per_cycle) <= 1e-6


def test_without_feed_forward_the_loop_drifts(paper):
    """The PD controller (no dynamics model) follows the loop far less well, and the base no longer comes back."""
    arm, loop = paper
    pd = mujoco_cycles(arm, loop, 1, controller=Controller("pd", 400.0, 40.0))
    assert pd.max_joint_error > 1e-4 and abs(pd.theta0_change_per_cycle[0]) > 1e-6


def test_a_mujoco_run_records_the_engine_the_errors_and_the_torques(tmp_path):
    spec = SHORT.replace(
        "cycles = 2\nsamples_per_cycle = 20\n[tracking]",
        'cycles = 1\nperiod = 10.0\nsamples_per_cycle = 20\nengine = "mujoco"\n[tracking]',
    )
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path, spec)), "--out", str(out), "--rerun", "off"]) == 0
    sim = json.loads((out / "results.json").read_text())["simulation"]
    assert sim["engine"] == "mujoco" and "MuJoCo RK4" in sim["initial"]["integrator"]
    assert sim["initial"]["theta0_change_per_cycle"][0] == pytest.approx(1.621e-3, abs=1e-6)
    assert 0 < sim["converged"]["max_joint_error"] < 1e-5 and len(sim["converged"]["peak_torque"]) == 2
    _, _, (messages, _) = read_mcap(out / "run.mcap")
    efforts = [m.joints[1].effort for m in messages["/simulation/initial/joint_states"]]
    assert max(abs(e) for e in efforts) == pytest.approx(sim["initial"]["peak_torque"][1], rel=0.2)


def test_a_mujoco_run_too_long_to_finish_is_refused(tmp_path, capsys, no_figure_worker):
    spec = SHORT.replace(
        "cycles = 2\nsamples_per_cycle = 20\n[tracking]",
        'cycles = 2000\nperiod = 100.0\nsamples_per_cycle = 20\nengine = "mujoco"\n[tracking]',
    )
    assert main(["run", str(write_spec(tmp_path, spec)), "--out", str(tmp_path / "run"), "--rerun", "off"]) == 2
    assert "MuJoCo steps per loop" in capsys.readouterr().err


def test_mjcf_command_writes_a_model_mujoco_loads(tmp_path):
    import mujoco

    out = tmp_path / "paper.xml"
    urdf = write_urdf(PAPER, tmp_path / "paper.urdf")
    assert main(["mjcf", str(urdf), "--out", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nv == 5 and abs(model.body_mass.sum() - sum(PAPER.masses)) < 1e-9
    np.testing.assert_allclose(model.body_inertia[1:, 2], PAPER.izz, rtol=1e-12)  # izz as the URDF gives it
    assert main(["mjcf", str(urdf), "--out", str(out)]) == 2  # never overwritten
    assert mjcf_xml(PlanarArm(write_urdf(PAPER, tmp_path / "b.urdf"))).count("<body") == 3


def test_a_mujoco_plant_with_friction_is_made_holonomic_by_the_correction(tmp_path):
    """The paper's arm with 5 % errors as a MuJoCo plant: open loop the model's loop turns its base by the
    plant's ζ (the closed form, on the plant's parameters); with friction, damping and torque limits the
    cycle-to-cycle correction from the measured attitude still makes it holonomic, to 1e-8 rad per cycle."""
    from pipeline.model.plant import perturb_urdf
    from pipeline.settings import Conditions, RobustnessSettings
    from pipeline.stages.robustness import robustness

    model_path = write_urdf(PAPER, tmp_path / "paper.urdf")
    model = PlanarArm(model_path)
    loop = search_loop(model, ELLIPSE_I).loop
    plant_path = perturb_urdf(model_path, tmp_path / "plant.urdf", mass=0.05, izz=0.05, com=0.05, seed=1)
    plant = PlanarArm(plant_path)
    exact = closed_form_zeta(plant_params(plant_path), loop, 256)

    open_loop = mujoco_cycles(plant, loop, 1, samples=40)
    assert abs(exact) > 1e-6 and open_loop.theta0_change_per_cycle[0] == pytest.approx(exact, abs=1e-7)

    rough = Controller(torque_limit=200.0)  # the ellipse asks up to 226 N·m of joint 1 at 2 s per cycle

    rough_plant = MujocoEngine(plant, rough, 1e-3, 2.0, 40, 0.5, 0.2)
    result = robustness(
        model,
        plant,
        loop,
        loop.start,
        settings=RobustnessSettings(cycles=1, correction_cycles=12),
        plant=rough_plant,
        conditions=Conditions(period=2.0),
        engine="mujoco",
    )
    assert max(result.open_loop.peak_torque) == 200.0  # the limit holds the torque ...
    assert abs(result.open_loop.theta0_drift_per_cycle - exact) > 1e-5  # ... and with friction changes the turn
    assert result.success and abs(result.theta0_drift_per_cycle) <= 1e-8  # ... and the correction still removes it
    assert to_json(result)["engine"] == "mujoco"


def _friction_plant(tmp_path, seed=1):
    """The paper's model, ellipse I's holonomic loop on it, and the model with 5 % errors as a MuJoCo plant with
    friction 0.2 N·m, damping 0.5 N·m·s/rad and torque limit 50 N·m (robust_mujoco.toml's), at 10 s cycles."""
    from pipeline.model.plant import perturb_urdf

    model_path = write_urdf(PAPER, tmp_path / "paper.urdf")
    model = PlanarArm(model_path)
    loop = search_loop(model, ELLIPSE_I).loop
    plant_path = perturb_urdf(model_path, tmp_path / f"plant{seed}.urdf", mass=0.05, izz=0.05, com=0.05, seed=seed)
    plant = PlanarArm(plant_path)
    return model, loop, plant, MujocoEngine(plant, Controller(torque_limit=50.0), 1e-3, 10.0, 40, 0.5, 0.2)


def test_a_plant_run_continuously_with_friction_keeps_its_momentum(tmp_path):
    """Cycles run one after another, nothing put back: the momentum (by Pinocchio, from MuJoCo's states) stays
    the zero it started at, to 2e-10 kg·m²/s over 6 cycles (RK4's own drift), and the turn per cycle repeats to
    1e-11 rad. An unconverged friction solve (MuJoCo's default tolerance 1e-8) leaves 1e-7 a cycle, which the
    base's turn then integrates; and each cycle's state is the last one's (θ, θ̇ where it ended: not the start
    at rest)."""
    from pipeline.stages.plants import Closing, operation

    _, loop, _, engine = _friction_plant(tmp_path)
    run = operation(engine, (0.0, 0.0, 0.0), "continuous", Closing(1.0, 4e4))
    cycles = [run(loop, f"cycle_{k}") for k in range(6)]
    for sim in cycles:
        assert sim.trajectory.max_momentum <= 2e-10
    turns = [float(sim.theta0_change_per_cycle[0]) for sim in cycles]
    assert max(turns[1:]) - min(turns[1:]) <= 1e-11
    assert 1e-7 < abs(turns[0]) < 1e-3  # the model's loop on the plant: not holonomic there
    for before, after in itertools.pairwise(cycles):  # each cycle starts from the state the last one left
        np.testing.assert_array_equal(after.trajectory.theta[0], before.trajectory.theta[-1])
        np.testing.assert_array_equal(after.trajectory.theta_rate[0], before.trajectory.theta_rate[-1])
        assert np.any(after.trajectory.theta_rate[0] != 0.0)  # not put back at rest


def test_the_controller_closes_the_joints_and_the_correction_holds_in_continuous_operation(tmp_path):
    """The plant is never reset: friction leaves each loop's joints short of the start (1e-4 rad); the cycle's
    closing hold brings them back within 1e-8 rad, and the correction makes the plant's loop holonomic, below
    1e-9 rad per cycle within 8 cycles, then 20 held cycles stay below 1e-9 rad each. Without the hold the
    joints stay off by what friction leaves; the reset mode puts them back instead."""
    from pipeline.settings import Conditions, RobustnessSettings
    from pipeline.stages.plants import Closing, operation
    from pipeline.stages.robustness import robustness

    model, loop, plant, engine = _friction_plant(tmp_path)
    settings = RobustnessSettings(cycles=1, correction_cycles=8, tolerance=1e-10, hold_cycles=20)
    result = robustness(
        model, plant, loop, loop.start, settings=settings, plant=engine, conditions=Conditions(period=10.0)
    )
    assert result.success, result.correction.summary
    assert result.holonomic_cycles <= 8 and abs(result.theta0_drift_per_cycle) <= 1e-9
    assert len(result.hold) == 20 and all(abs(c.theta0_change) <= 1e-9 for c in result.hold)
    assert len(result.closures) == len(result.cycles) and max(result.closures) <= 1e-8
    doc = to_json(result)["corrected"]
    assert doc["operation"] == "continuous" and doc["hold_cycles"] == 20 and doc["max_joint_closure"] <= 1e-8

    unclosed = operation(engine, (0.0, 0.0, 0.0), "continuous", Closing(0.0, 4e4))
    ends = [unclosed(loop, f"open_{k}").trajectory.theta[-1] for k in range(2)]
    assert np.max(np.abs(ends[-1] - loop.start)) > 1e-5  # friction's stick, left to the loop's own gains
    reset = operation(engine, (0.0, 0.0, 0.0), "reset")
    first, second = reset(loop, "a"), reset(loop, "b")
    np.testing.assert_array_equal(second.trajectory.theta[0], loop.start)  # put back, at rest
    assert np.all(second.trajectory.theta_rate[0] == 0.0) and np.any(first.trajectory.theta[-1] != loop.start)


@pytest.mark.parametrize(
    ("simulation", "plant"),
    [
        ({"timestep": 0.05, "kp": 1e6, "kd": 1e4, "samples_per_cycle": 10}, None),  # gains a 50 ms step cannot hold
        ({}, {"engine": "mujoco", "joint_damping": 1e4}),  # damping RK4 at 1 ms cannot integrate
    ],
)
def test_a_plant_that_diverges_fails_naming_the_instability(tmp_path, monkeypatch, simulation, plant):
    """Settings within their bounds that MuJoCo cannot integrate stably: the cycle ends with a StageError that
    names the divergence and MuJoCo's own warning, never with numbers; nothing is written to the working
    directory (MuJoCo's MUJOCO_LOG.TXT)."""
    from pipeline.errors import StageError
    from pipeline.settings import Conditions, PlantSettings

    monkeypatch.chdir(tmp_path)
    arm = PlanarArm(ROOT / "robots" / "paper_2link.urdf")
    settings = SimulationSettings(cycles=1, engine="mujoco", **simulation)
    engine = MujocoEngine.build(
        arm, simulation=settings, conditions=Conditions(), plant=PlantSettings(**plant) if plant else None
    )
    with pytest.raises(StageError, match=r"diverged in cycle 1: \|q\w+\| reached .* MuJoCo warned: "):
        engine(EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2), (0.0, 0.0, 0.0), 1, "diverging")
    assert not list(tmp_path.iterdir())


def test_the_mujoco_monte_carlo_holds_every_plant_in_continuous_operation(tmp_path):
    """experiments/robust_mujoco_montecarlo.toml's tasks for three plants (those whose attitude takes longest to
    come back): each loop holonomic on its plant within 8 cycles, 20 held cycles below 1e-9 rad each, and the
    joints back within 1e-8 rad every cycle, the plant never reset."""
    from pipeline.run.spec import load_spec
    from pipeline.sweep.batch import run_batch

    text = (ROOT / "experiments" / "robust_mujoco_montecarlo.toml").read_text()
    text = text.replace('"../robots/', f'"{ROOT / "robots"}/').replace("range = [1, 20, 20]", "range = [2, 3, 2]")
    path = tmp_path / "mc.toml"
    path.write_text(text)
    spec = load_spec(path)
    rows = run_batch(spec.replace({}).as_run(), str(spec.path), list(spec.sweep.tasks()), spec.sweep.stages).rows
    assert len(rows) == 2  # seeds 2 and 3
    for row in rows:
        assert row["status"] == "complete" and row["robustness.corrected.operation"] == "continuous"
        assert row["robustness.corrected.success"] and row["robustness.corrected.cycles"] <= 8
        assert row["robustness.corrected.hold_cycles"] == 20 and row["robustness.corrected.hold_drift"] <= 1e-9
        assert row["robustness.corrected.max_joint_closure"] <= 1e-8
        assert abs(row["robustness.open_loop.theta0_drift_per_cycle"]) > 1e-5  # each plant's own drift, removed
