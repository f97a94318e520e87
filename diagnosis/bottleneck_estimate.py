"""What pi_j's pose estimate says at, and around, stage j's true bottleneck.

    python diagnosis/bottleneck_estimate.py RUN_DIR STAGE [--episodes N] [--field] [overrides...]
    (the overrides of that run)

The robot reaches every earlier bottleneck under the true reach command and replays its
interaction (the oracle), so it enters ``STAGE`` as a test episode does; it then stands at the
stage's true bottleneck and prints the pose head's estimate against the truth, for the demo's
own scene (the one the data came from, "demo") and for test configurations of ``eval.seed``.
A consistent error in the demo scene is a fit that misses the bottleneck; one only in test
scenes is a gap in generalisation. ``--field`` also moves the gripper off the bottleneck in x,
y and yaw (in the demo scene) and prints the estimate there: a slope well under 1 means the
controller settles where the estimate is zero, short of the bottleneck.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import numpy as np
import torch

from srlab.app import load_trained_run
from srlab.demonstration.oracle import oracle_stage
from srlab.evaluation.attribution import true_stage
from srlab.seeding import eval_rng
from srlab.sim.geometry import compose, relative

FIELD_MM = (-6, -3, -1.5, 1.5, 3, 6)
FIELD_DEG = (-4, -2, -1, 1, 2, 4)


def enter(task, robot, demo, placement, stage: int) -> bool:
    """Reset to ``placement`` and complete every stage before ``stage`` as the oracle does
    (straight to the true bottleneck, replay); False if one of them failed."""
    robot.reset(placement)
    for j in range(stage):
        oracle_stage(robot, demo, j)
        if true_stage(task, robot) != j + 1:
            return False
    return True


def row(name: str, guess: np.ndarray, truth: np.ndarray) -> str:
    mm = lambda v: " ".join(f"{1000 * x:5.1f}" for x in v[:2])  # noqa: E731
    return (f"| {name} | {mm(truth)} | {math.degrees(truth[3]):5.1f} | {mm(guess)} | "
            f"{math.degrees(guess[3]):5.1f} | {1000 * np.linalg.norm(guess[:2] - truth[:2]):4.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("stage", type=int)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--field", action="store_true")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_intermixed_args()
    cfg, task, robot, demo, policy = load_trained_run(args.run_dir, args.overrides)
    j = args.stage

    def measure(name: str, offset=np.zeros(4)) -> np.ndarray | None:
        robot.move_to(compose(demo.true_bottleneck(robot, j), offset))
        truth = relative(robot.pose(), demo.true_bottleneck(robot, j))
        with torch.no_grad():
            out = policy(policy.images_to_input(robot.observe()))
        # (the velocity head: what its unclipped command implies through the proportional law)
        guess = out["relative_pose"] if "relative_pose" in out else policy.implied_pose(out["action"])
        guess = guess[0, j].numpy()
        print(row(name, guess, truth))
        return guess - truth

    print(f"run {args.run_dir}: pi_{j} at the true bottleneck (mm, degrees; gripper frame)")
    print("| scene | true dx dy | true dyaw | estimate dx dy | estimate dyaw | xy error |")
    print("|---|---|---:|---|---:|---:|")
    errors = []
    scenes = [("demo", demo.placement)] + [
        (f"test {i}", task.sample_placement(eval_rng(cfg.eval.seed, i)))
        for i in range(args.episodes)]
    for name, placement in scenes:
        if not enter(task, robot, demo, placement, j):
            print(f"| {name} | (an earlier stage failed under the oracle) |||||")
            continue
        error = measure(name)
        if name != "demo":
            errors.append(error)
    if errors:
        e = np.array(errors)
        print(f"\ntest scenes: mean error dx dy {np.round(1000 * e[:, :2].mean(0), 1)} mm, "
              f"dyaw {math.degrees(e[:, 3].mean()):.2f} deg; spread "
              f"{np.round(1000 * e[:, :2].std(0), 1)} mm, {math.degrees(e[:, 3].std()):.2f} deg")
    if args.field and enter(task, robot, demo, demo.placement, j):
        print("\nthe demo scene, moved off the bottleneck (x, y mm; yaw degrees):")
        for axis, values in ((0, FIELD_MM), (1, FIELD_MM), (3, FIELD_DEG)):
            for v in values:
                offset = np.zeros(4)
                offset[axis] = math.radians(v) if axis == 3 else v / 1000
                measure(f"{('x', 'y', 'z', 'yaw')[axis]} {v:+}", offset)
    robot.close()


if __name__ == "__main__":
    main()
