"""The simulated world is sound: scenes step cleanly, grasps hold by friction only."""

import numpy as np
import pytest

from srlab.config import group_options
from srlab.sim.geometry import compose, relative, world_to_gripper, wrap_angle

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


def _push(robot, direction, steps):
    """Command ``direction`` (world frame, far beyond the limits) for ``steps`` control steps;
    returns the TCP positions and targets after each step."""
    poses, targets = [], []
    for _ in range(steps):
        velocity = world_to_gripper(np.asarray(direction, float), robot.pose()[3])
        robot.step(np.append(velocity, 0.0))
        poses.append(robot.pose())
        targets.append(robot.target.copy())
    return np.array(poses), np.array(targets)


@pytest.mark.parametrize("task_name", TASKS)
def test_workspace_box_holds_on_all_six_faces(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    low, high = np.array(cfg.robot.workspace_low), np.array(cfg.robot.workspace_high)
    robot.reset(task.sample_placement(np.random.default_rng(1)))
    speed = cfg.robot.max_linear_speed / cfg.robot.control_hz  # m per control step
    # Faces in an order that keeps the gripper clear of the objects: up, out to a corner
    # beyond the placement area, down there, then the far faces of x and y.
    faces = [(2, +1), (0, +1), (1, +1), (2, -1), (2, +1), (0, -1), (1, -1)]
    for axis, sign in faces:
        here = robot.pose()[axis]
        bound = high[axis] if sign > 0 else low[axis]
        steps = int(np.ceil(abs(bound - here) / speed)) + 20
        direction = np.zeros(4)
        direction[axis] = 10.0 * sign
        poses, targets = _push(robot, direction, steps)
        name = f"{'xyz'[axis]} {'high' if sign > 0 else 'low'}"
        # (The lag limit may leave the target where the TCP overshot: a nanometre.)
        assert (targets[:, :3] >= low - 1e-8).all() and (targets[:, :3] <= high + 1e-8).all(), name
        assert (poses[:, :3] >= low - 1e-3).all() and (poses[:, :3] <= high + 1e-3).all(), name
        # Pushed against the face, the target sits on it and the TCP comes to it.
        assert targets[-1, axis] == pytest.approx(bound, abs=1e-8), name
        assert poses[-1, axis] == pytest.approx(bound, abs=1e-3), name
    assert robot.warnings() == {}


@pytest.mark.parametrize("task_name", TASKS)
def test_velocity_limits_are_enforced_by_the_backend(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    robot.reset(task.sample_placement(np.random.default_rng(1)))
    dt = 1.0 / cfg.robot.control_hz
    linear, yaw = cfg.robot.max_linear_speed * dt, cfg.robot.max_yaw_rate * dt
    before = robot.target.copy()
    # Up and sideways at 10 m/s on every axis and 10 rad/s: the linear limit is on the
    # norm (not per axis) and the direction is kept.
    _, targets = _push(robot, [10.0, 10.0, 10.0, 10.0], 15)
    steps = np.diff(np.vstack([before, targets]), axis=0)
    steps[:, 3] = wrap_angle(steps[:, 3])
    norms = np.linalg.norm(steps[:, :3], axis=1)
    assert (norms <= linear + 1e-9).all()
    # From rest the first step is the full limit; later ones keep near it (the lag limit,
    # which stops a blocked gripper from winding up, takes a few per cent off).
    assert norms[0] == pytest.approx(linear, rel=1e-9)
    assert (norms > 0.9 * linear).all()
    np.testing.assert_allclose(steps[:, :3] / norms[:, None], 1 / np.sqrt(3), rtol=1e-3)
    assert (np.abs(steps[:, 3]) <= yaw + 1e-9).all()
    np.testing.assert_allclose(steps[:, 3], yaw, rtol=1e-6)
    # The gripper itself moves no faster than its target.
    poses = np.array([robot.pose()])
    more, _ = _push(robot, [-10.0, -10.0, 0.0, -10.0], 10)
    moved = np.linalg.norm(np.diff(np.vstack([poses, more]), axis=0)[:, :3], axis=1)
    assert (moved <= linear * 1.05).all(), moved.max() / linear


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


@pytest.mark.parametrize("task_name", ["fork", "cup"])
def test_a_held_object_stays_put_in_the_grasp_through_self_replay_returns(world, task_name):
    """Before the target moved smoothly and the noslip pass held the pads, the fork fell out
    within 17 stage-1 returns and the cup crept 7.5 mm down the pads in 20."""
    from srlab.collectors.collect import RandomCollector
    from srlab.sim.geometry import relative
    from srlab.demonstration.operator import ScriptedOperator
    from srlab.seeding import demo_rng

    cfg, task, robot = world(f"task={task_name}", "collector=random")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, None, 150, 0)
    robot.reset(demo.placement)
    robot.move_to(demo.bottleneck_poses[0])
    for action in demo.interaction_actions[0]:
        robot.step(action)
    held = demo.held[1]
    grasp = relative(robot.pose(), robot.body_pose(held))
    for k in range(20):
        robot.move_to(collector.sample_start(1, k))
        collector.return_to_bottleneck(demo.bottleneck_poses[1], 1.0)
    drift = relative(robot.pose(), robot.body_pose(held)) - grasp
    assert task.progress(robot) == 1 and np.linalg.norm(drift[:3]) < 0.001
    assert abs(drift[3]) < np.radians(1)


def test_a_supersampled_wrist_image_is_the_mean_of_the_finer_render(world):
    """robot.supersample=2: each pixel the mean of the 2x2 samples of a render at twice the
    size, so an edge moving a fraction of a pixel shifts its pixel's colour in between."""
    _, task, fine = world("task=cut", "robot.image_size=128", "robot.supersample=1")
    _, _, smooth = world("task=cut", "robot.supersample=2")
    placement = task.sample_placement(np.random.default_rng(0))
    gripper = compose(placement["knife"], task.stages[0].bottleneck_offset)
    for robot in (fine, smooth):
        robot.reset(placement, gripper)
    sharp, image = fine.observe().astype(float), smooth.observe()
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    expected = sharp.reshape(64, 2, 64, 2, 3).mean(axis=(1, 3))
    assert np.abs(image - expected).max() <= 0.5
    # Edges are blended: colours no single sample has.
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > len(np.unique(
        sharp[::2, ::2].reshape(-1, 3), axis=0))


@pytest.mark.parametrize("factor", [2, 3, 4])
def test_block_mean_is_the_rounded_mean_of_each_block(factor):
    from srlab.sim.robot import block_mean

    image = np.random.default_rng(factor).integers(0, 256, (16 * factor, 8 * factor, 3),
                                                    dtype=np.uint8)
    image[:factor, :factor] = 255  # (the largest sums)
    blocks = image.reshape(16, factor, 8, factor, 3).astype(float).mean(axis=(1, 3))
    assert (block_mean(image, factor) == np.floor(blocks + 0.5)).all()


def test_body_classes_name_each_pixel_by_the_first_group_that_shows_it(world):
    """The look-up table against the definition, pixel by pixel, on a view of every object
    (cut: knife, board and item, the table and the gripper's own fingers)."""
    _, task, robot = world("task=cut")
    placement = task.sample_placement(np.random.default_rng(0))
    robot.reset(placement, compose(placement["knife"], task.stages[0].bottleneck_offset))
    root = robot.pixel_bodies()
    names = [o.body for o in task.objects]
    groups = [names[:1], names[1:], names[:2]]  # (the first two overlap)
    ids = [{robot.model.body(b).id for b in g} for g in groups]
    expected = np.array([next((g + 1 for g in range(3) if r in ids[g]), 4 if r > 0 else 0)
                         for r in root.ravel()]).reshape(root.shape)
    assert len(np.unique(expected)) >= 3
    assert (robot.body_classes(groups, root) == expected).all()


@pytest.mark.parametrize("task_name", TASKS)
def test_every_object_is_a_group_of_its_own_where_it_was_placed(world, task_name):
    from srlab.collectors.collect import object_groups

    _, task, robot = world(f"task={task_name}")
    for seed in range(3):
        robot.reset(task.sample_placement(np.random.default_rng(seed)))
        assert object_groups(task, robot) == [[o.body] for o in task.objects]


def test_a_block_pushed_into_its_zone_is_one_group_with_it_and_the_held_are_none(world):
    from srlab.collectors.collect import object_groups

    _, task, robot = world("task=push")
    placement = task.sample_placement(np.random.default_rng(0))
    placement["block_1"] = placement["zone_1"].copy()
    placement["block_1"][2] = task.objects[0].rest_z
    robot.reset(placement)
    assert object_groups(task, robot) == [["block_1", "zone_1"], ["block_2"], ["zone_2"]]
    _, task, robot = world("task=cup")
    placement = task.sample_placement(np.random.default_rng(0))
    robot.reset(placement)
    assert _grasp_and_lift(robot, task) > 0.08
    assert object_groups(task, robot) == [["plate"]]
