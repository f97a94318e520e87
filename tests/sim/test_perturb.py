"""Test-time perturbations change what the wrist camera sees or what the scene holds."""

import json

import numpy as np
import pytest

from srlab.config import group_options
from srlab.demonstration.operator import ScriptedOperator
from srlab.evaluation.evaluate import evaluate
from srlab.evaluation.results import disturbance_summary
from srlab.seeding import demo_rng, eval_rng, generator
from srlab.sim.build import make_robot
from srlab.sim.geometry import compose
from srlab.sim.perturb import (DISTRACTOR_COLOURS, DISTRACTOR_PREFIX, DISTRACTOR_SHAPES,
                           Disturbance, Perturbations)

from conftest import run_srlab, typed_config
from truth import TrueBottleneckController, scripted_demo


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
        # Footprints apart: neither a task object's nor another distractor's disc is touched.
        footprints = [(robot.body_pose(o.body)[:2], o.radius, o.body) for o in task.objects]
        for name, shape in zip(names, perturb.shapes):
            xy = robot.body_pose(name)[:2]
            for centre, radius, other in footprints:
                assert np.linalg.norm(xy - centre) >= radius + shape.radius, (name, other)
            footprints.append((xy, shape.radius, name))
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


def test_perturbed_evaluation_runs_from_the_command_line_and_records_each_disturbance(tmp_path):
    common = ("budget=smoke", "logger=none", f"hydra.run.dir={tmp_path}", "eval.videos=1")
    assert run_srlab(*common).returncode == 0
    result = run_srlab("phase=eval", *common, "eval.distractors=3", "eval.lighting.moved=true",
                       "eval.disturbance=true")
    assert result.returncode == 0, result.stderr[-2000:]
    # Wherever the run keeps its evaluation records, one holds the perturbed evaluation's
    # episodes, each with what its disturbance did.
    perturbed = []
    for path in tmp_path.rglob("*.json"):
        record = json.loads(path.read_text())
        episodes = record.get("per_episode") if isinstance(record, dict) else None
        if episodes and all("disturbance" in e for e in episodes):
            perturbed.append(episodes)
    assert perturbed and all(len(episodes) == 2 for episodes in perturbed)


def _disturbed_evaluation(world, episodes, **controller):
    cfg, task, robot = world("task=cup", "eval.disturbance=true")
    demo = scripted_demo(task, robot)
    perturbations = Perturbations(cfg.eval, task, robot)
    records = evaluate(task, robot, TrueBottleneckController(task, robot, demo, **controller),
                       demo, episodes, cfg.eval.seed, 500, perturbations=perturbations)
    disturbed = [r for r in records if r["disturbance"]]
    return records, disturbed, disturbance_summary(records)


def test_a_disturbance_fires_after_a_completed_stage_and_recovered_counts_its_successes(world):
    """cup's first stage (the grasp) is the only one before the last: the disturbance drops
    the cup after it, in every episode where it completed; a controller that reads the stage
    from the scene grasps it again and succeeds, so recovered = disturbed."""
    records, disturbed, recovered = _disturbed_evaluation(world, 3, idle_episodes={1})
    assert [r["disturbance"] is not None for r in records] == [True, False, True]
    idle = records[1]
    assert idle["stages_completed"] == 0 and not idle["success"] and idle["alignments"] == []
    for r in disturbed:
        fired = r["disturbance"]
        assert fired["after_stage"] == 0 and fired["progress_after"] == 0 and "cup" in fired["objects"]
        # The grasp was replayed again after the drop, then the place.
        assert [a["stage"] for a in r["alignments"]] == [0, 0, 1]
        assert fired["step"] < r["alignments"][1]["step"]
    assert len(disturbed) == 2 and all(r["success"] for r in disturbed)
    assert recovered == {"disturbed_episodes": 2, "recovered": 2}


def test_a_controller_blind_to_the_disturbance_is_disturbed_but_not_recovered(world):
    records, disturbed, recovered = _disturbed_evaluation(world, 2, follow_scene=False)
    assert len(disturbed) == 2 and recovered == {"disturbed_episodes": 2, "recovered": 0}
    for r in records:
        assert [a["stage"] for a in r["alignments"]] == [0, 1]  # placed an empty grip
        assert r["end"] == "done" and not r["success"]


def test_bad_distractor_count_is_one_line():
    with pytest.raises(Exception, match="eval.distractors"):
        typed_config("eval.distractors=-1")
