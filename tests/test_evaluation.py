"""Evaluation: deterministic per-episode records, and a physics error fails one episode only.

The learned networks are stood in for by :class:`TrueBottleneckController`, which reads the
simulator: evaluation itself (test configurations, the decide/replay loop, the judging) is what
these tests are about, and with it stages really complete.
"""

import numpy as np

from srlab.demonstration.operator import ScriptedOperator
from srlab.evaluation.controller import Decision
from srlab.evaluation.evaluate import evaluate
from srlab.seeding import demo_rng
from srlab.sim.geometry import world_to_gripper, wrap_angle
from srlab.sim.robot import PhysicsError

MAX_STEPS = 400


class TrueBottleneckController:
    """The controller interface of :class:`srlab.evaluation.controller.SelfReplayController`, from the
    simulator's truth: the stage is what the scene shows done, the reaching command is the
    straight line at the limits to that stage's true bottleneck (as ``move_to`` drives; taken
    when the stage is first seen, and again after each replay), and the bottleneck is
    "reached" once the gripper has settled on it.

    ``follow_scene=False``: the stage is instead the number of interactions replayed so far,
    so the controller never notices that a stage was undone. ``idle_episodes``: in those
    episodes (counted by :meth:`reset`) it holds still and never reaches anything.
    """

    def __init__(self, task, robot, demo, follow_scene: bool = True, idle_episodes=()):
        self.task, self.robot, self.demo = task, robot, demo
        self.follow_scene, self.idle_episodes = follow_scene, set(idle_episodes)
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]
        self.episode, self.replays, self.settling, self.goal = -1, 0, 0, None

    def reset(self) -> None:
        self.episode, self.replays, self.settling, self.goal = self.episode + 1, 0, 0, None

    def replayed(self, stage: int) -> None:
        self.replays, self.goal = self.replays + 1, None

    def interaction(self, stage: int) -> np.ndarray:
        return self.demo.interaction_actions[stage]

    def decide(self, image, height=None) -> Decision:
        robot, last = self.robot, self.demo.num_stages - 1
        done = self.task.progress(robot) if self.follow_scene else self.replays
        j = min(done, last)
        if self.episode in self.idle_episodes:
            return Decision(j, False, np.zeros(4), self.grips[j], 1.0, 0.0)
        if self.goal is None or self.goal[0] != j:
            goal = self.demo.true_bottleneck(robot, j)
            goal[:3] = np.clip(goal[:3], robot.cfg.workspace_low, robot.cfg.workspace_high)
            self.goal, self.settling = (j, goal), 0
        goal = self.goal[1]
        delta = goal - robot.target
        delta[3] = wrap_angle(delta[3])
        if np.abs(delta).max() > 1e-9:
            world = delta / (robot.steps_to(goal) * robot.dt)
            return Decision(j, False, world_to_gripper(world, robot.pose()[3]), self.grips[j],
                            1.0, 0.0)
        error = robot.pose() - goal
        settled = ((np.linalg.norm(error[:3]) < robot.cfg.settle_tolerance
                    and abs(wrap_angle(error[3])) < 1e-3)
                   or self.settling >= robot.cfg.max_settle_steps)
        self.settling += 1
        return Decision(j, bool(settled), np.zeros(4), self.grips[j], 1.0, float(settled))


def scripted_demo(task, robot, seed: int = 0):
    return ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(seed)))


def test_same_controller_same_test_set_same_episode_records(world):
    cfg, task, robot = world("task=cup")
    demo = scripted_demo(task, robot)
    first = evaluate(task, robot, TrueBottleneckController(task, robot, demo), 2,
                     cfg.eval.seed, MAX_STEPS)
    assert [r["success"] for r in first] == [True, True]
    assert all(len(r["alignments"]) == task.num_stages for r in first)
    # The same robot after other use, and a fresh one: nothing carries over into an episode.
    rng = np.random.default_rng(5)
    for _ in range(20):
        robot.step(np.append(rng.uniform(-0.1, 0.1, 4), 1.0))
    again = evaluate(task, robot, TrueBottleneckController(task, robot, demo), 2,
                     cfg.eval.seed, MAX_STEPS)
    _, _, fresh_robot = world("task=cup")
    fresh = evaluate(task, fresh_robot, TrueBottleneckController(task, fresh_robot, demo), 2,
                     cfg.eval.seed, MAX_STEPS)
    assert again == first
    assert fresh == first
    # Another test set gives other records (the comparison above can tell them apart).
    other = evaluate(task, robot, TrueBottleneckController(task, robot, demo), 2,
                     cfg.eval.seed + 1, MAX_STEPS)
    assert [r["alignments"] for r in other] != [r["alignments"] for r in first]


class _FailingRobot:
    """The robot, except that its ``fail_at``-th step of episode ``episode`` (counted by
    resets) raises PhysicsError after stepping, as the backend's own check does."""

    def __init__(self, robot, episode: int, fail_at: int):
        self._robot, self._episode, self._fail_at = robot, episode, fail_at
        self._resets = 0

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def reset(self, *args, **kwargs):
        self._resets += 1
        return self._robot.reset(*args, **kwargs)

    def step(self, action):
        self._robot.step(action)
        if self._resets - 1 == self._episode and self._robot.steps == self._fail_at:
            raise PhysicsError("simulation state is NaN or infinite")


def test_a_physics_error_fails_its_episode_and_evaluation_goes_on(world):
    cfg, task, robot = world("task=cup")
    demo = scripted_demo(task, robot)
    clean = evaluate(task, robot, TrueBottleneckController(task, robot, demo), 2,
                     cfg.eval.seed, MAX_STEPS)
    assert clean[0]["success"]
    failing = _FailingRobot(robot, episode=0, fail_at=5)
    records = evaluate(task, failing, TrueBottleneckController(task, robot, demo), 2,
                       cfg.eval.seed, MAX_STEPS)
    assert [r["test_config"] for r in records] == [0, 1]
    broken = records[0]
    assert broken["success"] is False and broken["stages_completed"] == 0
    assert broken["end"].startswith("physics") and broken["steps"] == 5
    # The next episode runs as it would have without the error.
    assert records[1] == clean[1] and records[1]["success"]
