"""Failure attribution: ground-truth parts of the controller (eval.oracle) and the first
failure of every episode."""

import json
import math

import numpy as np
import pytest

from srlab.demonstration.operator import ScriptedOperator
from srlab.demonstration.oracle import run_oracle
from srlab.evaluation.attribution import first_failure
from srlab.evaluation.evaluate import evaluate
from srlab.learning.labels import reach_velocity, relative_bottleneck, velocity_limits
from srlab.methods.oracle_parts import OracleParts
from srlab.methods.self_replay import make_controller
from srlab.seeding import demo_rng, eval_rng
from srlab.sim.geometry import wrap_angle

from conftest import SMOKE_RUN, copy_run, run_srlab

ALL = ("stage", "reach", "reached")


def _oracle_controller(cfg, task, robot, demo, parts=ALL, policy=None):
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    return OracleParts(make_controller(cfg, policy, demo), parts, task, robot, cfg.labels, limits)


@pytest.mark.parametrize("overrides", [("task=cup",), ("task=insert",), ("task=stack", "task.stages=2")],
                         ids=["cup", "insert", "stack-2"])
def test_with_every_part_replaced_evaluation_is_the_oracle_check(world, overrides):
    cfg, task, robot = world(*overrides)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    records = evaluate(task, robot, _oracle_controller(cfg, task, robot, demo), demo, 2, 1000,
                       task.cfg.max_episode_steps)
    oracle = run_oracle(task, robot, demo, 2, 1000)
    assert [r["success"] for r in records] == [r["success"] for r in oracle] == [True, True]
    assert all(r["first_failure"] is None for r in records)
    for r in records:  # replayed inside the tolerance, every stage once
        assert [a["stage"] for a in r["alignments"]] == list(range(task.num_stages))
        assert all(a["inside_tolerance"] for a in r["alignments"])
        assert len(r["start_turn_deg"]) == task.num_stages
    # the turn each stage began with, as the true poses give it: here stage 0's from home
    robot.reset(task.sample_placement(eval_rng(1000, 1)))
    home_turn = math.degrees(wrap_angle(demo.true_bottleneck(robot, 0)[3] - robot.pose()[3]))
    assert records[1]["start_turn_deg"][0] == pytest.approx(home_turn, abs=1e-6)


class _Still:
    """A stand-in policy: stage 0, no motion, reached never."""

    def predict(self, image, dz=None):
        return {"stage_probs": np.array([[1.0, 0.0]]), "action": np.zeros((1, 2, 4)),
                "reached_prob": np.zeros((1, 2))}


def test_an_oracle_reach_drives_the_proportional_law_to_the_true_bottleneck(world):
    cfg, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    controller = _oracle_controller(cfg, task, robot, demo, ("reach",), policy=_Still())
    robot.reset(task.sample_placement(np.random.default_rng(3)))
    decision = controller.decide(robot.observe(), height=robot.pose()[2])
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    expected = reach_velocity(relative_bottleneck(robot.pose(), demo.true_bottleneck(robot, 0)),
                              cfg.labels, limits)[0]
    np.testing.assert_allclose(decision.velocity, expected)
    assert decision.stage == 0 and not decision.reached  # the learned parts stay learned
    # ...and the learned reached classifier, which never fires, is what ends the episode.
    record = evaluate(task, robot, controller, demo, 1, 1000, 120)[0]
    assert not record["success"]
    assert record["first_failure"]["kind"] == "missed_inside_tolerance"
    assert record["first_failure"]["stage"] == 0


def test_oracle_parts_on_the_command_line_are_recorded_and_not_the_main_evaluation(
        finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before = (run_dir / "results.json").read_bytes()
    result = run_srlab("phase=eval", *SMOKE_RUN, "eval.oracle=[stage,reach,reached]",
                       "eval.episodes=3", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    oracle = run_srlab("phase=oracle", *SMOKE_RUN, "eval.episodes=3", f"hydra.run.dir={run_dir}")
    assert oracle.returncode == 0, oracle.stderr[-2000:]
    replaced = json.loads((run_dir / "evals" / "001" / "record.json").read_text())
    check = json.loads((run_dir / "evals" / "002" / "record.json").read_text())
    assert replaced["oracle_parts"] == list(ALL) and not replaced["main"]
    assert [e["success"] for e in replaced["per_episode"]] == \
        [e["success"] for e in check["per_episode"]] == [True] * 3
    assert (run_dir / "results.json").read_bytes() == before
    summary = run_srlab(str(run_dir), module="srlab.evaluation.summary")
    assert "| oracle=stage+reach+reached | 1000 x 3 |" in summary.stdout
    assert "First failures" in summary.stdout
    bad = run_srlab("phase=eval", *SMOKE_RUN, "eval.oracle=[stages]", f"hydra.run.dir={run_dir}")
    assert bad.returncode == 2 and "eval.oracle" in bad.stderr


def _step(step, stage=0, true_stage=0, inside=False, fired=False, speed=0.5, mm=20.0):
    return {"step": step, "stage": stage, "true_stage": true_stage, "inside": inside,
            "fired": fired, "speed": speed, "position_mm": mm, "yaw_deg": 1.0}


def _replay(stage, step, inside, progress_after):
    return {"stage": stage, "step": step, "inside_tolerance": inside,
            "progress_after": progress_after, "position_error_mm": 1.0 if inside else 9.0,
            "yaw_error_deg": 0.5}


def test_first_failure_names_what_went_wrong_first():
    assert first_failure([_step(0)], [], "done", True) is None
    # The stage network reads stage 1 for five steps running while the scene is at stage 0.
    trace = [_step(t, stage=1 if t >= 3 else 0) for t in range(10)]
    assert first_failure(trace, [], "step_limit", False) == \
        {"kind": "stage_wrong", "stage": 0, "decided": 1, "step": 3}
    # r_0 fires outside the tolerance and the grasp fails; inside, the interaction is to blame.
    for inside, kind in ((False, "fired_outside_tolerance"), (True, "replay_failed_inside_tolerance")):
        trace = [_step(0), _step(1, fired=True, inside=inside)]
        failure = first_failure(trace, [_replay(0, 1, inside, 0)], "step_limit", False)
        assert failure["kind"] == kind and failure["stage"] == 0 and failure["step"] == 1
    # A good replay of stage 0, then inside stage 1's tolerance for 10 steps without firing.
    trace = [_step(0, fired=True, inside=True)] + \
        [_step(t, stage=1, true_stage=1, inside=t >= 5) for t in range(1, 20)]
    failure = first_failure(trace, [_replay(0, 0, True, 1)], "step_limit", False)
    assert failure == {"kind": "missed_inside_tolerance", "stage": 1, "step": 5}
    # Outside the tolerance, commanding almost nothing for 10 steps: a stall.
    trace = [_step(t, speed=0.01 if t >= 2 else 0.5) for t in range(15)]
    assert first_failure(trace, [], "step_limit", False)["kind"] == "reach_stalled"
    # Moving, never there before the step limit.
    assert first_failure([_step(t) for t in range(15)], [], "step_limit", False)["kind"] == \
        "reach_timeout"
    assert first_failure([_step(0)], [], "physics: nan", False)["kind"] == "physics"
    # After a good grasp the scene falls back to stage 0 while reaching stage 1: a drop, even
    # though the stage network then disagrees with the scene too.
    trace = [_step(0, fired=True, inside=True)] + \
        [_step(t, stage=1, true_stage=1 if t < 8 else 0) for t in range(1, 20)]
    failure = first_failure(trace, [_replay(0, 0, True, 1)], "step_limit", False)
    assert failure["kind"] == "dropped_while_reaching" and failure["stage"] == 1
    assert failure["step"] == 8
