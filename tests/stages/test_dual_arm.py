"""The dual-arm base: a loop of one shoulder of each arm, tracking with a free or a held tool.

The checks use the independent tree model (``tests/trees.py``) written from the URDF's numbers.
"""

import json

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.errors import SpecError
from pipeline.model.planar import PlanarArm
from pipeline.motion.workspace_paths import Circle
from pipeline.run.spec import check_urdfs, load_spec
from pipeline.serialize import to_json
from pipeline.settings import TrackingSettings
from pipeline.stages.tracking import track

from specs import ROOT
from trees import PlanarTreeArm, TreeBody, tree_model

DUAL = ROOT / "robots" / "dual_arm.urdf"
SPEC = ROOT / "experiments" / "dual_arm.toml"
START = np.array([0.0, 1.0, 0.3, -1.0])

#: robots/dual_arm.urdf as the independent model reads it
DUAL_TREE = PlanarTreeArm(
    150.0,
    36.0,
    (0.0, 0.0),
    [
        TreeBody(0, (0.6, -0.25, -0.3), 12.0, 1.0, (0.5, 0.0)),
        TreeBody(1, (1.0, 0.0, 0.0), 8.0, 0.426667, (0.4, 0.0)),
        TreeBody(0, (0.6, 0.25, 0.3), 12.0, 1.0, (0.5, 0.0)),
        TreeBody(3, (1.0, 0.0, 0.0), 8.0, 0.426667, (0.4, 0.0)),
    ],
    [(2, (0.8, 0.0)), (4, (0.8, 0.0))],
)


@pytest.fixture(scope="module")
def dual():
    return PlanarArm(DUAL, ["right_tool", "left_tool"])


def test_the_urdf_is_the_tree_the_model_reads(dual):
    g_ref, j_ref = tree_model(DUAL_TREE, START)
    assert np.allclose(dual.connection(START), g_ref, rtol=0, atol=1e-12)
    assert np.allclose(dual.generalized_jacobian(START), j_ref, rtol=0, atol=1e-12)


def _circle(dual):
    first = dual.kinematics(START, np.zeros(3)).end_effectors[0]
    return Circle(first, first + np.array([0.0, -0.08]), 1.0)


def test_a_held_tool_stays_where_it_is(dual):
    settings = TrackingSettings(cycles=1, samples_per_cycle=40, end_effector="right_tool", hold=("left_tool",))
    held = track(dual, _circle(dual), START, settings, name="circle")
    assert held.success, held.message
    tools = held.trajectory.end_effectors
    assert np.max(np.linalg.norm(tools[:, 1] - tools[0, 1], axis=1)) < 1e-9  # the left tool does not move
    assert held.max_tracking_error < 1e-9  # and the right one follows the circle
    assert to_json(held)["held"] == ["left_tool"]
    assert to_json(held)["singularity_margin"]["quantity"] == "det J_G"  # 4 rows, 4 joints
    free = track(dual, _circle(dual), START, TrackingSettings(cycles=1, samples_per_cycle=40), name="circle")
    moved = np.max(np.linalg.norm(free.trajectory.end_effectors[:, 1] - tools[0, 1], axis=1))
    assert moved > 1e-3  # free, the pseudoinverse moves the left tool too
    assert to_json(free)["singularity_margin"]["quantity"] == "σ_min(J_G)"


def test_joint_names_in_the_loop_plane(tmp_path):
    spec = load_spec(SPEC)
    assert spec.plane == (0, 2)  # right_shoulder, left_shoulder
    bad = tmp_path / "bad.toml"
    bad.write_text(
        SPEC.read_text().replace('"left_shoulder"]', '"left_wrist"]').replace("../robots/dual_arm.urdf", str(DUAL))
    )
    with pytest.raises(SpecError, match=r"loop.plane names joint 'left_wrist'.*right_shoulder, right_elbow"):
        check_urdfs(load_spec(bad))


@pytest.mark.parametrize(
    "edit, needle",
    [
        (('end_effector = "right_tool"', 'end_effector = "gripper"'), "tracking names end effector 'gripper'"),
        (('law = "repetitive"', 'hold = ["right_tool"]'), "holds the end effector that tracks the path"),
        (('["right_tool", "left_tool"]', '["right_tool", "right_tool"]'), "names a frame twice"),
        (('law = "repetitive"', 'hold = ["left_tool", "left_tool"]'), "tracking.hold names an end effector twice"),
    ],
)
def test_end_effector_keys_are_checked(capsys, tmp_path, edit, needle):
    old, new = edit
    text = SPEC.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new).replace("../robots/dual_arm.urdf", str(DUAL)))
    assert main(["run", str(bad), "--out", str(tmp_path / "run"), "--rerun", "off"]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def test_the_dual_arm_experiment_brings_the_base_back(tmp_path):
    spec = tmp_path / "dual.toml"
    spec.write_text(
        SPEC.read_text()
        .replace("../robots/dual_arm.urdf", str(DUAL))
        .replace("cycles = 20", "cycles = 3")
        .replace("cycles = 10", "cycles = 2")
    )
    assert main(["run", str(spec), "--out", str(tmp_path / "run"), "--rerun", "off"]) == 0
    results = json.loads((tmp_path / "run" / "results.json").read_text())
    assert results["status"] == "complete"
    assert results["loop_search"]["outcome"] == "safe"
    assert results["robot"]["end_effector"] == ["right_tool", "left_tool"]
    a, b, phi = (results["loop_search"]["converged"][k] for k in ("a", "b", "phi"))
    # ζ of the converged ellipse by the independent model: the line integral of g around it (trapezoid)
    t = np.arange(2048) / 2048
    c, s = np.cos(phi), np.sin(phi)
    u, v = a * (np.cos(2 * np.pi * t) - 1), b * np.sin(2 * np.pi * t)
    du, dv = -2 * np.pi * a * np.sin(2 * np.pi * t), 2 * np.pi * b * np.cos(2 * np.pi * t)
    theta = np.repeat(START[None], len(t), 0)
    theta[:, 0] += c * u - s * v
    theta[:, 2] += s * u + c * v
    g = np.array([tree_model(DUAL_TREE, th)[0] for th in theta])
    zeta = np.mean(g[:, 0] * (c * du - s * dv) + g[:, 2] * (s * du + c * dv))
    assert abs(zeta) < 1e-9
    turns = results["simulation"]["converged"]["theta0_change_per_cycle"]
    assert np.max(np.abs(turns)) < 1e-12  # the base comes back every cycle
    tracked = results["tracking"]
    assert tracked["success"] and tracked["end_effector"] == "right_tool"
