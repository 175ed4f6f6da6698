"""The loop under full dynamics: MuJoCo's plant against the kinematic engine and independent models.

MuJoCo integrates the floating-base dynamics of the MJCF built from the URDF; the checks here never
hold MuJoCo against itself: its mass matrix against Pinocchio's, its base turn per cycle against ζ by
the independent closed form (tests/arms.py) and the kinematic engine, its momentum (by Pinocchio,
from MuJoCo's states) against conservation.
"""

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
