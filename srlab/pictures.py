"""Pictures of every task: the overview camera beside the wrist view at the first bottleneck.

    python -m srlab.pictures [--out docs/img] [overrides...]

Writes ``<out>/<task>.png`` for each task of ``conf/task``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from srlab.build import make_robot, make_task
from srlab.config import compose_config, group_options, validate
from srlab.geometry import compose
from srlab.seeding import demo_rng

HEIGHT = 240


def upscale(image: np.ndarray, height: int) -> np.ndarray:
    """Nearest-neighbour upscaling of an (h, w, 3) image to ``height`` rows."""
    k = max(1, height // image.shape[0])
    return np.kron(image, np.ones((k, k, 1), dtype=image.dtype))


def side_by_side(*images: np.ndarray, gap: int = 4) -> np.ndarray:
    height = max(i.shape[0] for i in images)
    padded = [np.pad(i, ((0, height - i.shape[0]), (0, gap), (0, 0)), constant_values=255)
              for i in images]
    return np.concatenate(padded, axis=1)[:, :-gap]


def task_picture(cfg) -> np.ndarray:
    """(H, W, 3) uint8: overview at the start, wrist view at the start and at bottleneck 0."""
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    robot.reset(task.sample_placement(demo_rng(cfg.seed)))
    overview = robot.render(height=HEIGHT, width=HEIGHT * 4 // 3)
    wrist_start = upscale(robot.observe(), HEIGHT)
    stage = task.stages[0]
    robot.move_to(compose(robot.body_pose(stage.reference), stage.bottleneck_offset))
    wrist_bottleneck = upscale(robot.observe(), HEIGHT)
    robot.close()
    return side_by_side(overview, wrist_start, wrist_bottleneck)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in group_options("task"):
        cfg = validate(compose_config([f"task={name}", *args.overrides]))
        path = args.out / f"{name}.png"
        iio.imwrite(path, task_picture(cfg))
        print(path)


if __name__ == "__main__":
    main()
