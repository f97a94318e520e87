"""How much of each stage's reference object the wrist camera sees at the stage's bottleneck
(the earlier stages done by the oracle, so a held object hangs in the view as at test time),
and whether every object is in view from the start pose.

    python bench/camera_visibility.py [--tasks cup fork ...] [--configs 6] [--eval-seed 2000]

Prints, per task: the share of test configurations in which every object shows at least 3
pixels from the start pose, and per stage the median number of the reference object's pixels
at its bottleneck, out of 64 x 64. What the camera cannot see, no network can reach: a target
hidden behind the held object (a dozen pixels) cannot be aligned to a millimetre.
"""

from __future__ import annotations

import argparse

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.build import make_robot, make_task
from srlab.config import compose_config, group_options, validate
from srlab.operator import ScriptedOperator
from srlab.seeding import demo_rng, eval_rng


def visibility(task_name: str, configs: int, eval_seed: int) -> str:
    cfg = validate(compose_config([f"task={task_name}"]))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    try:
        demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
        seen = {j: [] for j in range(demo.num_stages)}
        covered = []
        for i in range(configs):
            robot.reset(task.sample_placement(eval_rng(eval_seed, i)))
            classes = robot.body_classes([[o.body] for o in task.objects])
            covered.append(all((classes == k + 1).sum() >= 3 for k in range(len(task.objects))))
            for j in range(demo.num_stages):
                robot.move_to(demo.true_bottleneck(robot, j))
                seen[j].append(int((robot.body_classes([[demo.references[j]]]) == 1).sum()))
                for action in demo.interaction_actions[j]:
                    robot.step(action)
    finally:
        robot.close()
    stages = ", ".join(f"stage {j} {np.median(v):.0f}" for j, v in seen.items())
    return f"| {task_name} | {np.mean(covered):.2f} | {stages} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", default=group_options("task"))
    parser.add_argument("--configs", type=int, default=6)
    parser.add_argument("--eval-seed", type=int, default=2000)
    args = parser.parse_args()
    print("| task | all objects in view from the start | reference pixels at the bottleneck (median) |")
    print("|---|---:|---|")
    for name in args.tasks:
        print(visibility(name, args.configs, args.eval_seed))


if __name__ == "__main__":
    main()
