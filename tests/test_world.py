"""The simulated world is sound: scenes step cleanly, grasps hold by friction only."""

import numpy as np
import pytest

from srlab.config import group_options
from srlab.geometry import compose, relative

TASKS = group_options("task")


@pytest.mark.parametrize("task_name", TASKS)
def test_scene_steps_two_seconds_of_random_actions_cleanly(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    rng = np.random.default_rng(0)
    robot.reset(task.sample_placement(rng))
    limits = np.array([cfg.robot.max_linear_speed] * 3 + [cfg.robot.max_yaw_rate])
    for _ in range(int(2.0 * cfg.robot.control_hz)):
        velocity = rng.uniform(-1, 1, 4) * limits
        robot.step(np.append(velocity, float(rng.random() < 0.3)))
        assert np.isfinite(robot.data.qpos).all() and np.isfinite(robot.data.qvel).all()
    assert robot.sim_time == pytest.approx(2.0)
    assert robot.warnings() == {}


@pytest.mark.parametrize("task_name", TASKS)
def test_workspace_and_velocity_limits_are_enforced_by_the_backend(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    robot.reset(task.sample_placement(np.random.default_rng(1)))
    start = robot.pose()
    robot.step(np.array([10.0, 0, 0, 10.0, 0]))  # far beyond both limits
    moved = robot.target - start
    assert np.linalg.norm(moved[:3]) <= cfg.robot.max_linear_speed / cfg.robot.control_hz + 1e-9
    assert abs(moved[3]) <= cfg.robot.max_yaw_rate / cfg.robot.control_hz + 1e-9
    for _ in range(200):
        robot.step(np.array([0, 0, 1.0, 0, 0]))
    assert robot.pose()[2] <= cfg.robot.workspace_high[2] + 1e-3


def _grasp_and_lift(robot, task):
    robot.reset({"cup": np.array([0.05, 0.0, 0.04, 0.3]), "plate": np.array([-0.12, 0, 0.006, 0])})
    stage = task.stages[0]
    robot.move_to(compose(robot.body_pose("cup"), stage.bottleneck_offset))
    robot.move_to(robot.pose() + np.array([0, 0, -0.075, 0]))
    for _ in range(12):
        robot.step(np.array([0, 0, 0, 0, 1.0]))
    for _ in range(20):
        robot.step(np.array([0, 0, 0.1, 0, 1.0]))
    return robot.body_pose("cup")[2] - 0.04


def test_cup_is_lifted_by_friction(world):
    _, task, robot = world("task=cup")
    assert _grasp_and_lift(robot, task) > 0.08


def test_without_finger_friction_the_cup_cannot_be_lifted(world):
    _, task, robot = world("task=cup", "robot.finger_friction=0")
    assert _grasp_and_lift(robot, task) < 0.01


@pytest.mark.parametrize("task_name", TASKS)
def test_turning_the_whole_scene_about_the_vertical_leaves_the_wrist_image_alone(world, task_name):
    """The one demo scene never turns, so a world-fixed cue in the image (a light from one
    side shades an object's faces by their world direction) is fully confounded with the
    object's yaw there; at test the objects stand turned and a network that learnt the cue
    aims at the demo's world yaw. A wrist image may depend only on the pose relative to the
    objects: turn everything together and it must not change."""
    _, task, robot = world(f"task={task_name}")
    placement = task.sample_placement(np.random.default_rng(3))
    reference = task.stages[0].reference
    pivot = placement[reference]
    gripper = compose(pivot, task.stages[0].bottleneck_offset) + np.array([0.01, 0.0, 0.02, 0.3])
    robot.reset(placement, gripper)
    before = robot.observe().astype(float)
    turned = pivot + np.array([0, 0, 0, np.radians(50)])  # the pivot's frame, turned

    def turn(pose):
        return compose(turned, relative(pivot, pose))

    robot.reset({name: turn(p) for name, p in placement.items()}, turn(gripper))
    after = robot.observe().astype(float)
    # With the key light from one side, insert's image changed by up to 17 of 255 in a few
    # pixels: enough for its network to aim 30 to 60 degrees off on every turned placement.
    assert np.abs(after - before).max() <= 2
