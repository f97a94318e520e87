"""The oracle check of Self-Replay's premise.

In each test configuration the gripper goes to every stage's *true* bottleneck (the reference
object's current pose composed with the demo's offset), optionally off by an injected error,
and replays the demo's interaction. If this fails, no learned reaching can succeed.
"""

from __future__ import annotations

import math

import numpy as np

from srlab.demonstration.demo import Demo, reconstruct_held
from srlab.seeding import ORACLE_ERROR, eval_rng, generator
from srlab.sim.robot import PhysicsError
from srlab.sim.task import Task


def oracle_stage(robot, demo: Demo, stage: int, goal: np.ndarray | None = None,
                 on_step=None) -> None:
    """Straight to ``stage``'s true bottleneck (or ``goal``), then replay its interaction.
    ``on_step``: called before every control step of the move (see ``robot.move_to``)."""
    robot.move_to(demo.true_bottleneck(robot, stage) if goal is None else goal, on_step=on_step)
    for action in demo.interaction_actions[stage]:
        robot.step(action)


def oracle_episode(task: Task, robot, demo: Demo, placement, position_error: float = 0.0,
                   yaw_error: float = 0.0, rng: np.random.Generator | None = None) -> dict:
    """One oracle episode; errors (m, rad) are applied in a random horizontal direction/sign."""
    robot.reset(placement)
    try:
        for j in range(demo.num_stages):
            goal = demo.true_bottleneck(robot, j)
            if position_error or yaw_error:
                angle = rng.uniform(0, 2 * math.pi)
                goal[:2] += position_error * np.array([math.cos(angle), math.sin(angle)])
                goal[3] += yaw_error * rng.choice([-1.0, 1.0])
            oracle_stage(robot, demo, j, goal)
        physics = None
    except PhysicsError as err:
        physics = str(err)
    progress = task.progress(robot) if physics is None else 0
    return {"success": physics is None and progress == task.num_stages,
            "stages_completed": progress, "steps": robot.steps, "physics_error": physics}


def run_oracle(task: Task, robot, demo: Demo, episodes: int, eval_seed: int,
               position_error: float = 0.0, yaw_error: float = 0.0) -> list[dict]:
    reconstruct_held(demo, task, robot)  # (demo files from before it was kept)
    records = []
    for i in range(episodes):
        placement = task.sample_placement(eval_rng(eval_seed, i))
        rng = generator(eval_seed, ORACLE_ERROR, i)
        record = oracle_episode(task, robot, demo, placement, position_error, yaw_error, rng)
        records.append({"test_config": i, **record})
    return records
