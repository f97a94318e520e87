"""How time and peak memory grow: with frames per stage, with stages, with evaluation episodes.

    python bench/growth.py [--frames 1000 5000 20000 50000] [--stages 1 2 4]
                           [--episodes 2 5 10] [--trajectories 5 20] [--steps 20]

Every measurement runs in a fresh process, so its peaks are its own: resident memory
(``ru_maxrss``, which counts the pages of a memory-mapped file the process touched, pages the
system can drop) and anonymous memory (``RssAnon``, sampled every 20 ms: what the process
cannot give back). The first row of the first table is a process that only builds the
networks. Four tables:

- **frames per stage** (2 stages, cup's networks): a synthetic dataset of that size on disk
  (compressible 64x64 frames, 40 per trajectory), read by training's data module from memory
  and memory-mapped (``trainer.frames``); the seconds of the load, of one training step
  (``--steps`` timed after 3, augmentation and data loading included) and of an epoch at that
  rate, and the peak memory;
- **stages** (stack's networks with 1, 2 and 4 stages, 1 + stages DSAEs): samples per second
  of training steps on synthetic frames;
- **evaluation episodes** (cup, untrained networks with r_j's threshold at 0.999999, which they
  do not reach: every episode is closed-loop reaching up to its step limit): seconds and peak
  memory;
- **collection** (cup, the random collector): frames, seconds and peak memory for that many
  trajectories per stage.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import platform
import resource
import tempfile
import threading
import time
from pathlib import Path

WARMUP = 3
TRAJECTORY = 40


def anonymous_mb() -> float:
    """This process's resident anonymous memory (Linux; 0 elsewhere): what it holds of its own,
    not the pages of mapped files, which the system can drop and read again."""
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("RssAnon:")) / 1024
    except (OSError, StopIteration):
        return 0.0


class AnonymousPeak(threading.Thread):
    """The largest :func:`anonymous_mb` seen, sampled every 20 ms while the job runs."""

    def __init__(self):
        super().__init__(daemon=True)
        self.peak, self.done = anonymous_mb(), threading.Event()

    def run(self) -> None:
        while not self.done.wait(0.02):
            self.peak = max(self.peak, anonymous_mb())


def child(job, queue, *args) -> None:
    """Run ``job(*args)`` (a dict of numbers) in this process and report it with its peaks:
    resident memory (``ru_maxrss``, mapped files' pages included) and anonymous memory."""
    import srlab  # noqa: F401  (chooses the EGL backend before mujoco loads)

    sampler = AnonymousPeak()
    sampler.start()
    out = job(*args)
    sampler.done.set()
    sampler.join()
    queue.put({**out, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
               "anon_mb": max(sampler.peak, anonymous_mb())})


def measure(job, *args) -> dict:
    context = mp.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=child, args=(job, queue, *args))
    process.start()
    process.join()
    if process.exitcode != 0:
        raise SystemExit(f"{job.__name__}{args}: the measuring process failed "
                         f"(exit code {process.exitcode})")
    return queue.get()


def config(task: str, *overrides: str):
    from srlab.config import compose_config, validate

    return validate(compose_config([f"task={task}", *overrides]))


def write_frames(root: Path, per_stage: int, stages: int = 2, seed: int = 0) -> None:
    """Synthetic trajectories: 8x8-pixel blocks of random colour, shifted a pixel a frame (they
    compress about as collected frames do), segments with an object of each class."""
    import numpy as np

    from srlab.data.dataset import TrajectoryStore

    store, rng = TrajectoryStore(root), np.random.default_rng(seed)
    for stage in range(stages):
        for k in range(-(-per_stage // TRAJECTORY)):
            n = min(TRAJECTORY, per_stage - k * TRAJECTORY)
            blocks = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8).repeat(8, 0).repeat(8, 1)
            images = np.stack([np.roll(blocks, t, axis=1) for t in range(n)])
            segments = np.zeros((n, 64, 64), np.uint8)
            segments[:, 8:20, 8:20], segments[:, 30:50, 30:50] = 1 | 1 << 2, 2 | 2 << 2
            poses = rng.normal(0, 0.03, (n, 4))
            store.write(stage, k, images, poses, np.zeros(4), segments)


def training_job(root: str, frames: str, steps: int) -> dict:
    """Load ``root`` as training does, then time ``steps`` optimiser steps after WARMUP."""
    from srlab.learning.augment import Augmentation
    from srlab.learning.datamodule import SelfReplayDataModule
    from srlab.learning.labels import velocity_limits
    from srlab.learning.train import build_module

    cfg = config("cup", "budget=default")
    if root is None:  # the process with nothing loaded
        build_module(cfg, 2)
        return {}
    start = time.perf_counter()
    data = SelfReplayDataModule(
        Path(root), cfg.labels, velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate),
        (cfg.task.reached_position, cfg.task.reached_yaw_deg), cfg.budget.batch_size, cfg.seed,
        cfg.network.val_fraction, Augmentation.of(cfg.network), frames)
    data.setup()
    loaded = time.perf_counter() - start
    module = build_module(cfg, 2)
    optimizer = module.optimizer()
    batches = (batch for epoch in range(WARMUP + steps) for batch in data.train_dataloader())
    for k in range(WARMUP + steps):
        if k == WARMUP:
            start = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        module.losses(next(batches))["loss"].backward()
        optimizer.step()
    step = (time.perf_counter() - start) / steps
    batches = len(data.train_set) // cfg.budget.batch_size
    return {"load_s": loaded, "step_ms": 1e3 * step, "epoch_s": step * batches,
            "train_frames": len(data.train_set)}


def stages_job(stages: int, steps: int) -> dict:
    import numpy as np
    import torch

    from srlab.learning.train import build_module

    cfg = config("stack", f"task.stages={stages}")
    module = build_module(cfg, stages)
    optimizer = module.optimizer()
    batch, rng = cfg.budget.batch_size, np.random.default_rng(0)
    for k in range(WARMUP + steps):
        if k == WARMUP:
            start = time.perf_counter()
        frames = {"image": torch.from_numpy(rng.integers(0, 256, (batch, 64, 64, 3), dtype=np.uint8)),
                  "stage": torch.from_numpy(rng.integers(0, stages, batch)),
                  "action": torch.zeros(batch, 4), "reached": torch.zeros(batch),
                  "relative_pose": torch.zeros(batch, 4)}
        optimizer.zero_grad(set_to_none=True)
        module.losses(frames)["loss"].backward()
        optimizer.step()
    seconds = time.perf_counter() - start
    return {"nets": len(module.nets), "samples_per_s": steps * batch / seconds}


def evaluation_job(episodes: int) -> dict:
    from srlab.demonstration.operator import ScriptedOperator
    from srlab.evaluation.evaluate import evaluate
    from srlab.learning.train import build_module
    from srlab.methods.self_replay import make_controller
    from srlab.seeding import demo_rng
    from srlab.sim.build import make_robot, make_task

    cfg = config("cup", "network.reached_threshold=0.999999")  # (closed loop throughout)
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    controller = make_controller(cfg, build_module(cfg, task.num_stages).eval(), demo)
    start = time.perf_counter()
    records = evaluate(task, robot, controller, demo, episodes, 2000, cfg.task.max_episode_steps)
    seconds = time.perf_counter() - start
    robot.close()
    return {"seconds": seconds, "steps": sum(r["steps"] for r in records)}


def collection_job(trajectories: int) -> dict:
    from pipeline_rates import collected

    from srlab.demonstration.operator import ScriptedOperator
    from srlab.seeding import demo_rng
    from srlab.sim.build import make_robot, make_task

    cfg = config("cup", "collector=random")
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    frames, seconds = collected(cfg, task, robot, demo, trajectories)
    robot.close()
    return {"frames": frames, "seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, nargs="*", default=[1000, 5000, 20000, 50000])
    parser.add_argument("--stages", type=int, nargs="*", default=[1, 2, 4])
    parser.add_argument("--episodes", type=int, nargs="*", default=[2, 5, 10])
    parser.add_argument("--trajectories", type=int, nargs="*", default=[5, 20],
                        help="per stage, for the collection table")
    parser.add_argument("--steps", type=int, default=20, help="timed training steps")
    parser.add_argument("--dir", type=Path, default=None,
                        help="where the synthetic datasets go (default: a temporary folder)")
    args = parser.parse_args()
    import torch

    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch threads; peak "
          "memory of each measurement's own process")
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        print("\n| frames per stage | frames | load (s) | step (ms) | epoch (s) | peak resident "
              "(MB) | peak anonymous (MB) |")
        print("|---:|---|---:|---:|---:|---:|---:|")
        idle = measure(training_job, None, "memory", 0)
        print(f"| none | | | | | {idle['peak_mb']:.0f} | {idle['anon_mb']:.0f} |")
        for n in args.frames:
            root = Path(tmp) / f"frames_{n}"
            write_frames(root, n)
            for frames in ("memory", "mapped"):
                r = measure(training_job, str(root), frames, args.steps)
                print(f"| {n} | {frames} | {r['load_s']:.1f} | {r['step_ms']:.0f} | "
                      f"{r['epoch_s']:.0f} | {r['peak_mb']:.0f} | {r['anon_mb']:.0f} |", flush=True)
    print("\n| stages | nets | samples/s | peak resident (MB) |\n|---:|---:|---:|---:|")
    for s in args.stages:
        r = measure(stages_job, s, args.steps)
        print(f"| {s} | {r['nets']} | {r['samples_per_s']:.0f} | {r['peak_mb']:.0f} |", flush=True)
    print("\n| episodes | control steps | seconds | peak resident (MB) |\n|---:|---:|---:|---:|")
    for e in args.episodes:
        r = measure(evaluation_job, e)
        print(f"| {e} | {r['steps']} | {r['seconds']:.0f} | {r['peak_mb']:.0f} |", flush=True)
    print("\n| trajectories per stage | frames | seconds | frames/s | peak resident (MB) |")
    print("|---:|---:|---:|---:|---:|")
    for t in args.trajectories:
        r = measure(collection_job, t)
        print(f"| {t} | {r['frames']} | {r['seconds']:.0f} | {r['frames'] / r['seconds']:.0f} | "
              f"{r['peak_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
