"""Workspace tracking in 3-D (pipeline.stages.spatial_tracking) against what does not come from it.

- the paths: a circle's points at its radius in its plane and its velocity the derivative of its position
  (central differences); the loop image's points the tool of the cycle simulation (time-stepped Magnus, not
  the image's σ-grid and Fourier series) at the same times;
- the tracked motion: the tool from Pinocchio's placements at the integrated states on x_d to 1e-9 m; the
  base's angular velocity differentiated from the integrated attitudes equal to R₀𝒜(θ)θ̇ (the connection at
  the sampled joints), which checks the quaternion equation; zero momentum by Pinocchio's centroidal momentum;
- the repetitive law retraces the loop (the joints at the loop's own θ*(t), their drift per cycle ≤ 1e-9 rad
  from the first cycle), the pseudoinverse does not (its rates in the row space of J_G);
- a circle out of reach stops at σ_min = the threshold, recomputed from J_G at the stop.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import SpecError
from pipeline.motion.drive import LoopDrive
from pipeline.motion.spatial_paths import SpatialCircle, SpatialLoopImage
from pipeline.run.experiment import build
from pipeline.run.spatial_stages import stage_rotation_search
from pipeline.run.spec import load_spec
from pipeline.settings import SimulationSettings, TrackingSettings
from pipeline.stages.spatial_simulation import base_pose, simulate_spatial_cycles
from pipeline.stages.spatial_tracking import TRACKING_SINGULAR_THRESHOLD, track_spatial

from specs import ROOT, SHORT, write_spec

SPEC = ROOT / "experiments" / "spatial_tracking.toml"


@pytest.fixture(scope="module")
def setting():
    """The shipped spatial arm, its selected loop (the search of spatial_tracking.toml) and the start."""
    spec = load_spec(SPEC)
    res = build(spec)
    loop = stage_rotation_search(spec, res.arm, res.initial_loop).result.loop
    return res.arm, loop, np.asarray(spec.theta, float), base_pose(spec.conditions.base), spec


def _close(a, b, atol):
    """Equal to ``atol`` absolute (no relative slack, unlike np.allclose's default)."""
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)))) <= atol


def _central(fn, t, h=1e-5):
    return (fn(t + h) - fn(t - h)) / (2 * h)


def test_a_circle_lies_in_its_plane_at_its_radius_and_its_velocity_is_its_derivative():
    start, center, normal = np.array([0.3, -0.2, 0.5]), np.array([0.3, 0.1, 0.9]), np.array([3.0, 0.0, 0.0])
    circle = SpatialCircle(start, center, normal, period=2.0)
    t = np.linspace(0.0, 2.0, 41)
    x = circle.position(t)
    assert _close(np.linalg.norm(x - center, axis=1), 0.5, atol=1e-14)
    assert _close((x - center) @ [1.0, 0.0, 0.0], 0.0, atol=1e-14)
    assert _close(x[0], start, atol=1e-14) and _close(x[-1], start, atol=1e-14)
    for tk in t[1:-1]:
        v = circle.velocity(tk)
        assert _close(v, _central(lambda s: circle.position(s), tk), atol=1e-8)
    # counter-clockwise about the normal: (x − c) × ẋ along it
    assert np.cross(x[10] - center, circle.velocity(t[10])) @ normal > 0
    with pytest.raises(ValueError, match="right angles"):
        SpatialCircle(start, center, [0.0, 0.0, 1.0])


def test_the_loop_image_is_the_simulated_tool_and_its_velocity_its_derivative(setting):
    arm, loop, _, base0, spec = setting
    image = SpatialLoopImage(arm, loop, 1.0, base0=base0)
    sim = simulate_spatial_cycles(
        arm, loop, SimulationSettings(cycles=1, samples_per_cycle=50), conditions=spec.conditions
    )
    assert np.max(np.linalg.norm(image.position(sim.trajectory.t) - sim.trajectory.end_effector, axis=1)) < 1e-10
    for tk in (0.1, 0.37, 0.5, 0.81):
        assert _close(image.velocity(tk), _central(lambda s: image.position(s), tk), atol=1e-8)


def _inertial_connection_rates(arm, traj):
    """R₀ 𝒜(θ) θ̇ (T, 3) at the samples: the base's angular velocity the connection gives."""
    body = np.einsum("tij,tj->ti", arm.connection(traj.theta), traj.theta_rate)
    return Rotation.from_quat(traj.base_attitude).apply(body)


def test_the_repetitive_law_retraces_the_loop_and_the_tool_follows_its_image(setting):
    arm, loop, start, base0, _ = setting
    image = SpatialLoopImage(arm, loop, 1.0, base0=base0)
    run = track_spatial(arm, image, start, TrackingSettings(cycles=6, law="repetitive"), base0=base0)
    traj = run.trajectory
    assert run.success and run.cycles == 6 and run.stop is None
    placed = arm.poses(traj.theta, np.concatenate([traj.base_position, traj.base_attitude], 1)).end_effectors[:, 0]
    assert np.max(np.linalg.norm(placed - image.position(traj.t), axis=1)) < 1e-9
    assert run.max_tracking_error < 1e-9
    theta_star, _ = LoopDrive(loop, 1.0)(traj.t % 1.0)
    assert np.max(np.abs(traj.theta - theta_star)) < 1e-8  # the joints on the loop itself
    assert np.max(run.joint_drift_per_cycle) < 1e-9
    assert np.max(np.linalg.norm(run.rotation_per_cycle, axis=1)) < 1e-9  # the loop brings the base back
    omega = _inertial_connection_rates(arm, traj)
    assert np.max(np.abs(traj.base_velocity[:, 3:] - omega)) < 1e-7 * max(1.0, np.max(np.abs(omega)))
    assert traj.max_momentum < 1e-6


def test_the_pseudoinverse_tracks_too_but_its_joints_drift(setting):
    arm, loop, start, base0, _ = setting
    image = SpatialLoopImage(arm, loop, 1.0, base0=base0)
    run = track_spatial(arm, image, start, TrackingSettings(cycles=3), base0=base0)
    traj = run.trajectory
    assert run.success and run.max_tracking_error < 1e-9
    assert np.min(run.joint_drift_per_cycle) > 1e-4  # four joints, three task rows: the null space is free
    j = arm.generalized_jacobian(traj.theta, traj.base_attitude)[:, :3]  # the tool's velocity rows, inertial
    row_space = np.einsum("tij,tj->ti", np.linalg.pinv(j) @ j, traj.theta_rate)
    scale = np.max(np.abs(traj.theta_rate))
    assert np.max(np.abs(traj.theta_rate - row_space)[10:-10]) < 1e-6 * scale  # no null-space motion


def test_a_circle_out_of_reach_stops_at_the_singularity(setting):
    arm, _, start, base0, _ = setting
    x0 = arm.poses(start, base0).end_effectors[0]
    circle = SpatialCircle(x0, x0 + np.array([0.4, 0.0, 0.0]), [0.0, 0.0, 1.0], 1.0)
    run = track_spatial(arm, circle, start, TrackingSettings(cycles=2), base0=base0, name="circle")
    assert not run.success and run.cycles == 0 and run.stop is not None
    sigma = np.linalg.svd(arm.generalized_jacobian(np.array(run.stop.theta))[:3], compute_uv=False)[-1]
    assert sigma == pytest.approx(TRACKING_SINGULAR_THRESHOLD, rel=1e-6)
    assert "dynamic singularity" in run.message and run.trajectory.t[-1] == pytest.approx(run.stop.t)


@pytest.mark.parametrize(
    ("tracking", "message"),
    [
        ("circle_center = [0.0, 0.05, 0.0]\ncircle_normal = [0.0, 1.0, 0.0]", "right angles"),
        ("circle_center = [0.0, 0.05, 0.0]\ncircle_normal = [0.0, 0.0, 0.0]", "a direction"),
        ("start_offset = [0.0, 0.0, 0.0, 0.1]", "start_offset is not for a spatial arm"),
    ],
)
def test_tracking_keys_a_spatial_arm_cannot_take_are_refused(tmp_path, tracking, message):
    circle = "circle_center = [0.0, 0.05, 0.0]\ncircle_normal = [1.0, 0.0, 0.0]"
    text = SPEC.read_text().replace(circle, tracking).replace("../robots/", f"{ROOT / 'robots'}/")
    assert tracking in text
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(SpecError, match=message):
        build(load_spec(path))


@pytest.mark.parametrize("key", ["circle_center = [0.0, -0.05, 0.0]", "circle_normal = [0.0, 0.0, 1.0]"])
def test_a_planar_arm_refuses_a_circle_in_space(tmp_path, key):
    text = SHORT.replace("circle_center = [0.0, -0.05]", key)
    assert key in text
    with pytest.raises(SpecError, match="spatial arm's circle"):
        build(load_spec(write_spec(tmp_path, text)))


def test_the_pose_task_holds_the_tools_orientation_on_a_circle():
    """The UR5 on its bus (six joints), robot.task = "pose": a 5 cm circle in a vertical plane tracked with the
    tool's angular velocity held at zero. The tool's orientation by Pinocchio's own frame placements
    (``framesForwardKinematics`` at the integrated configurations) stays its start's; its point on the circle."""
    import pinocchio as pin

    from pipeline.model.spatial import SpatialArm

    arm = SpatialArm(ROOT / "robots" / "ur5_on_bus.urdf", "tool0", task="pose")
    start, base0 = np.array([0.0, -1.2, 1.5, -0.3, 1.5, 0.0]), base_pose((0.0, 0.0, 0.0))
    x0 = arm.poses(start, base0).end_effectors[0]
    circle = SpatialCircle(x0, x0 + np.array([0.0, 0.05, 0.0]), [1.0, 0.0, 0.0], 2.0)
    run = track_spatial(arm, circle, start, TrackingSettings(cycles=2, period=2.0, samples_per_cycle=40), base0=base0)
    assert run.success and run.task == "pose" and run.max_tracking_error < 1e-9
    traj = run.trajectory
    q = arm.configuration(traj.theta, np.concatenate([traj.base_position, traj.base_attitude], 1))
    frame = arm.model.getFrameId("tool0")
    turns = []
    for qk in q:
        pin.framesForwardKinematics(arm.model, arm.data, qk)
        turns.append(arm.data.oMf[frame].rotation.copy())
    drift = [np.linalg.norm(pin.log3(turns[0].T @ r)) for r in turns]
    assert max(drift) < 1e-9
    assert np.max(run.joint_drift_per_cycle) > 1e-6  # a circle, no loop's image: the joints need not come back
