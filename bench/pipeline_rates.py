"""Rates of the Self-Replay pipeline, each against its bare baseline, measured in one run.

    python bench/pipeline_rates.py [--task cup] [--trajectories 10] [--control-steps 300]

- collection: frames recorded per second by the random collector (including its unrecorded
  moves to each start pose) against the bare MuJoCo step+render loop of the same scene;
- control: closed-loop steps per second of the test-time controller (render, every head, act)
  against the bare step+render loop.

Training throughput against a bare PyTorch loop is ``bench/train_throughput.py``.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import torch

from srlab.collectors.collect import RandomCollector
from srlab.config import compose_config, validate
from srlab.data.dataset import TrajectoryStore
from srlab.demonstration.operator import ScriptedOperator
from srlab.methods.controller import SelfReplayController
from srlab.learning.labels import velocity_limits
from srlab.learning.train import build_module
from srlab.seeding import demo_rng, eval_rng
from srlab.sim.build import make_robot, make_task

from sim_fps import bare_fps


def collected(cfg, task, robot, demo, trajectories: int) -> tuple[int, float]:
    """(frames recorded, seconds) of the random collector's ``trajectories`` per stage."""
    with tempfile.TemporaryDirectory() as tmp:
        store = TrajectoryStore(Path(tmp))
        collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, store,
                                    trajectories, cfg.seed)
        start = time.perf_counter()
        collector.run()
        elapsed = time.perf_counter() - start
        frames = sum(s["frames"] for s in store.sizes().values())
    return frames, elapsed


def collection_fps(cfg, task, robot, demo, trajectories: int) -> float:
    frames, elapsed = collected(cfg, task, robot, demo, trajectories)
    return frames / elapsed


def control_fps(cfg, task, robot, demo, steps: int) -> float:
    policy = build_module(cfg, task.num_stages).eval()
    controller = SelfReplayController(
        policy, demo, velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate))
    robot.reset(task.sample_placement(eval_rng(cfg.eval.seed, 0)))
    start = time.perf_counter()
    for _ in range(steps):
        decision = controller.decide(robot.observe(), height=robot.pose()[2])
        robot.step([*decision.velocity, decision.grip])
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="cup")
    parser.add_argument("--trajectories", type=int, default=10, help="per stage")
    parser.add_argument("--control-steps", type=int, default=300)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    # It times the random collector, so its config is the random one.
    cfg = validate(compose_config([f"task={args.task}", "collector=random", *args.overrides]))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    bare_fps(robot, 50)  # warm-up
    bare = bare_fps(robot, 1000)
    collect = collection_fps(cfg, task, robot, demo, args.trajectories)
    control = control_fps(cfg, task, robot, demo, args.control_steps)
    robot.close()
    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch threads, task {args.task}, "
          f"network {cfg.network.name}")
    print("| loop | rate (per s) | bare step+render (frames/s) | ratio |")
    print("|---|---:|---:|---:|")
    print(f"| collection (recorded frames) | {collect:.0f} | {bare:.0f} | {collect / bare:.2f} |")
    print(f"| closed-loop control (steps) | {control:.0f} | {bare:.0f} | {control / bare:.2f} |")


if __name__ == "__main__":
    main()
