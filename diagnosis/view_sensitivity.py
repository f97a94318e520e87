"""How much the wrist image changes for a small offset at a stage's bottleneck, for the present
camera and for narrower fields of view: the signal a reaching network has to resolve the
task's tolerance with.

    python diagnosis/view_sensitivity.py [--stage J] [--fov 100 60 40 30] [overrides...]

The scripted operator's demo (seed ``seed``) gives the bottlenecks; in the demo's scene the
robot completes the stages before J as the oracle does, stands at stage J's true bottleneck,
and is moved off it by 0.5, 1 and 2 mm (x and y, gripper frame) and 1 and 2 degrees of yaw.
For each field of view (the camera's ``fovy``, degrees; its position and image size stay)
the row gives, per offset, the pixels whose largest channel changed by more than 8 of 255,
and how much table one pixel spans there (objects stand above it, so they are a little finer).
"""

from __future__ import annotations

import argparse
import math

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.config import compose_config, validate
from srlab.demonstration.operator import ScriptedOperator
from srlab.demonstration.oracle import oracle_stage
from srlab.seeding import demo_rng
from srlab.sim.build import make_robot, make_task
from srlab.sim.geometry import compose

OFFSETS = (("x 0.5 mm", 0, 0.0005), ("x 1 mm", 0, 0.001), ("x 2 mm", 0, 0.002),
           ("y 0.5 mm", 1, 0.0005), ("y 1 mm", 1, 0.001), ("y 2 mm", 1, 0.002),
           ("yaw 1 deg", 3, math.radians(1)), ("yaw 2 deg", 3, math.radians(2)))
THRESHOLD = 8  # of 255


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", type=int, default=1)
    parser.add_argument("--fov", type=float, nargs="+", default=[100, 60, 40, 30])
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_intermixed_args()
    cfg = validate(compose_config(args.overrides))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)),
                                                     seed=cfg.seed)
    camera = robot._camera
    j = args.stage
    print(f"{task.name}, stage {j}: pixels changed by more than {THRESHOLD}/255 "
          f"({cfg.robot.image_size}x{cfg.robot.image_size}, tolerance "
          f"{1000 * cfg.task.reached_position:.1f} mm, {cfg.task.reached_yaw_deg:g} deg)")
    print("| fovy | mm per pixel | " + " | ".join(name for name, _, _ in OFFSETS) + " |")
    print("|---:|---:|" + "---:|" * len(OFFSETS))
    for fov in args.fov:
        robot.reset(demo.placement)
        for k in range(j):
            oracle_stage(robot, demo, k)
        robot.model.cam_fovy[camera] = fov
        bottleneck = demo.true_bottleneck(robot, j)
        robot.move_to(bottleneck)
        base = robot.observe().astype(int)
        # the width of table the image spans (the table top is z = 0, tasks/common/world.xml)
        span = 2 * robot.data.cam_xpos[camera][2] * math.tan(math.radians(fov) / 2)
        counts = []
        for _, axis, value in OFFSETS:
            offset = np.zeros(4)
            offset[axis] = value
            robot.move_to(compose(bottleneck, offset))
            changed = np.abs(robot.observe().astype(int) - base).max(axis=2) > THRESHOLD
            counts.append(int(changed.sum()))
            robot.move_to(bottleneck)
        print(f"| {fov:g} | {1000 * span / cfg.robot.image_size:.2f} | "
              + " | ".join(str(c) for c in counts) + " |")
    robot.close()


if __name__ == "__main__":
    main()
