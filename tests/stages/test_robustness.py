"""Repeatable motion without exact parameters: plant, open-loop drift against the closed form, correction."""

import numpy as np
import pytest

from pipeline.loops import EllipseLoop
from pipeline.model.planar import PlanarArm
from pipeline.model.plant import perturb_urdf
from pipeline.settings import Conditions, RobustnessSettings, SimulationSettings
from pipeline.stages.plants import KinematicEngine, operation
from pipeline.stages.robustness import correct_cycles, robustness
from pipeline.stages.search import search_loop

from arms import PAPER, closed_form_zeta, plant_params, write_urdf

ELLIPSE_I = EllipseLoop((1.75, -0.15), (0, 1), 0.4, 0.25, 0.2)


def kinematic(plant):
    """The plant whose joints follow the loop exactly, 1 s cycles of 40 samples."""
    return KinematicEngine(plant, SimulationSettings(samples_per_cycle=40), Conditions())


@pytest.fixture(scope="module")
def model_and_loop(tmp_path_factory):
    folder = tmp_path_factory.mktemp("model")
    model = PlanarArm(write_urdf(PAPER, folder / "paper.urdf"))
    return folder, model, search_loop(model, ELLIPSE_I).loop


def test_perturbation_is_seeded_and_relative(model_and_loop, tmp_path):
    folder, _, _ = model_and_loop
    a = plant_params(perturb_urdf(folder / "paper.urdf", tmp_path / "a.urdf", mass=0.05, izz=0.05, com=0.05, seed=3))
    b = plant_params(perturb_urdf(folder / "paper.urdf", tmp_path / "b.urdf", mass=0.05, izz=0.05, com=0.05, seed=3))
    c = plant_params(perturb_urdf(folder / "paper.urdf", tmp_path / "c.urdf", mass=0.05, izz=0.05, com=0.05, seed=4))
    assert a.masses == b.masses and a.masses != c.masses
    ratios = np.array(a.masses) / np.array(PAPER.masses)
    assert np.all(np.abs(ratios - 1) < 0.25) and np.any(np.abs(ratios - 1) > 1e-4)
    same = plant_params(perturb_urdf(folder / "paper.urdf", tmp_path / "d.urdf", mass=0.0, izz=0.0, com=0.0, seed=3))
    np.testing.assert_allclose(same.masses, PAPER.masses, rtol=1e-15)


@pytest.mark.parametrize("seed", [1, 2, 5])
def test_open_loop_drift_is_zeta_on_the_plant_and_the_correction_converges(model_and_loop, tmp_path, seed):
    folder, model, loop = model_and_loop
    path = perturb_urdf(folder / "paper.urdf", tmp_path / "plant.urdf", mass=0.05, izz=0.05, com=0.05, seed=seed)
    plant, params = PlanarArm(path), plant_params(path)
    result = robustness(model, plant, loop, loop.start, settings=RobustnessSettings(cycles=3), plant=kinematic(plant))
    zeta_plant = closed_form_zeta(params, loop)  # the independent closed form, on the plant's parameters
    assert abs(zeta_plant) > 1e-7  # the model's holonomic loop does drift on the plant ...
    np.testing.assert_allclose(result.open_loop.theta0_change_per_cycle, zeta_plant, rtol=1e-8, atol=1e-13)
    assert result.success and result.holonomic_cycles <= 10  # ... and the correction removes it
    corrected = [loop for c, loop in zip(result.cycles, result.loops) if c.phase == "holonomic"][-1]
    assert abs(closed_form_zeta(params, corrected)) <= 1e-10  # holonomic for the plant, by the closed form
    assert abs(result.final_attitude_error) <= 1e-10
    assert corrected.area == pytest.approx(loop.area, rel=1e-12)  # the correction keeps the area


def test_the_correction_only_uses_the_measured_attitude(model_and_loop, tmp_path, monkeypatch):
    """The plant's ζ gradient is never asked for: the slope comes from the model, then from measurements."""
    folder, model, loop = model_and_loop
    plant = PlanarArm(perturb_urdf(folder / "paper.urdf", tmp_path / "p.urdf", mass=0.05, izz=0.05, com=0.05, seed=1))
    from pipeline.stages import robustness as module

    real = module.zeta_gradient
    calls = []

    def watched(arm, *args, **kw):
        calls.append(arm)
        return real(arm, *args, **kw)

    monkeypatch.setattr(module, "zeta_gradient", watched)
    base0 = (0.0, 0.0, 0.0)
    run = operation(kinematic(plant), base0)
    correction, _, _, _ = correct_cycles(model, loop, RobustnessSettings(), run=run)
    assert correction.repeat_cycle is not None and all(arm is model for arm in calls)


def test_open_loop_drift_grows_about_in_proportion_to_small_errors_only(model_and_loop, tmp_path):
    """ζ of the model's loop on ten plants (seeds 0–9) at 1, 2 and 10 % errors, by the independent closed form:
    from 1 % to 2 % each draw's drift grows 1.6–2.3×; at 10 % the drift is no longer proportional (a sign changes)."""
    folder, _, loop = model_and_loop
    ratios, signs = [], []
    for seed in range(10):
        zeta = {
            e: closed_form_zeta(
                plant_params(
                    perturb_urdf(folder / "paper.urdf", tmp_path / f"{seed}_{e}.urdf", mass=e, izz=e, com=e, seed=seed)
                ),
                loop,
            )
            for e in (0.01, 0.02, 0.1)
        }
        ratios.append(zeta[0.02] / zeta[0.01])
        signs.append(np.sign(zeta[0.1]) == np.sign(zeta[0.01]))
    assert min(ratios) > 1.6 and max(ratios) < 2.3
    assert not all(signs)
