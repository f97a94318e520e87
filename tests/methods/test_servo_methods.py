"""The one-demonstration servoing baselines, FlowControl and SIFT (srlab/methods/servo.py and
beside it): their geometry on synthetic data, their estimates in the demo's own scene, and
both methods run by the main job through the unchanged evaluation."""

import json
import math

import cv2
import numpy as np
import pytest

from srlab.app import run
from srlab.config import ConfigError
from srlab.evaluation.policy import Observation
from srlab.methods.method import make_method
from srlab.methods.servo import StageGoal
from srlab.methods.servo_geometry import (
    WristCamera, apply, fit_rigid_ransac, kabsch, similarity_to_transform,
)
from srlab.methods.sift import SiftEstimator, fit_similarity
from srlab.sim.geometry import compose, relative

from conftest import run_srlab, typed_config
from truth import scripted_demo

METHODS = ("flowcontrol", "sift")
# The wrist camera's model as srlab/sim/robots/gripper.xml mounts it, for the synthetic tests.
CAMERA = WristCamera(64, 100.0, np.array([[0.0, 1, 0, -0.04], [-1, 0, 0, 0.05], [0, 0, 1, 0.09],
                                          [0, 0, 0, 1]]))


def rigid(yaw: float, axis_tilt: float, shift) -> np.ndarray:
    """(4, 4) a rotation by ``yaw`` about an axis tilted ``axis_tilt`` rad off z, then ``shift``."""
    axis = np.array([math.sin(axis_tilt), 0.0, math.cos(axis_tilt)])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + math.sin(yaw) * k + (1 - math.cos(yaw)) * k @ k
    out[:3, 3] = shift
    return out


def test_the_rigid_fit_recovers_a_known_transform_through_outliers():
    rng = np.random.default_rng(0)
    truth = rigid(0.3, 0.4, [0.02, -0.015, 0.03])
    source = rng.uniform([-0.05, -0.05, -0.2], [0.05, 0.05, -0.1], size=(300, 3))
    target = apply(truth, source) + rng.normal(0, 0.0005, size=source.shape)
    outliers = rng.random(len(source)) < 0.35
    target[outliers] += rng.uniform(-0.05, 0.05, size=(outliers.sum(), 3))
    np.testing.assert_allclose(kabsch(source[~outliers], apply(truth, source[~outliers])),
                               truth, atol=1e-9)
    plain = kabsch(source, target)  # what the outliers do to a fit that trusts every point
    assert np.linalg.norm(plain[:3, 3] - truth[:3, 3]) > 0.003
    fit, inliers = fit_rigid_ransac(source, target, rng, iterations=64, inlier_distance=0.003)
    assert np.linalg.norm(fit[:3, 3] - truth[:3, 3]) < 0.0005
    angle = math.acos(np.clip((np.trace(fit[:3, :3].T @ truth[:3, :3]) - 1) / 2, -1, 1))
    assert math.degrees(angle) < 0.3
    assert (inliers & outliers).sum() < 0.05 * outliers.sum() and inliers[~outliers].mean() > 0.95


def test_the_similarity_of_a_planar_view_gives_the_camera_motion_back():
    """Project a plane into a goal camera and a live camera at a known pose from it; the 2-D
    similarity between the two views reads back that pose and, through the mount, the
    gripper's offset to the goal."""
    goal_depth = 0.15
    truth = rigid(0.2, 0.0, [0.012, -0.008, -0.02])  # the goal camera in the live one
    rng = np.random.default_rng(1)
    plane = np.column_stack([rng.uniform(-0.08, 0.08, (40, 2)), np.full(40, -goal_depth)])

    def project(points):
        return np.column_stack([CAMERA.centre + CAMERA.focal * points[:, 0] / -points[:, 2],
                                CAMERA.centre - CAMERA.focal * points[:, 1] / -points[:, 2]])

    matrix, _ = cv2.estimateAffinePartial2D(project(plane), project(apply(truth, plane)))
    np.testing.assert_allclose(similarity_to_transform(matrix, CAMERA, goal_depth), truth,
                               atol=1e-6)
    gripper = CAMERA.mount @ truth @ np.linalg.inv(CAMERA.mount)
    np.testing.assert_allclose(CAMERA.gripper_offset(truth), [*gripper[:3, 3], 0.2], atol=1e-9)
    # And the pinhole's back-projection is the projection's inverse.
    back = CAMERA.backproject(project(plane), np.full(40, goal_depth))
    np.testing.assert_allclose(back, plane, atol=1e-12)


def test_the_similarity_fit_recovers_a_warp_of_a_rendered_wrist_frame(world):
    cfg, task, robot = world("task=stack", "method=sift", "method.mark=false")
    robot.reset(task.sample_placement(np.random.default_rng(0)))
    image = robot.observe()
    c = CAMERA.centre
    truth = cv2.getRotationMatrix2D((c, c), 8.0, 1.1)  # 8 degrees anticlockwise on the screen
    truth[:, 2] += [2.0, -3.0]
    warped = cv2.warpAffine(image, truth, (64, 64), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
    whole = np.ones(image.shape[:2], bool)
    estimator = SiftEstimator(cfg.method, robot, [StageGoal(image, whole.astype(np.float32),
                                                            whole, np.zeros(4))])
    goal, live = estimator.matches(0, warped)
    fit, inliers = fit_similarity(goal, live, cfg.method.ransac_threshold)
    assert inliers >= 10
    # (a similarity [[s c, -s r, tx], [s r, s c, ty]]: rotation positive from +u toward +v)
    scale, angle = math.hypot(fit[0, 0], fit[1, 0]), math.atan2(fit[1, 0], fit[0, 0])
    assert scale == pytest.approx(1.1, abs=0.01)
    assert math.degrees(angle) == pytest.approx(-8.0, abs=0.5)
    centre = np.array([c, c, 1.0])
    np.testing.assert_allclose(fit @ centre, truth @ centre, atol=0.3)


@pytest.fixture
def demo_world(world):
    """(cfg, task, robot, demo, policy) for a method on a task, the demo's own scene."""

    def build(method: str, task_name: str = "cup"):
        cfg, task, robot = world(f"task={task_name}", f"method={method}")
        demo = scripted_demo(task, robot)
        return cfg, task, robot, demo, make_method(cfg).policy(cfg, task, robot, None, demo)

    return build


@pytest.mark.parametrize("method", METHODS)
def test_from_the_demos_own_bottleneck_the_replay_fires_at_once(demo_world, method):
    _, _, robot, demo, policy = demo_world(method)
    robot.reset(demo.placement, gripper_pose=demo.bottleneck_poses[0])
    policy.reset()
    act = policy.act(Observation(wrist=robot.observe(), pose=robot.pose(), step=0))
    assert act.replay and act.stage == 0 and not act.done
    np.testing.assert_array_equal(act.actions, demo.interaction_actions[0])
    assert act.info["estimate_mm"] < 1.0 and abs(act.info["estimate_yaw_deg"]) < 0.5
    assert policy.stage == 1  # open-loop: the next stage is next


def test_flowcontrols_estimate_points_back_to_the_bottleneck(demo_world):
    """From known offsets off the demo's bottleneck (fork: its yaw can be seen) the estimated
    bottleneck is where it really is, and the command heads there."""
    _, _, robot, demo, policy = demo_world("flowcontrol", "fork")
    for offset in ([0.012, -0.008, 0.01, 0.0], [0.0, 0.0, 0.0, 0.15]):
        robot.reset(demo.placement, gripper_pose=compose(demo.bottleneck_poses[0], offset))
        policy.reset()
        truth = relative(robot.pose(), demo.bottleneck_poses[0])
        act = policy.act(Observation(wrist=robot.observe(), pose=robot.pose(), step=0))
        estimate = policy.estimator.offset(0, robot.observe(), robot.pose()[2])
        np.testing.assert_allclose(estimate[:3], truth[:3], atol=0.003)
        assert estimate[3] == pytest.approx(truth[3], abs=math.radians(2))
        assert not act.replay and act.actions[0, :4] @ truth > 0


@pytest.mark.parametrize("method", METHODS)
def test_the_main_job_runs_the_method_demo_and_eval_only(tmp_path, method):
    cfg = typed_config("task=cup", f"method={method}", "budget=smoke", "logger=none",
                       "eval.videos=0", "eval.episodes=1")
    out = run(cfg, tmp_path)
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == method and set(r["wall_time_s"]) == {"demo", "eval"}
    assert "collection" not in r and not (tmp_path / "policy.ckpt").exists()
    assert r["episodes"] == 1 and r["config"]["method"]["name"] == method
    assert out["evaluation"] == "000"
    # A later evaluation needs no trained networks.
    again = run(typed_config("task=cup", f"method={method}", "budget=smoke", "logger=none",
                             "eval.videos=0", "eval.episodes=1", "phase=eval"), tmp_path)
    assert again["evaluation"] == "001"


@pytest.mark.parametrize("override,key", [
    ("method.flow=raft", "method.flow"), ("method.height=sky", "method.height"),
    ("method.min_inlier_fraction=2", "method.min_inlier_fraction"),
    ("method.gain_linear=0", "method.gain_linear"), ("method.upsample=0", "method.upsample")])
def test_bad_flowcontrol_values_fail_at_compose_time_naming_the_key(override, key):
    with pytest.raises(ConfigError, match=rf"^{key}:"):
        typed_config("method=flowcontrol", override)


def test_bad_sift_values_fail_at_compose_time_naming_the_key():
    with pytest.raises(ConfigError, match=r"^method.ratio:"):
        typed_config("method=sift", "method.ratio=1.5")
    with pytest.raises(Exception, match="ransac_iterations"):  # FlowControl's, not SIFT's
        typed_config("method=sift", "method.ransac_iterations=3")


def test_the_cli_composes_flowcontrol_and_refuses_a_collect_phase(tmp_path):
    common = ("task=cup", "method=flowcontrol", "budget=smoke", "logger=none", "eval.videos=0",
              "eval.episodes=1", f"hydra.run.dir={tmp_path}")
    refused = run_srlab(*common, "phase=collect")
    assert refused.returncode == 2 and "method flowcontrol has no collect phase" in refused.stderr
    result = run_srlab(*common)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((tmp_path / "results.json").read_text())["method"] == "flowcontrol"
    assert "| cup | flowcontrol |" in result.stdout


def test_the_wrist_depth_camera_sees_the_table_where_the_mount_puts_it(world):
    cfg, task, robot = world("task=cup")
    robot.reset({}, gripper_pose=np.array([0.0, 0.0, 0.15, 0.0]))  # objects at the keyframe
    camera = WristCamera.of(robot)
    np.testing.assert_allclose(camera.mount, CAMERA.mount, atol=1e-12)
    assert camera.focal == pytest.approx(CAMERA.focal)
    depth = robot.observe_depth()
    assert depth.shape == (cfg.robot.image_size,) * 2 and depth.dtype == np.float32
    # The table's pixels: the camera 0.09 m above the TCP, the TCP 0.15 m above the table.
    table = robot.pixel_bodies() == 0
    assert table.mean() > 0.5
    np.testing.assert_allclose(depth[table], 0.24, atol=1e-3)
