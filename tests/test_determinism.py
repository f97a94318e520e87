"""Same seed, same everything; another seed, another placement."""

import numpy as np
import pytest

from srlab.config import group_options
from srlab.demonstration.demo import Demo, DemoFileError, file_sha256
from srlab.demonstration.operator import ScriptedOperator
from srlab.seeding import demo_rng, eval_rng


TASKS = group_options("task")


def _demo_file(world, path, seed, task_name="cup"):
    cfg, task, robot = world(f"task={task_name}", f"seed={seed}")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(seed)), seed)
    demo.save(path)
    return demo, robot


@pytest.mark.parametrize("task_name", TASKS)
def test_same_seed_same_demo_bytes_state_and_images(world, tmp_path, task_name):
    a, robot_a = _demo_file(world, tmp_path / "a.npz", 3, task_name)
    b, robot_b = _demo_file(world, tmp_path / "b.npz", 3, task_name)
    assert a.success
    assert file_sha256(tmp_path / "a.npz") == file_sha256(tmp_path / "b.npz")
    np.testing.assert_array_equal(a.trajectory["images"], b.trajectory["images"])
    np.testing.assert_array_equal(robot_a.data.qpos, robot_b.data.qpos)
    np.testing.assert_array_equal(robot_a.data.qvel, robot_b.data.qvel)


@pytest.mark.parametrize("task_name", TASKS)
def test_another_seed_gives_another_placement(world, task_name):
    _, task, _ = world(f"task={task_name}")
    first = task.sample_placement(demo_rng(0))
    second = task.sample_placement(demo_rng(1))
    for obj in task.objects:
        assert not np.allclose(first[obj.body], second[obj.body])


def test_test_configurations_never_repeat_the_demo_configuration(world):
    _, task, _ = world("task=cup")
    demo = task.sample_placement(demo_rng(1000))
    for i in range(20):
        test = task.sample_placement(eval_rng(1000, i))
        assert not np.allclose(demo["cup"], test["cup"])


@pytest.mark.parametrize("task_name", TASKS)
def test_placements_stay_in_the_area_and_apart(world, task_name):
    cfg, task, _ = world(f"task={task_name}")
    half = np.array(cfg.task.placement.size) / 2
    half_yaw = np.radians(cfg.task.placement.yaw_range_deg) / 2
    for i in range(50):
        placement = task.sample_placement(eval_rng(0, i))
        for obj in task.objects:
            pose = placement[obj.body]
            assert (np.abs(pose[:2] - cfg.task.placement.center) <= half).all()
            assert abs(pose[3]) <= half_yaw
        bodies = list(task.objects)
        for j, o1 in enumerate(bodies):
            for o2 in bodies[j + 1:]:
                gap = np.linalg.norm(placement[o1.body][:2] - placement[o2.body][:2])
                assert gap >= o1.radius + o2.radius


def test_demo_file_round_trip_and_refusals(world, tmp_path):
    demo, _ = _demo_file(world, tmp_path / "demo.npz", 0)
    loaded = Demo.load(tmp_path / "demo.npz", task="cup", num_stages=2)
    np.testing.assert_array_equal(loaded.bottleneck_offsets, demo.bottleneck_offsets)
    for a, b in zip(loaded.interaction_actions, demo.interaction_actions):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(DemoFileError, match="task 'cup'"):
        Demo.load(tmp_path / "demo.npz", task="stack")
    with pytest.raises(DemoFileError, match="2 stages"):
        Demo.load(tmp_path / "demo.npz", num_stages=4)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes((tmp_path / "demo.npz").read_bytes()[:500])
    with pytest.raises(DemoFileError, match="corrupt"):
        Demo.load(corrupt)
