"""Evaluation: deterministic per-episode records, and a physics error fails one episode only.

The learned networks are stood in for by :class:`truth.TrueBottleneckController`, which reads the
simulator: evaluation itself (test configurations, the decide/replay loop, the judging) is what
these tests are about, and with it stages really complete.
"""

import numpy as np
from truth import TrueBottleneckController, scripted_demo

from srlab.evaluation.evaluate import evaluate
from srlab.sim.robot import PhysicsError

MAX_STEPS = 400


def test_same_controller_same_test_set_same_episode_records(world):
    cfg, task, robot = world("task=cup")
    demo = scripted_demo(task, robot)
    first = evaluate(task, robot, TrueBottleneckController(task, robot, demo), demo, 2,
                     cfg.eval.seed, MAX_STEPS)
    assert [r["success"] for r in first] == [True, True]
    assert all(len(r["alignments"]) == task.num_stages for r in first)
    # The same robot after other use, and a fresh one: nothing carries over into an episode.
    rng = np.random.default_rng(5)
    for _ in range(20):
        robot.step(np.append(rng.uniform(-0.1, 0.1, 4), 1.0))
    again = evaluate(task, robot, TrueBottleneckController(task, robot, demo), demo, 2,
                     cfg.eval.seed, MAX_STEPS)
    _, _, fresh_robot = world("task=cup")
    fresh = evaluate(task, fresh_robot, TrueBottleneckController(task, fresh_robot, demo), demo, 2,
                     cfg.eval.seed, MAX_STEPS)
    assert again == first
    assert fresh == first
    # Another test set gives other records (the comparison above can tell them apart).
    other = evaluate(task, robot, TrueBottleneckController(task, robot, demo), demo, 2,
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
    clean = evaluate(task, robot, TrueBottleneckController(task, robot, demo), demo, 2,
                     cfg.eval.seed, MAX_STEPS)
    assert clean[0]["success"]
    failing = _FailingRobot(robot, episode=0, fail_at=5)
    records = evaluate(task, failing, TrueBottleneckController(task, robot, demo), demo, 2,
                       cfg.eval.seed, MAX_STEPS)
    assert [r["test_config"] for r in records] == [0, 1]
    broken = records[0]
    assert broken["success"] is False and broken["stages_completed"] == 0
    assert broken["end"].startswith("physics") and broken["steps"] == 5
    # The next episode runs as it would have without the error.
    assert records[1] == clean[1] and records[1]["success"]
