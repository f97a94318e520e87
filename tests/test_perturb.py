"""Test-time perturbations change what the wrist camera sees or what the scene holds."""

import json

import numpy as np
import pytest

from srlab.build import make_robot
from srlab.config import group_options
from srlab.geometry import compose
from srlab.operator import ScriptedOperator
from srlab.perturb import (DISTRACTOR_COLOURS, DISTRACTOR_PREFIX, DISTRACTOR_SHAPES,
                           Disturbance, Perturbations)
from srlab.seeding import demo_rng, eval_rng, generator

from conftest import run_srlab, typed_config


def _perturbed(world, *overrides):
    cfg, task, plain = world(*overrides)
    robot = make_robot(cfg.robot, task, distractors=Perturbations.shapes_for(cfg.eval))
    return cfg, task, plain, robot, Perturbations(cfg.eval, task, robot)


@pytest.mark.parametrize("task_name", group_options("task"))
def test_distractors_join_the_scene_apart_from_the_task_objects(world, task_name):
    cfg, task, plain, robot, perturb = _perturbed(world, f"task={task_name}", "eval.distractors=4")
    try:
        placement = perturb.placement(0)
        # The task's own objects are drawn exactly as without distractors.
        same = task.sample_placement(eval_rng(cfg.eval.seed, 0))
        for body, pose in same.items():
            np.testing.assert_array_equal(placement[body], pose)
        names = [f"{DISTRACTOR_PREFIX}{i}" for i in range(4)]
        assert set(placement) == set(same) | set(names)
        robot.reset(placement)
        for name in names:
            xy = robot.body_pose(name)[:2]
            for o in task.objects:
                assert np.linalg.norm(xy - robot.body_pose(o.body)[:2]) > o.radius
        for _ in range(10):
            robot.step(np.zeros(5))
        assert robot.warnings() == {}
        plain.reset(same)
        assert np.abs(robot.observe().astype(int) - plain.observe().astype(int)).sum() > 0
        overview = robot.render().astype(int) - plain.render().astype(int)
        assert (np.abs(overview).sum(axis=2) > 30).sum() > 100
    finally:
        robot.close()


def test_distractor_colours_are_used_by_no_task(world):
    for task_name in group_options("task"):
        _, _, robot = world(f"task={task_name}")
        m = robot.model
        colours = [m.mat_rgba[i, :3] for i in range(m.nmat)]
        colours += [m.geom_rgba[i, :3] for i in range(m.ngeom) if m.geom_matid[i] < 0]
        for rgb in DISTRACTOR_COLOURS:
            distance = min(np.linalg.norm(np.asarray(rgb) - c) for c in colours)
            assert distance > 0.2, (task_name, rgb)
    assert len({s.geom for s in DISTRACTOR_SHAPES}) >= 5


def test_moved_lighting_changes_the_wrist_image_not_the_scene(world):
    cfg, task, plain, robot, perturb = _perturbed(world, "eval.lighting.moved=true")
    try:
        placement = perturb.placement(0)
        robot.reset(placement)
        plain.reset(placement)
        np.testing.assert_array_equal(robot.data.qpos, plain.data.qpos)
        diff = np.abs(robot.observe().astype(int) - plain.observe().astype(int)).mean()
        assert diff > 3, diff
    finally:
        robot.close()


def _do_stage(robot, task, demo, j, disturbance):
    robot.move_to(compose(robot.body_pose(demo.references[j]), demo.bottleneck_offsets[j]))
    disturbance.stage_starts(j)
    for action in demo.interaction_actions[j]:
        robot.step(action)
    return disturbance.stage_ended(j)


@pytest.mark.parametrize("task_name", ["cup", "stack", "push", "hammer"])
def test_disturbance_undoes_a_completed_stage_once(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    robot.reset(task.sample_placement(eval_rng(cfg.eval.seed, 0)))
    disturbance = Disturbance(task, robot, generator(0, 9, 0))
    disturbance.after_stage = 1 if task.num_stages > 2 else 0
    for j in range(disturbance.after_stage):
        assert _do_stage(robot, task, demo, j, disturbance) is None
    j = disturbance.after_stage
    record = _do_stage(robot, task, demo, j, disturbance)
    assert record is not None and record["after_stage"] == j
    assert task.progress(robot) < j + 1 == record["after_stage"] + 1
    assert record["progress_after"] == task.progress(robot)
    assert not robot.closed and record["objects"]
    for _ in range(30):  # the moved object comes to rest, nothing blows up
        robot.step(np.zeros(5))
    assert task.progress(robot) <= j and robot.warnings() == {}
    # Only once per episode.
    assert _do_stage(robot, task, demo, j, disturbance) is None


def test_perturbed_evaluation_runs_end_to_end(tmp_path):
    common = ("budget=smoke", "logger=none", f"hydra.run.dir={tmp_path}", "eval.videos=1")
    assert run_srlab(*common).returncode == 0
    result = run_srlab("phase=eval", *common, "eval.distractors=3", "eval.lighting.moved=true",
                       "eval.disturbance=true")
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["perturbations"]["distractors"] == 3 and r["perturbations"]["lighting_moved"]
    assert {"disturbed_episodes", "recovered"} <= set(r["perturbations"])
    assert all("disturbance" in e for e in r["per_episode"])


def test_bad_distractor_count_is_one_line():
    with pytest.raises(Exception, match="eval.distractors"):
        typed_config("eval.distractors=-1")
