"""A method added from outside srlab through the method interface, evaluated by the unchanged
evaluation: it drives the gripper to where the demo's bottlenecks were in the world (from its
own pose alone, no camera) and replays each interaction there."""

import json
import os
from pathlib import Path

import numpy as np

from srlab.evaluation.evaluate import run_episode
from srlab.evaluation.policy import Act, Observation
from srlab.learning.labels import reach_velocity, relative_bottleneck, velocity_limits
from srlab.methods.method import Method
from srlab.sim.geometry import pose_error

from conftest import run_srlab
from truth import scripted_demo


class DemoPoses:
    """The policy: stage by stage, the proportional law to the demo's bottleneck pose (world
    frame, as recorded in the demo's scene), then that stage's interaction."""

    def __init__(self, demo, labels, limits):
        self.demo, self.labels, self.limits = demo, labels, limits
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]

    def reset(self) -> None:
        self.stage = 0

    def act(self, observation: Observation) -> Act:
        j, goal = self.stage, self.demo.bottleneck_poses[self.stage]
        position, yaw = pose_error(observation.pose, goal)
        if position > 5e-4 or yaw > np.radians(0.5):
            velocity = reach_velocity(relative_bottleneck(observation.pose, goal), self.labels,
                                      self.limits)[0]
            return Act(np.append(velocity, self.grips[j]), stage=j, info={"to_go_mm": 1e3 * position})
        self.stage += 1
        return Act(self.demo.interaction_actions[j], stage=j, replay=True,
                   done=self.stage == self.demo.num_stages)


class DemoPosesMethod(Method):
    """The method: the demo, nothing collected or trained."""

    def policy(self, cfg, task, robot, run_dir, demo):
        limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
        return DemoPoses(demo, cfg.labels, limits)


def test_the_toy_solves_the_demo_scene_through_the_evaluation(world):
    cfg, task, robot = world("task=cup")
    demo = scripted_demo(task, robot)
    policy = DemoPosesMethod(cfg.method).policy(cfg, task, robot, None, demo)
    record = run_episode(task, robot, policy, demo, demo.placement, 600)
    assert record["success"] and record["end"] == "done" and record["first_failure"] is None
    assert [a["stage"] for a in record["alignments"]] == [0, 1]
    assert all(a["inside_tolerance"] and a["position_error_mm"] < 1 for a in record["alignments"])


def test_the_main_job_runs_the_toy_method_from_its_config(tmp_path):
    here = Path(__file__).resolve().parent
    env = {"PYTHONPATH": os.pathsep.join([str(here), str(here.parent),
                                          os.environ.get("PYTHONPATH", "")])}
    method = ("method._target_=test_toy_method.DemoPosesMethod", "method.name=demo_poses")
    common = ("budget=smoke", "logger=none", "eval.videos=0", "eval.episodes=3")
    refused = run_srlab(*common, *method, "phase=collect", f"hydra.run.dir={tmp_path}", env=env)
    assert refused.returncode != 0
    assert "method demo_poses has no collect phase" in refused.stderr
    result = run_srlab(*common, *method, f"hydra.run.dir={tmp_path}", env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == "demo_poses" and set(r["wall_time_s"]) == {"demo", "eval"}
    assert "collection" not in r and "training" not in r and r["paper_success_rate"] is None
    assert r["effort"]["demonstrations"] == 1 and r["effort"]["datapoints"] == 0
    assert r["effort"]["operator_demo_s"] == r["demo"]["steps"] / 20 > 0
    assert len(r["per_episode"]) == 3
    # New placements: the demo's world poses are off the true bottlenecks, and the records say
    # by how much wherever the toy replayed.
    for episode in r["per_episode"]:
        assert episode["success"] or episode["first_failure"] is not None
        for a in episode["alignments"]:
            assert a["position_error_mm"] >= 0
    assert "| cup | demo_poses |" in result.stdout
