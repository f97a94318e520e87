"""How much of each stage's reference object the wrist camera sees at the stage's bottleneck
(the earlier stages done by the oracle, so a held object hangs in the view as at test time),
whether every object is in view from the start pose, and how much of the next stage's
reference object is in view where each replayed interaction hands over to the next stage.

    python diagnosis/camera_visibility.py [--tasks cup fork ...] [--configs 6] [--eval-seed 2000]

Prints, per task: the share of test configurations in which every object shows at least 3
pixels from the start pose, per stage the median number of the reference object's pixels
at its bottleneck, out of 64 x 64, how many pixels change there when the reference object
alone is turned by 180 degrees (a dozen: the camera cannot tell which way round it stands,
and a reach that arrives turned by about 180 degrees cannot see its error), and per handover
the configurations in which the next stage's reference object shows fewer than ``FEW``
pixels. What the camera cannot see, no network can reach: a target hidden behind the held
object (a dozen pixels) cannot be aligned to a millimetre, and a next object out of view at
the handover must be found some other way (push's pusher, lifted only 8 cm, lost block 2 in
6 of 20 scenes).
"""

from __future__ import annotations

import argparse
import math

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.config import compose_config, group_options, validate
from srlab.demonstration.operator import ScriptedOperator
from srlab.seeding import demo_rng, eval_rng
from srlab.sim.build import make_robot, make_task

FEW = 20  # pixels of 64 x 64: an object at the edge of the view or out of it


def pixels(robot, body: str) -> int:
    """How many wrist-camera pixels show ``body`` now."""
    return int((robot.body_classes([[body]]) == 1).sum())


def turned_changes(robot, body: str, turn_deg: float) -> int:
    """How many wrist-camera pixels change by more than 8/255 when ``body`` alone is turned by
    ``turn_deg`` about its own origin (then put back): few means the camera cannot tell the
    turned object from the untouched one."""
    base = robot.observe().astype(int)
    pose = robot.body_pose(body)
    turned = pose.copy()
    turned[3] += math.radians(turn_deg)
    robot.set_body_pose(body, turned)
    robot.forward()
    changed = int((np.abs(robot.observe().astype(int) - base).max(axis=-1) > 8).sum())
    robot.set_body_pose(body, pose)
    robot.forward()
    return changed


def visibility(task_name: str, configs: int, eval_seed: int) -> str:
    cfg = validate(compose_config([f"task={task_name}"]))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    try:
        demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
        seen = {j: [] for j in range(demo.num_stages)}
        flipped = {j: [] for j in range(demo.num_stages)}
        handover = {j: [] for j in range(1, demo.num_stages)}
        covered = []
        for i in range(configs):
            robot.reset(task.sample_placement(eval_rng(eval_seed, i)))
            classes = robot.body_classes([[o.body] for o in task.objects])
            covered.append(all((classes == k + 1).sum() >= 3 for k in range(len(task.objects))))
            for j in range(demo.num_stages):
                robot.move_to(demo.true_bottleneck(robot, j))
                seen[j].append(pixels(robot, demo.references[j]))
                flipped[j].append(turned_changes(robot, demo.references[j], 180))
                for action in demo.interaction_actions[j]:
                    robot.step(action)
                if j + 1 < demo.num_stages:
                    handover[j + 1].append(pixels(robot, demo.references[j + 1]))
    finally:
        robot.close()
    stages = ", ".join(f"stage {j} {np.median(v):.0f}" for j, v in seen.items())
    flips = ", ".join(f"stage {j} {np.median(v):.0f}" for j, v in flipped.items())
    handovers = ", ".join(f"to stage {j} {sum(p < FEW for p in v)} of {configs}"
                          for j, v in handover.items()) or "-"
    return f"| {task_name} | {np.mean(covered):.2f} | {stages} | {flips} | {handovers} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", default=group_options("task"))
    parser.add_argument("--configs", type=int, default=6)
    parser.add_argument("--eval-seed", type=int, default=2000)
    args = parser.parse_args()
    print("| task | all objects in view from the start | reference pixels at the bottleneck "
          "(median) | pixels that change when the reference is turned 180 degrees there "
          f"(median) | next reference under {FEW} pixels at the handover |")
    print("|---|---:|---|---|---|")
    for name in args.tasks:
        print(visibility(name, args.configs, args.eval_seed))


if __name__ == "__main__":
    main()
