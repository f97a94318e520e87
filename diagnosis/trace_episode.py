"""Trace one test episode of a trained run, step by step, up to the first replay.

    python diagnosis/trace_episode.py RUN_DIR EPISODE [overrides...]   (the overrides of that run)

Prints, every ``--every`` control steps and at the step where r_j fires: the predicted stage
and its probability, the gripper's true position and yaw error to that stage's bottleneck, the
distance pi_j's command implies (|v| / gain), r_j's probability and the command itself. It
tells apart a classifier that fires too early from a reaching network that settles in the wrong
place believing it has arrived (implied distance near zero, true error large).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.app import load_trained_run
from srlab.methods.self_replay import make_controller
from srlab.seeding import eval_rng
from srlab.sim.geometry import pose_error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("episode", type=int, help="test configuration index (from eval.seed)")
    parser.add_argument("overrides", nargs="*")
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    cfg, task, robot, demo, policy = load_trained_run(args.run_dir, args.overrides)
    controller = make_controller(cfg, policy, demo)
    robot.reset(task.sample_placement(eval_rng(cfg.eval.seed, args.episode)))
    controller.reset()
    print("step stage p(stage) | true error mm deg | pi implied mm | r_j | command")
    for t in range(args.steps):
        d = controller.decide(robot.observe(), height=robot.pose()[2])
        bottleneck = demo.true_bottleneck(robot, d.stage)
        position, yaw = pose_error(robot.pose(), bottleneck)
        if t % args.every == 0 or d.reached:
            implied = 1000 * np.linalg.norm(d.velocity[:3]) / cfg.labels.gain_linear
            print(f"{t:4d} {d.stage} {d.stage_prob:.2f} | {1000 * position:6.1f} "
                  f"{math.degrees(yaw):5.0f} | {implied:5.1f} | {d.reached_prob:.2f} | "
                  f"{np.round(d.velocity, 3).tolist()}")
        if d.reached:
            print(f"r_{d.stage} fired at step {t}")
            break
        robot.step(np.append(d.velocity, d.grip))
    robot.close()


if __name__ == "__main__":
    main()
