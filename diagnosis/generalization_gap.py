"""Does the reach network generalise from the one collection scene to new placements?

    python diagnosis/generalization_gap.py RUN_DIR [overrides...]   (the overrides of that run)

For a trained run, puts the gripper at random poses near stage 0's true bottleneck and compares
pi_0's action with its label (normalised squared error per axis, mean over 40 poses) in three
scenes: the demo configuration (the data's scene), the demo scene moved rigidly (the premise
says: same error), and test configurations (objects placed independently). A large gap between
the last and the first two means the network reaches relative to the wrong object.
"""

from __future__ import annotations

import sys
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np

from srlab.app import load_trained_run
from srlab.learning.labels import reach_action, velocity_limits
from srlab.seeding import eval_rng
from srlab.sim.geometry import compose, relative


def reach_errors(cfg, robot, policy, demo, placement, poses=40, near=0.05, seed=0) -> np.ndarray:
    """(4,) mean squared error of pi_0's normalised action near the bottleneck."""
    rng = np.random.default_rng(seed)
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    errors = []
    for _ in range(poses):
        robot.reset(placement)
        bottleneck = demo.true_bottleneck(robot, 0)
        offset = np.array([*rng.uniform(-near, near, 2), rng.uniform(0, near), rng.uniform(-0.3, 0.3)])
        robot.reset(placement, gripper_pose=bottleneck + offset)
        predicted = policy.predict(robot.observe())["action"][0, 0]
        label = reach_action(relative(robot.pose(), bottleneck), cfg.labels, limits)[0]
        errors.append((predicted - label) ** 2)
    return np.mean(errors, axis=0)


def moved_rigidly(placement: dict, anchor: str, rng: np.random.Generator) -> dict:
    """The whole scene shifted and turned about ``anchor``, objects' relative poses kept."""
    move = np.array([*rng.uniform(-0.05, 0.05, 2), 0.0, rng.uniform(-0.5, 0.5)])
    origin = placement[anchor]
    out = {k: compose(compose(origin, move), relative(origin, v)) for k, v in placement.items()}
    for k in out:
        out[k][2] = placement[k][2]
    return out


def main(argv: list[str]) -> None:
    run_dir = Path(argv[0])
    cfg, task, robot, demo, policy = load_trained_run(run_dir, argv[1:])
    rng = np.random.default_rng(0)
    rows = [("demo configuration", demo.placement)]
    rows += [(f"demo scene moved rigidly #{i}", moved_rigidly(demo.placement, demo.references[0], rng))
             for i in range(3)]
    rows += [(f"test configuration {i}", task.sample_placement(eval_rng(cfg.eval.seed, i)))
             for i in range(4)]
    print(f"run {run_dir}: pi_0 normalised squared error near the bottleneck")
    print("| scene | v_x | v_y | v_z | v_yaw |\n|---|---:|---:|---:|---:|")
    for name, placement in rows:
        e = reach_errors(cfg, robot, policy, demo, placement)
        print(f"| {name} | " + " | ".join(f"{x:.3f}" for x in e) + " |")
    robot.close()


if __name__ == "__main__":
    main(sys.argv[1:])
