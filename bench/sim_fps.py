"""Frames per second: the bare MuJoCo step+render loop against the backend's act-and-observe loop.

    python bench/sim_fps.py [--frames 1000] [--tasks cup stack]

Both loops use the same compiled scene, the same physics substeps per frame and a 64x64 wrist
render per frame; the ratio says what the backend's bookkeeping (limits, frames, checks) costs.
"""

from __future__ import annotations

import argparse
import platform
import time

import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)
import mujoco
import numpy as np

from srlab.config import compose_config, group_options, validate
from srlab.sim.build import make_robot, make_task


def bare_fps(robot, frames: int) -> float:
    model, data = robot.model, mujoco.MjData(robot.model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    renderer = mujoco.Renderer(model, robot.cfg.image_size, robot.cfg.image_size)
    camera = model.camera("robot/wrist").id
    start = time.perf_counter()
    for _ in range(frames):
        for _ in range(robot.substeps):
            mujoco.mj_step(model, data)
        renderer.update_scene(data, camera=camera)
        renderer.render()
    elapsed = time.perf_counter() - start
    renderer.close()
    return frames / elapsed


def backend_fps(robot, task, frames: int, rng: np.random.Generator) -> float:
    robot.reset(task.sample_placement(rng))
    limits = np.array([robot.cfg.max_linear_speed] * 3 + [robot.cfg.max_yaw_rate, 1.0])
    actions = rng.uniform(-1, 1, size=(frames, 5)) * limits
    actions[:, 4] = 0.0
    start = time.perf_counter()
    for k in range(frames):
        if k % 100 == 0:  # keep the random walk near the start pose
            robot.reset()
        robot.step(actions[k])
        robot.observe()
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--tasks", nargs="*", default=group_options("task"))
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, mujoco {mujoco.__version__}, "
          f"{args.frames} frames of 64x64 per measurement")
    print("| scene | bare step+render (frames/s) | backend act+observe (frames/s) | ratio |")
    print("|---|---:|---:|---:|")
    for name in args.tasks:
        cfg = validate(compose_config([f"task={name}"]))
        task = make_task(cfg.task)
        robot = make_robot(cfg.robot, task)
        rng = np.random.default_rng(0)
        bare_fps(robot, 50), backend_fps(robot, task, 50, rng)  # warm-up
        bare = bare_fps(robot, args.frames)
        backend = backend_fps(robot, task, args.frames, rng)
        print(f"| {name} | {bare:.0f} | {backend:.0f} | {backend / bare:.2f} |")
        robot.close()


if __name__ == "__main__":
    main()
