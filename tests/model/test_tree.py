"""Planar trees: branches at the base and mid-arm, several end effectors, URDF habits.

Every number is compared with the independent tree model of ``tests/trees.py`` (positions by its
own walk, F and ∂x_E by complex step), not with the pipeline's own formulas.
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.cli import main
from pipeline.model.planar import PlanarArm
from pipeline.model.reference import centroidal_by_pinocchio, kinematics_by_pinocchio
from pipeline.model.singularity import margin_label, singularity_margin

from arms import ArmParameters, closed_form, write_urdf
from specs import ROOT
from trees import PlanarTreeArm, TreeBody, depth_first, random_tree, tree_curvature, tree_model, write_tree_urdf

DUAL = ROOT / "robots" / "dual_arm.urdf"


def _tree_arm(tmp_path, tree, **kwargs):
    path = write_tree_urdf(tree, tmp_path / "tree.urdf", **kwargs)
    return PlanarArm(path, [f"tool{e}" for e in range(1, len(tree.tools) + 1)])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 6))
def test_random_trees_match_the_independent_model(tmp_path_factory, seed, n):
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, n)
    arm = _tree_arm(tmp_path_factory.mktemp("tree"), tree)
    assert arm.joint_names == tuple(f"joint{b}" for b in depth_first(tree))  # depth-first, children in file order
    theta = rng.uniform(-2, 2, (4, n))
    g, j_g = arm.connection_and_jacobian(theta)
    f = arm.curvature_matrix(theta)
    pin_ref = centroidal_by_pinocchio(arm, theta)
    for k, th in enumerate(theta):
        g_ref, j_ref = tree_model(tree, th)
        f_ref = tree_curvature(tree, th)
        assert np.allclose(g[k], g_ref, rtol=0, atol=1e-10)
        assert np.allclose(j_g[k], j_ref, rtol=0, atol=1e-10)
        assert np.allclose(f[k], f_ref, rtol=0, atol=1e-10)
        assert np.allclose(pin_ref.connection[k], g_ref, rtol=0, atol=1e-10)
        assert np.allclose(pin_ref.jacobian[k], j_ref, rtol=0, atol=1e-10)
        assert np.allclose(pin_ref.curvature[k], f_ref, rtol=0, atol=1e-10)
        _, j_at = arm.base_velocity_map_and_jacobian_at(th, 0.4)  # the single-configuration path, turned base
        c, s = np.cos(0.4), np.sin(0.4)
        turned = np.concatenate([[[c, -s], [s, c]] @ j_ref[2 * e : 2 * e + 2] for e in range(len(tree.tools))])
        assert np.allclose(j_at, turned, rtol=0, atol=1e-10)
        assert np.allclose(arm.generalized_jacobian(th, 0.4), turned, rtol=0, atol=1e-10)


def test_a_branch_mid_arm_and_at_the_base_with_file_order(tmp_path):
    # body 1 and 4 on the base; 2 and 3 both on body 1 (a fork mid-arm); written 4, 3, 1, 2
    bodies = [
        TreeBody(0, (0.5, 0.1, 0.2), 10.0, 0.8, (0.4, 0.05)),
        TreeBody(1, (1.0, 0.0, 0.0), 6.0, 0.5, (0.3, 0.0)),
        TreeBody(1, (0.6, 0.2, 0.9), 4.0, 0.3, (0.2, -0.1), sign=-1.0),
        TreeBody(0, (-0.5, 0.0, np.pi), 8.0, 0.6, (0.35, 0.0), continuous=True),
    ]
    tree = PlanarTreeArm(120.0, 20.0, (0.02, -0.01), bodies, [(2, (0.8, 0.0)), (4, (0.7, 0.0))], [4, 3, 1, 2])
    arm = _tree_arm(tmp_path, tree)
    assert arm.joint_names == ("joint4", "joint1", "joint3", "joint2")  # the base's 4, 1; then 1's children: 3, 2
    assert depth_first(tree) == [4, 1, 3, 2]
    # the independent walk and Pinocchio's order agree on every column
    theta = np.array([0.3, -0.7, 1.1, 0.4])
    g_ref, j_ref = tree_model(tree, theta)
    assert np.allclose(arm.connection(theta), g_ref, atol=1e-12)
    assert np.allclose(arm.generalized_jacobian(theta), j_ref, atol=1e-12)
    # the tools' positions from the batched walk and from Pinocchio's forward kinematics
    kin, ref = arm.kinematics(theta, [0.1, -0.2, 0.3]), kinematics_by_pinocchio(arm, theta, [0.1, -0.2, 0.3])
    assert kin.end_effectors.shape == (2, 2)
    assert np.allclose(kin.end_effectors, ref.end_effectors, atol=1e-12)
    assert arm.body_parents == (-1, 0, 0, 2, 2)  # body4 and body1 on the base; body3 and body2 on body1
    assert arm.end_effector_bodies == (4, 1)  # tool1 on body2, tool2 on body4


def test_the_other_arm_fixed_reduces_to_a_serial_arm(tmp_path):
    """A dual arm whose left joints are fixed at given angles is the right arm alone on a base that carries the
    left arm rigidly: its mass, CoM and izz by the parallel-axis theorem, written as a serial arm."""
    text = DUAL.read_text()
    left = {"left_shoulder": 0.7, "left_elbow": -1.2}
    for name, angle in left.items():
        head = f'<joint name="{name}" type="revolute">'
        start = text.index(head)
        end = text.index("</joint>", start)
        block = text[start:end]
        rpy = block[block.index('rpy="') + 5 :].split('"')[0].split()
        yaw = float(rpy[2]) + angle
        block = block.replace('type="revolute"', 'type="fixed"').replace(f'rpy="{" ".join(rpy)}"', f'rpy="0 0 {yaw!r}"')
        text = text[:start] + block + text[end:]
    fixed = tmp_path / "dual_fixed.urdf"
    fixed.write_text(text)
    dual = PlanarArm(fixed, "right_tool")
    assert dual.joint_names == ("right_shoulder", "right_elbow")
    # the base with the left arm welded on, by hand: base plate, left upper and fore links
    side, half = 1.2, 0.6
    yaw1 = 0.3 + left["left_shoulder"]
    shoulder = np.array([half, 0.25])
    upper_com = shoulder + 0.5 * np.array([np.cos(yaw1), np.sin(yaw1)])
    elbow = shoulder + 1.0 * np.array([np.cos(yaw1), np.sin(yaw1)])
    yaw2 = yaw1 + left["left_elbow"]
    fore_com = elbow + 0.4 * np.array([np.cos(yaw2), np.sin(yaw2)])
    # izz as the URDF writes them (the fore link's 8 · 0.8² / 12 rounded to 0.426667)
    parts = [(150.0, np.zeros(2), 150.0 * side**2 / 6), (12.0, upper_com, 1.0), (8.0, fore_com, 0.426667)]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * p for m, p, _ in parts) / mass
    izz = sum(i + m * float((p - com) @ (p - com)) for m, p, i in parts)
    serial = ArmParameters(
        masses=[mass, 12.0, 8.0],
        izz=[izz, 1.0, 0.426667],
        coms=[tuple(com), (0.5, 0.0), (0.4, 0.0)],
        joints=[(half, -0.25), (1.0, 0.0)],
        tip=(0.8, 0.0),
    )
    theta = np.array([0.4, 0.9])
    # the serial closed form has no yawed first joint: turn the right arm's angles by its mount's −0.3 rad
    g_ref, j_ref = closed_form(serial, theta + np.array([-0.3, 0.0]))
    assert np.allclose(dual.connection(theta), g_ref, rtol=0, atol=1e-12)
    assert np.allclose(dual.generalized_jacobian(theta), j_ref, rtol=0, atol=1e-12)
    path = write_urdf(serial, tmp_path / "serial.urdf")
    as_serial = PlanarArm(path)
    assert np.allclose(as_serial.connection(theta - [0.3, 0.0]), dual.connection(theta), rtol=0, atol=1e-12)


def test_several_end_effectors_stack_their_rows_and_the_margin_is_the_stacks(capsys):
    theta = [0.5, 1.0, -0.5, -1.0]
    assert main(["robot", str(DUAL), "--json", "--end-effector", "right_tool", "--end-effector", "left_tool",
                 "--theta", *map(str, theta)]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["joints"] == ["right_shoulder", "right_elbow", "left_shoulder", "left_elbow"]
    assert doc["end_effectors"] == ["right_tool", "left_tool"]
    assert set(doc["J_G"]) == {"right_tool", "left_tool"}
    right = PlanarArm(DUAL, "right_tool").generalized_jacobian(theta)
    left = PlanarArm(DUAL, "left_tool").generalized_jacobian(theta)
    assert np.allclose(doc["J_G"]["right_tool"], right, atol=1e-14)
    assert np.allclose(doc["J_G"]["left_tool"], left, atol=1e-14)
    stacked = np.vstack([right, left])  # 4 × 4: the margin is its determinant
    assert doc["margin"]["quantity"] == "det J_G" and doc["margin"]["unit"] == "m⁴/rad⁴"
    assert doc["margin"]["value"] == pytest.approx(np.linalg.det(stacked), rel=1e-12)
    f = np.array(doc["F"])
    assert f.shape == (4, 4) and np.allclose(f, -f.T)
    # one end effector on four joints: σ_min of the 2 × 4 J_G
    assert margin_label(4, 2) == "σ_min(J_G)"
    assert float(singularity_margin(right)) == pytest.approx(np.linalg.svd(right, compute_uv=False)[-1], rel=1e-12)


def test_placeholder_inertia_is_a_warning_naming_the_link(capsys, tmp_path):
    tree = random_tree(np.random.default_rng(3), 3)
    for folder in ("flat", "zero"):
        (tmp_path / folder).mkdir()
    flat = _tree_arm(tmp_path / "flat", tree)
    path = write_tree_urdf(tree, tmp_path / "zero" / "tree.urdf", placeholder_inertia=True)
    assert main(["robot", str(path), "--end-effector", "tool1"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "link 'body0'" in err and "triangle inequality" in err
    placeholder = PlanarArm(path, ["tool1", "tool2"])
    theta = np.array([0.2, -0.4, 0.9])
    assert np.allclose(placeholder.connection(theta), flat.connection(theta), rtol=0, atol=1e-15)
    assert len(placeholder.description.warnings) == 4  # the base and the three bodies


def test_robot_lists_the_joints_depth_first_with_their_columns(capsys):
    assert main(["robot", str(DUAL), "--end-effector", "right_tool", "--end-effector", "left_tool"]) == 0
    out = capsys.readouterr().out
    order = [out.index(f"θ{k}   {name}") for k, name in enumerate(["right_shoulder", "right_elbow", "left_shoulder",
                                                                   "left_elbow"], 1)]  # fmt: skip
    assert order == sorted(order)
    assert "end effectors: right_tool, left_tool" in out and "det J_G [m⁴/rad⁴]" in out
