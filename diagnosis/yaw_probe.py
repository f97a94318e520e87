"""Which yaw does a trained reach network aim at? Its yaw command at the true bottleneck, turned.

    python diagnosis/yaw_probe.py RUN_DIR [overrides...] [--stage J] [--scenes N]

For the demo scene and ``N`` test configurations (from ``eval.seed``), the gripper is put at
stage J's true bottleneck turned by -75 ... +75 degrees, and pi_J's normalised yaw command is
printed beside its label. The turn at which the command changes sign is the yaw the network
aims at ("aims"); it should be 0 in every scene. A network that reads yaw from a world-fixed
cue instead of the reference object aims at the demo scene's world yaw: off by how far the
object was turned ("object turned"), with the opposite sign.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.app import load_trained_run
from srlab.learning.labels import reach_action, relative_bottleneck, velocity_limits
from srlab.seeding import eval_rng
from srlab.sim.geometry import wrap_angle

TURNS_DEG = np.arange(-75, 76, 15)


def aimed_turn(turns: np.ndarray, command: np.ndarray) -> float | None:
    """The turn (deg) where the yaw command falls through zero (positive to negative), linearly
    interpolated; None if it never does."""
    for k in range(len(turns) - 1):
        if command[k] > 0 >= command[k + 1]:
            return float(turns[k] + (turns[k + 1] - turns[k]) * command[k] / (command[k] - command[k + 1]))
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("overrides", nargs="*")
    parser.add_argument("--stage", type=int, default=0)
    parser.add_argument("--scenes", type=int, default=4)
    args = parser.parse_args()
    cfg, task, robot, demo, policy = load_trained_run(args.run_dir, args.overrides)
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    j, reference = args.stage, demo.references[args.stage]
    demo_yaw = demo.placement[reference][3]
    print(f"stage {j}, reference '{reference}'; yaw command / label at the bottleneck turned by "
          f"{TURNS_DEG.tolist()} deg")
    print("scene | object turned | aims | commands")
    for scene in ["demo", *range(args.scenes)]:
        placement = demo.placement if scene == "demo" else task.sample_placement(
            eval_rng(cfg.eval.seed, scene))
        robot.reset(placement)
        bottleneck = demo.true_bottleneck(robot, j)
        images, poses = [], []
        for turn in np.radians(TURNS_DEG):
            pose = bottleneck.copy()
            pose[3] = wrap_angle(pose[3] + turn)
            robot.reset(placement, pose)
            images.append(robot.observe())
            poses.append(robot.pose())
        command = policy.predict(np.array(images))["action"][:, j, 3]
        rel = relative_bottleneck(np.array(poses), np.repeat(bottleneck[None], len(poses), 0))
        label = reach_action(rel, cfg.labels, limits)[:, 3]
        aims = aimed_turn(TURNS_DEG, command)
        turned = math.degrees(wrap_angle(placement[reference][3] - demo_yaw))
        print(f"{scene!s:>5} | {turned:+6.1f} | {'-' if aims is None else f'{aims:+6.1f}'} | "
              + " ".join(f"{c:+.2f}/{lab:+.0f}" for c, lab in zip(command, label)))
    robot.close()


if __name__ == "__main__":
    main()
