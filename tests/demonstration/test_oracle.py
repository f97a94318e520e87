"""The premise holds: true bottleneck + replayed interaction solves new configurations."""

import pytest

from srlab.config import group_options
from srlab.demonstration.operator import ScriptedOperator
from srlab.demonstration.oracle import run_oracle
from srlab.evaluation.results import summarize
from srlab.seeding import demo_rng


@pytest.mark.parametrize("task_name", group_options("task"))
def test_oracle_solves_test_configurations(world, task_name):
    cfg, task, robot = world(f"task={task_name}")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    assert demo.success
    records = run_oracle(task, robot, demo, episodes=8, eval_seed=cfg.eval.seed)
    assert summarize(records)["success_rate"] >= 0.95, records


def test_large_bottleneck_errors_break_the_oracle(world):
    cfg, task, robot = world("task=stack")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    records = run_oracle(task, robot, demo, episodes=6, eval_seed=cfg.eval.seed,
                         position_error=0.04)
    assert summarize(records)["success_rate"] <= 0.5
