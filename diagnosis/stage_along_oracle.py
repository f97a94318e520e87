"""What the stage network says along an oracle episode, stage by stage.

    python diagnosis/stage_along_oracle.py RUN_DIR [--episodes N] [overrides...]
    (the overrides of that run)

The gripper goes to every stage's true bottleneck and replays its interaction, as in the
oracle check, in the demo's own scene ("demo") and in test configurations of ``eval.seed``.
For each stage it prints the stage network's probability of the true stage: lowest while
moving to the bottleneck, and right after the previous replay (where a test episode hands over
from one stage to the next). A network right in the demo scene and wrong in test scenes reads
the stage from where the objects stand relative to each other, which the one scene never varies.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import torch

from srlab.app import load_trained_run
from srlab.demonstration.oracle import oracle_stage
from srlab.evaluation.attribution import true_stage
from srlab.seeding import eval_rng


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_intermixed_args()
    cfg, task, robot, demo, policy = load_trained_run(args.run_dir, args.overrides)

    def p_true() -> float:
        with torch.no_grad():
            out = policy(policy.images_to_input(robot.observe()))
        return float(torch.softmax(out["stage_logits"], 1)[0, true_stage(task, robot)])

    stages = range(demo.num_stages)
    print(f"run {args.run_dir}: the stage network's p(true stage) on the way to each bottleneck "
          "(at the start, lowest on the way)")
    print("| scene | " + " | ".join(f"s{j} start | s{j} lowest" for j in stages) + " | wrong steps |")
    print("|---|" + "---:|---:|" * len(stages) + "---:|")
    scenes = [("demo", demo.placement)] + [
        (f"test {i}", task.sample_placement(eval_rng(cfg.eval.seed, i)))
        for i in range(args.episodes)]
    for name, placement in scenes:
        robot.reset(placement)
        cells, wrong = [], 0
        for j in stages:
            seen = [p_true()]
            oracle_stage(robot, demo, j, on_step=lambda: seen.append(p_true()))
            wrong += sum(p < 0.5 for p in seen)
            cells += [f"{seen[0]:.2f}", f"{min(seen):.2f}"]
        print(f"| {name} | " + " | ".join(cells) + f" | {wrong} |")
    robot.close()


if __name__ == "__main__":
    main()
