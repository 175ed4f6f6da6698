"""Bad URDFs and specs fail with a message that names the problem, a non-zero exit, no traceback."""

import subprocess
import sys

import numpy as np
import pytest

from pipeline.cli import main

from arms import PAPER, closed_form, write_urdf
from specs import ROOT


def _urdf_error(capsys, path, *extra):
    code = main(["robot", str(path), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    return err


def test_missing_file(capsys, tmp_path):
    assert "not found" in _urdf_error(capsys, tmp_path / "nope.urdf")


def test_malformed_xml(capsys, tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='base'>")
    assert "malformed XML" in _urdf_error(capsys, path)


@pytest.mark.parametrize(
    "edit, needle",
    [
        ({"joint_axis": "0 1 0"}, "joint 'joint1': axis 0 1 0 is not along ±z"),
        ({"joint_axis": "0 0.1 1"}, "joint 'joint1': axis"),
        ({"joint_rpy": "0.2 0 0"}, "joint 'joint1': origin rpy has roll/pitch"),
        ({"joint_rpy": "0 0.2 0"}, "joint 'joint1': origin rpy has roll/pitch"),
        ({"break_mass": (1, 0.0)}, "link 'link1' moves with joint 'joint1' but has no mass"),
        ({"break_mass": (2, -3.0)}, "link 'link2': mass must be between 1e-06 and 1e+09 kg"),
        ({"break_izz": (1, 0.0)}, "link 'link1': izz must be > 0"),
    ],
)
def test_non_planar_or_unphysical(capsys, tmp_path, edit, needle):
    """The planar model refuses what it cannot move in the plane, naming the joint or link."""
    path = write_urdf(PAPER, tmp_path / "arm.urdf", **edit)
    assert needle in _urdf_error(capsys, path, "--model", "planar")


@pytest.mark.parametrize("edit", [{"joint_axis": "0 1 0"}, {"joint_rpy": "0.2 0 0"}])
def test_a_non_planar_arm_is_spatial_under_auto(capsys, tmp_path, edit):
    """``--model auto`` (the default) loads an arm that leaves the plane in the spatial model, and says so."""
    path = write_urdf(PAPER, tmp_path / "arm.urdf", **edit)
    assert main(["robot", str(path)]) == 0
    assert "(spatial model)" in capsys.readouterr().out


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_joint_types_that_are_not_allowed(capsys, tmp_path, jtype):
    params = type(PAPER)(**{**PAPER.__dict__, "joint_types": ["revolute", jtype]})
    err = _urdf_error(capsys, write_urdf(params, tmp_path / "arm.urdf"))
    assert f"joint 'joint2': type '{jtype}' is not allowed" in err and "free-floating already" in err


def test_a_prismatic_joint_is_refused_by_the_planar_model(capsys, tmp_path):
    params = type(PAPER)(**{**PAPER.__dict__, "joint_types": ["revolute", "prismatic"]})
    err = _urdf_error(capsys, write_urdf(params, tmp_path / "arm.urdf"), "--model", "planar")
    assert "joint 'joint2': a prismatic joint is not supported by the planar model" in err and 'type="fixed"' in err


def test_joint_origin_that_is_not_three_numbers(capsys, tmp_path):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    path.write_text(path.read_text().replace('origin xyz="1.0 0.0 0"', 'origin xyz="1.0"', 1))
    assert "joint 'joint2' origin xyz: '1.0' is not a list of 3 finite numbers" in _urdf_error(capsys, path)


def test_missing_end_effector(capsys):
    err = _urdf_error(capsys, ROOT / "robots" / "paper_2link.urdf", "--end-effector", "gripper")
    assert "no link or joint named 'gripper'" in err


@pytest.mark.parametrize("model", ["planar", "spatial"])
@pytest.mark.parametrize("frame", ["universe", "root_joint"])
def test_a_frame_the_model_adds_is_no_end_effector(capsys, frame, model):
    """Pinocchio's own frames (the world, the free-flyer's joint) are not the URDF's: refused by name."""
    err = _urdf_error(capsys, ROOT / "robots" / "paper_2link.urdf", "--end-effector", frame, "--model", model)
    assert f"the end effector '{frame}' is not a link or joint of the URDF" in err and "link2" in err


def test_an_end_effector_that_names_a_link_and_a_joint_is_refused(capsys, tmp_path):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    path.write_text(path.read_text().replace('joint name="joint2"', 'joint name="link2"'))
    err = _urdf_error(capsys, path, "--end-effector", "link2")
    assert "names both a link and a joint" in err


def test_exit_status_from_a_real_process(tmp_path):
    path = write_urdf(PAPER, tmp_path / "arm.urdf", joint_axis="1 0 0")
    command = [sys.executable, "-m", "pipeline", "robot", str(path), "--model", "planar"]
    proc = subprocess.run(command, capture_output=True, text=True)
    assert proc.returncode == 2
    assert "is not along ±z" in proc.stderr and "Traceback" not in proc.stderr


def test_robot_command_prints_the_model(capsys):
    assert main(["robot", str(ROOT / "robots" / "paper_2link.urdf"), "--theta", "1.75", "-0.15"]) == 0
    out = capsys.readouterr().out
    assert f"total mass {sum(PAPER.masses):.5f} kg" in out  # parameters.md: 173.43281 + 20 + 10
    assert "connection g" in out and "curvature F" in out and "generalized Jacobian" in out
    g_ref, j_ref = closed_form(PAPER, np.array([1.75, -0.15]))
    assert f"{g_ref[0]:.8f}"[:-1] in out  # g1 from the independent closed form, to the digits printed
    assert f"{np.linalg.det(j_ref):.6e}"[:7] in out


def test_a_urdf_of_too_many_links_is_refused_before_it_is_built(capsys, tmp_path):
    """300 links (a chain): refused by the count, naming the bound, before any model is built."""
    links = "".join(
        f'<link name="l{k}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        "</inertial></link>"
        for k in range(300)
    )
    joints = "".join(
        f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
        '<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        for k in range(1, 300)
    )
    path = tmp_path / "long.urdf"
    path.write_text(f'<robot name="long">{links}{joints}</robot>')
    err = _urdf_error(capsys, path, "--end-effector", "l299")
    assert "300 links; at most 256" in err


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('<box size="0.2 0.05 0.05"/>', '<box size="0.2 wide 0.05"/>', "link 'base' visual 1 box size"),
        ('<box size="0.2 0.05 0.05"/>', '<cylinder radius="nan" length="0.2"/>', "visual 1 cylinder radius"),
    ],
)
def test_visual_geometry_that_is_not_numbers_is_refused_up_front(capsys, tmp_path, old, new, needle):
    """The recorders read the visuals in a started run; a URDF whose visuals they could not read is refused
    with the rest of the URDF's checks."""
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    err = _urdf_error(capsys, path)
    assert needle in err
