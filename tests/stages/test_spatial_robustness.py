"""A spatial arm without exact parameters: perturbed tensors that stay physical, the correction's Jacobian
against finite differences, and the correction on SO(3) on 20 plants with 5 % errors.

The plants' rotations per cycle come from their own URDFs (their own connection, integrated by the kinematic
engine); the checks never hold a plant against the model it was corrected with."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.model.plant import perturb_tensor, perturb_urdf
from pipeline.model.spatial import SpatialArm
from pipeline.settings import Conditions, RobustnessSettings, SearchSettings, SimulationSettings
from pipeline.stages.plants import KinematicEngine, operation
from pipeline.stages.rotation_search import search_rotation
from pipeline.stages.spatial_robustness import CorrectionChart, correct_rotation_cycles
from pipeline.stages.spatial_simulation import base_pose

from spatial_trees import ode_net_rotation
from specs import ROOT

URDF = ROOT / "robots" / "bus_arm.urdf"
START = (0.6, 1.59, 1.24, -1.32)
LOOP = np.array([-0.16, 0.3, -0.4, 0.26, 0.24, -0.03])
SEARCH = SearchSettings(tolerance=1e-12)


def test_a_perturbed_tensor_is_a_rigid_bodys_and_moves_by_about_sigma():
    """Positive definite, the triangle inequality kept (even for a thin rod and at σ = 0.5), every entry moved by
    about σ of the tensor's scale, and σ = 0 the tensor itself."""
    rng = np.random.default_rng(0)
    rod = np.diag([1.0, 1.0, 1e-4])
    for tensor in [rod] + [
        (q := np.linalg.qr(rng.normal(size=(3, 3)))[0]) @ np.diag([1, 2, 2.5]) @ q.T for _ in range(20)
    ]:
        for sigma in (0.05, 0.5):
            moved = perturb_tensor(tensor, sigma, rng)
            moments = np.linalg.eigvalsh(moved)
            assert moments[0] > 0 and 2 * moments[-1] <= moments.sum() * (1 + 1e-12)
            np.testing.assert_allclose(moved, moved.T)
        change = np.abs(perturb_tensor(tensor, 0.05, rng) - tensor).max() / np.abs(tensor).max()
        assert 1e-3 < change < 0.5
        np.testing.assert_allclose(perturb_tensor(tensor, 0.0, rng), tensor, atol=1e-15)


@pytest.fixture(scope="module")
def model_loop():
    arm = SpatialArm(URDF, "tool")
    initial = JointFourierFamily(START, (0, 1, 2), 1).loop(LOOP)
    result, _, _ = search_rotation(arm, initial, SEARCH, target=(0, 0, 0), joint_names=arm.joint_names)
    assert result.success
    return arm, result.loop


def test_the_corrections_model_jacobian_is_its_finite_differences(model_loop):
    """∂ρ/∂y of the correction's chart (the model's exact Jacobian it starts from) against central differences of
    the model's net rotation of the moved loops (extrapolated), computed by the independent ODE integrator of
    tests/spatial_trees."""
    arm, loop = model_loop
    chart = CorrectionChart(arm, loop, SEARCH)
    rho, jacobian = chart.model(np.zeros(3))
    assert np.linalg.norm(rho) < 1e-11
    h = 1e-4

    def central(e, step):
        ahead = ode_net_rotation(arm.connection, chart.loop(step * e))
        behind = ode_net_rotation(arm.connection, chart.loop(-step * e))
        return chart.basis.T @ (ahead - behind) / (2 * step)

    # Richardson's extrapolation of central differences at h and h/2: the h² term cancels
    columns = [(4 * central(e, h / 2) - central(e, h)) / 3 for e in np.eye(3)]
    np.testing.assert_allclose(jacobian, np.array(columns).T, atol=1e-8)


def _plant(tmp_path, seed, error=0.05):
    urdf = perturb_urdf(URDF, tmp_path / f"plant{seed}.urdf", mass=error, izz=0.0, com=error, seed=seed, inertia=error)
    return SpatialArm(urdf, "tool")


def test_the_correction_brings_the_base_back_within_six_cycles_on_20_plants(model_loop, tmp_path):
    """5 % errors in every mass, CoM coordinate and tensor: the model's loop turns each plant's base by 5e-4 rad or
    more a cycle (its own net rotation, by the independent ODE integrator); from the open loop's measured rotation
    and each corrected cycle's alone the correction reaches ‖r‖ ≤ 1e-9 rad within 6 cycles on each, the loop it
    found turning the plant's base by less than 1e-9 rad by the ODE integrator too."""
    arm, loop = model_loop
    settings = RobustnessSettings(correction_cycles=6, tolerance=1e-9, hold_cycles=0)
    base0 = base_pose((0, 0, 0))
    for seed in range(1, 21):
        plant_arm = _plant(tmp_path, seed)
        open_loop = ode_net_rotation(plant_arm.connection, loop)
        assert np.linalg.norm(open_loop) > 5e-4
        run = operation(KinematicEngine(plant_arm, SimulationSettings(samples_per_cycle=40), Conditions()), base0)
        opened = run(loop, "open_loop", 2)
        correction, loops, _, _ = correct_rotation_cycles(
            CorrectionChart(arm, loop, SEARCH), settings, run=run, base0=base0, opened=opened
        )
        assert correction.prior is not None
        np.testing.assert_allclose(correction.prior.rotation, open_loop, atol=1e-9)  # the measurement is the plant's
        assert correction.repeat_cycle is not None and correction.repeat_cycle <= 6, seed
        repeat = correction.cycles[correction.repeat_cycle - 1]
        assert np.linalg.norm(ode_net_rotation(plant_arm.connection, loops[repeat.index - 1])) < 1e-9, seed


def test_the_attitude_comes_back_and_the_hold_stays_within_the_tolerance(model_loop, tmp_path):
    """After the motion repeats the correction undoes the rotation gathered meanwhile (‖log R0ᵀR‖ ≤ tolerance), then
    holds its loop: every held cycle turns the base by less than the tolerance, and the attitude error after the
    last is what the motion end to end says."""
    arm, loop = model_loop
    plant_arm = _plant(tmp_path, 7)
    settings = RobustnessSettings(correction_cycles=30, tolerance=1e-10, hold_cycles=5)
    engine = KinematicEngine(plant_arm, SimulationSettings(samples_per_cycle=40), Conditions())
    base0 = base_pose((0, 0, 0))
    correction, loops, _, motion = correct_rotation_cycles(
        CorrectionChart(arm, loop, SEARCH), settings, run=operation(engine, base0), base0=base0
    )
    assert correction.done
    hold = [c for c in correction.cycles if c.phase == "hold"]
    assert len(hold) == 5 and all(np.linalg.norm(c.rotation) <= 1e-10 for c in hold)
    assert len(loops) == len(correction.cycles) and motion is not None
    end = Rotation.from_quat(motion.base_attitude[-1]).as_rotvec()
    np.testing.assert_allclose(end, correction.cycles[-1].attitude_error, atol=1e-14)
    assert np.linalg.norm(end) < 1e-9


def test_a_correction_on_a_wrong_jacobian_does_not_converge(model_loop, tmp_path):
    """Broken once: with the model's Jacobian's sign flipped the steps run the wrong way, and no cycle of the 6
    allowed brings the base back (the checks above see the Jacobian)."""
    arm, loop = model_loop
    chart = CorrectionChart(arm, loop, SEARCH)
    model = chart.model
    chart.model = lambda y: (model(y)[0], -model(y)[1])  # type: ignore[method-assign]
    engine = KinematicEngine(_plant(tmp_path, 3), SimulationSettings(samples_per_cycle=40), Conditions())
    settings = RobustnessSettings(correction_cycles=6, tolerance=1e-9, hold_cycles=0)
    base0 = base_pose((0, 0, 0))
    correction, _, _, _ = correct_rotation_cycles(chart, settings, run=operation(engine, base0), base0=base0)
    assert correction.repeat_cycle is None
