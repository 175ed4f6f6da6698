"""A spatial arm end to end: its spec keys and their refusals, a short run's results.json, report, figures and
records (run.mcap's 3-D frame tree, run.rrd, the Foxglove layout, the replay), and ``robot --json``."""

import json
import re

import numpy as np
import pytest
from rerun.chunk import RrdReader
from scipy.spatial.transform import Rotation

from pipeline.cli import main
from pipeline.errors import SpecError, UrdfError
from pipeline.loops.joint_fourier import JointFourierFamily
from pipeline.loops.rotation import net_rotation
from pipeline.model.spatial import SpatialArm
from pipeline.run.spec import check_urdfs, load_spec

from specs import ROOT, read_mcap, replay_matches, rrd_verify

SPATIAL = """
[experiment]
name = "spatial_short"
[robot]
urdf = "{urdf}"
end_effector = "tool"
[start]
theta = [0.6, 1.59, 1.24, -1.32]
[loop]
family = "fourier"
joints = ["shoulder_yaw", "shoulder_pitch", "elbow_pitch"]
harmonics = 1
cos = [[-0.16], [0.3], [-0.4]]
sin = [[0.26], [0.24], [-0.03]]
[search]
tolerance = 1e-11
[simulation]
cycles = 2
samples_per_cycle = 20
[tracking]
cycles = 2
samples_per_cycle = 20
"""


ELLIPSE_IN_THREE = """[loop]
family = "ellipse"
joints = [1, 2, 3]
a = 0.3
b = 0.2
phi = 0.0
[search]"""


def _spec(folder, text=SPATIAL, name="spatial.toml"):
    path = folder / name
    path.write_text(text.replace("{urdf}", str(ROOT / "robots" / "bus_arm.urdf")))
    return path


@pytest.fixture(scope="module")
def spatial_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("spatial")
    code = main(["run", str(_spec(folder)), "--out", str(folder / "run")])
    return code, folder / "run", json.loads((folder / "run" / "results.json").read_text())


def test_the_run_completes_and_results_json_holds_the_rotations(spatial_run):
    code, _, res = spatial_run
    assert code == 0 and res["status"] == "complete"
    assert res["robot"]["model"] == "spatial" and res["robot"]["joints"][:3] == [
        "shoulder_yaw",
        "shoulder_pitch",
        "elbow_pitch",
    ]
    search = res["loop_search"]
    assert search["outcome"] == "safe" and search["method"] == "gauss-newton"
    initial, converged = search["net_rotation"]["initial"], search["net_rotation"]["converged"]
    assert np.linalg.norm(initial) > 0.1 and np.linalg.norm(converged) <= 1e-11
    assert search["converged"]["joints"] == ["shoulder_yaw", "shoulder_pitch", "elbow_pitch"]
    sim = res["simulation"]
    assert len(sim["converged"]["rotation_per_cycle"]) == 2 and len(sim["initial"]["rotation_per_cycle"][0]) == 3
    np.testing.assert_allclose(sim["initial"]["rotation_per_cycle"][0], initial, atol=1e-9)
    assert np.linalg.norm(sim["converged"]["rotation_per_cycle"], axis=1).max() <= 1e-10
    assert "robustness" not in res and "maps" not in res  # skipped, not failed
    tracking = res["tracking"]  # the tool's 3-D image of the converged loop, by the pseudoinverse
    assert tracking["success"] and tracking["cycles"] == 2 and tracking["max_tracking_error"] < 1e-9
    assert len(tracking["rotation_per_cycle"]) == 2 and len(tracking["theta_per_cycle"]) == 3


def test_the_initial_loops_rotation_is_the_models(spatial_run):
    _, _, res = spatial_run
    arm = SpatialArm(ROOT / "robots" / "bus_arm.urdf", "tool")
    loop = JointFourierFamily((0.6, 1.59, 1.24, -1.32), (0, 1, 2), 1).loop(
        np.array([-0.16, 0.3, -0.4, 0.26, 0.24, -0.03])
    )
    assert np.max(np.abs(net_rotation(arm, loop).vector - res["loop_search"]["net_rotation"]["initial"])) <= 1e-15


def test_the_report_and_figures(spatial_run):
    _, run, _ = spatial_run
    report = (run / "report.md").read_text()
    assert "## Loop search (spatial: the base's net rotation R_net)" in report and "Outcome: **safe**" in report
    assert "## Cycle simulation, 2 cycles (spatial)" in report
    assert "## Workspace tracking in 3-D, 2 cycles, law: pseudoinverse, task: position" in report
    for name in ("spatial_search.png", "spatial_cycles.png", "spatial_tracking.png"):
        assert (run / "figures" / name).stat().st_size > 10_000
    assert not (run / "figures" / "fig2_curvature_map.png").exists()


def test_run_mcap_holds_the_3d_frame_tree_and_states(spatial_run):
    _, run, res = spatial_run
    counts, schemas, (messages, _) = read_mcap(run / "run.mcap")
    samples = 2 * 20 + 1
    assert counts["/simulation/converged/tf"] == counts["/simulation/converged/state"] == samples
    states = messages["/simulation/initial/state"]
    assert not states[5].HasField("theta0")  # a spatial base has no single angle
    q = np.array([[s.qx, s.qy, s.qz, s.qw] for s in states])
    assert np.max(np.abs(q[:, :2])) > 1e-3  # it turns about more than z
    turn = Rotation.from_quat(q[0]).inv() * Rotation.from_quat(q[20])
    np.testing.assert_allclose(turn.as_rotvec(), res["simulation"]["initial"]["rotation_per_cycle"][0], atol=1e-12)
    iterates = messages["/loop_search/gauss-newton"]
    assert iterates[-1].residual <= 1e-11 and len(iterates[-1].rotation) == 3 and not iterates[-1].HasField("zeta")
    tf = {t.child_frame_id: t.parent_frame_id for t in messages["/simulation/initial/tf"][-1].transforms}
    assert tf["simulation/initial/upper_arm"] == "simulation/initial/shoulder"
    assert schemas["/maps/contours"] == "foxglove.SceneUpdate"  # the loops in joint space, z the third joint
    layout = json.loads((run / "foxglove_layout.json").read_text())
    assert "3D" in json.dumps(layout)


def test_run_rrd_verifies_and_its_replay_holds_the_same(spatial_run, tmp_path):
    _, run, _ = spatial_run
    assert rrd_verify(run / "run.rrd").returncode == 0
    summary = str(RrdReader(run / "run.rrd").store().summary())
    for entity in ("simulation_converged", "joint_space", "series", "loop_search"):
        assert entity in summary, entity
    proc = replay_matches(run, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_robot_json_of_a_spatial_arm(capsys):
    urdf = ROOT / "robots" / "ur5_on_bus.urdf"
    theta = ["0", "-1.2", "1.5", "-0.3", "1.5", "0"]
    assert main(["robot", str(urdf), "--end-effector", "tool0", "--theta", *theta, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    arm = SpatialArm(urdf, "tool0")
    batch = arm.evaluate(np.array(theta, float), jacobian=True, derivative=True)
    assert doc["model"] == "spatial" and len(doc["joints"]) == 6
    assert np.array(doc["connection"]).shape == (3, 6) and np.array(doc["curvature"]).shape == (6, 6, 3)
    np.testing.assert_array_equal(doc["connection"], batch.connection[0])
    np.testing.assert_array_equal(doc["J_G"]["tool0"], batch.jacobian[0])
    assert doc["margin"]["value"] == np.linalg.svd(batch.jacobian[0][:3], compute_uv=False)[-1]
    np.testing.assert_array_equal(doc["locked_inertia"], batch.locked_inertia[0])
    assert main(["robot", str(urdf), "--end-effector", "tool0", "--lock", "wrist_3_joint=0.5", "--json"]) == 0
    locked = json.loads(capsys.readouterr().out)
    assert len(locked["joints"]) == 5 and locked["locked_joints"] == {"wrist_3_joint": 0.5}


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda t: t.replace('joints = ["shoulder_yaw"', 'plane = [1, 2]\njoints = ["shoulder_yaw"'), "not both"),
        (
            lambda t: t.replace("[[-0.16], [0.3], [-0.4]]", "[[-0.16], [0.3]]").replace(
                "[[0.26], [0.24], [-0.03]]", "[[0.26], [0.24]]"
            ),
            "one row per loop joint",
        ),
        (lambda t: t.split("[loop]")[0] + ELLIPSE_IN_THREE + t.split("[search]")[1], "three or more"),
        (
            lambda t: t.replace(
                'end_effector = "tool"', 'end_effector = "tool"\nlocked_joints = { elbow_pitch = 0.5 }'
            ).replace("[0.6, 1.59, 1.24, -1.32]", "[0.6, 1.59, -1.32]"),
            "which robot.locked_joints locks",
        ),
        (
            lambda t: t.replace('end_effector = "tool"', 'end_effector = "tool"\nmodel = "planar"'),
            "axis 0 1 0 is not along",
        ),
        (lambda t: t.replace("[search]", "[search]\ntarget_zeta = 0.1"), "search.target_zeta is not for a spatial arm"),
        (lambda t: t.replace("[search]", '[search]\nselect = "optimal"'), "search.select is not for a spatial arm"),
        (lambda t: t.replace("[start]", "[start]\nmomentum = 1.0"), "start.momentum is not for a spatial arm"),
        (
            lambda t: t.replace("[search]", "[search]\ntarget_rotation = [0.0, 4.0, 0.0]"),
            "target_rotation[1] must be <=",
        ),
        (
            lambda t: t.replace('end_effector = "tool"', 'end_effector = "tool"\nlocked_joints = { wrist_roll = nan }'),
            "locked_joints.wrist_roll must be a finite number",
        ),
        (
            lambda t: t.replace('end_effector = "tool"', 'end_effector = "tool"\nlocked_joints = { elbow = 0.1 }'),
            "robot.locked_joints names 'elbow', which is not a moving joint",
        ),
    ],
)
def test_spatial_spec_values_are_refused_by_name(capsys, tmp_path, edit, needle):
    spec = _spec(tmp_path, edit(SPATIAL))
    assert main(["run", str(spec), "--out", str(tmp_path / "run"), "--rerun", "off"]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err
    assert not (tmp_path / "run").exists()


def test_a_planar_arms_spec_refuses_the_spatial_keys():
    spec = load_spec(ROOT / "experiments" / "paper.toml")
    for values, needle in (
        ({"search.target_rotation": [0.0, 0.0, 0.1]}, "search.target_rotation is for a spatial arm"),
        ({"start.base": [0, 0, 0, 0, 0, 0.1]}, "start.base with six values is for a spatial arm"),
        ({"loop.plane": [1, 2], "loop.joints": [1, 2]}, "loop takes plane (two joints) or joints"),
        ({"loop.joints": [1, 2, 2]}, "must name two or more different joints"),
    ):
        with pytest.raises(SpecError, match=re.escape(needle)):
            check_urdfs(spec.replace(values))


def test_a_closed_kinematic_loop_is_refused(tmp_path):
    text = (ROOT / "robots" / "bus_arm.urdf").read_text()
    closing = '<joint name="close" type="fixed"><parent link="hand"/><child link="shoulder"/></joint>\n</robot>'
    path = tmp_path / "loop.urdf"
    path.write_text(text.replace("</robot>", closing))
    with pytest.raises(UrdfError, match=r"more than one parent joint.*closed kinematic loop"):
        SpatialArm(path, "tool")
