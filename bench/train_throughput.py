"""Training throughput of SelfReplayModule: Lightning's Trainer.fit against a bare PyTorch loop.

Both run the same module (same seed), batch size, synthetic uint8 frames and DataLoader, and are
timed over the same number of optimizer steps after the same warm-up, in one process, so the
ratio lightning/bare is the cost of the Trainer (hooks, logging, loop bookkeeping) on this machine.
Each is run ``--repeats`` times, alternating which goes first, and the median rate is reported.

    python bench/train_throughput.py [--steps N] [--batch B]
"""

from __future__ import annotations

import argparse
import logging
import time
import warnings

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, TensorDataset, default_collate

from srlab.learning.learner import SelfReplayModule

KEYS = ("image", "stage", "action", "reached", "relative_pose")


def synthetic_frames(n: int, num_stages: int, image_size: int, rng: np.random.Generator):
    """Random frames with the dataset's dtypes and shapes; the content does not affect speed."""
    return TensorDataset(
        torch.from_numpy(rng.integers(0, 256, (n, image_size, image_size, 3), dtype=np.uint8)),
        torch.from_numpy(rng.integers(0, num_stages, n)),
        torch.from_numpy(rng.uniform(-1, 1, (n, 4)).astype(np.float32)),
        # About one frame in ten is at its bottleneck, as in a self-replay trajectory.
        torch.from_numpy((rng.random(n) < 0.1).astype(np.float32)),
        torch.from_numpy(rng.normal(size=(n, 4)).astype(np.float32)),
    )


def collate_frames(items: list[tuple[torch.Tensor, ...]]) -> dict[str, torch.Tensor]:
    return dict(zip(KEYS, default_collate(items)))


def frame_loader(frames: TensorDataset, batch: int, seed: int) -> DataLoader:
    return DataLoader(frames, batch_size=batch, shuffle=True, drop_last=True,
                      collate_fn=collate_frames, generator=torch.Generator().manual_seed(seed))


class StepTimer(L.Callback):
    """Wall time of the optimizer steps after the first ``warmup``, data loading included."""

    def __init__(self, warmup: int, steps: int):
        self.warmup, self.steps = warmup, steps
        self.start = self.seconds = None

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if trainer.global_step == self.warmup:
            self.start = time.perf_counter()
        elif trainer.global_step == self.warmup + self.steps:
            self.seconds = time.perf_counter() - self.start


def lightning_seconds(module: SelfReplayModule, loader: DataLoader, warmup: int,
                      steps: int) -> float:
    timer = StepTimer(warmup, steps)
    trainer = L.Trainer(accelerator="cpu", devices=1, max_steps=warmup + steps, max_epochs=-1,
                        logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, callbacks=[timer])
    trainer.fit(module, loader)
    return timer.seconds


def bare_seconds(module: SelfReplayModule, loader: DataLoader, warmup: int, steps: int) -> float:
    optimizer = module.optimizer()
    module.train()
    step, start = 0, None
    while step < warmup + steps:
        for batch in loader:
            optimizer.zero_grad(set_to_none=True)
            module.losses(batch)["loss"].backward()
            optimizer.step()
            step += 1
            if step == warmup:
                start = time.perf_counter()
            elif step == warmup + steps:
                break
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="timed optimizer steps per run")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--warmup", type=int, default=10, help="untimed steps before timing")
    parser.add_argument("--num-stages", type=int, default=2)
    parser.add_argument("--keypoints", type=int, default=16)
    parser.add_argument("--shared-encoder", action="store_true")
    parser.add_argument("--frames", type=int, default=1024, help="synthetic dataset size")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each; the median is kept")
    args = parser.parse_args()
    if min(args.warmup, args.steps, args.repeats) < 1 or args.frames < args.batch:
        parser.error("need --warmup, --steps, --repeats >= 1 and --frames >= --batch")

    # Keep the report readable: Lightning's device banner and its advice to add DataLoader
    # workers (in-memory tensors need none) say nothing about throughput.
    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=".*does not have many workers")
    warnings.filterwarnings("ignore", message=".*validation_step` but have no `val_dataloader")
    # Raised inside Lightning's own pytree helper under newer torch; nothing this script controls.
    warnings.filterwarnings("ignore", message=".*LeafSpec.*deprecated")

    frames = synthetic_frames(args.frames, args.num_stages, 64, np.random.default_rng(0))
    runs = {"bare": bare_seconds, "lightning": lightning_seconds}
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for repeat in range(args.repeats):
        # Alternate which goes first so a slow start or a noisy neighbour hits both alike.
        for name in sorted(runs, reverse=repeat % 2 == 1):
            torch.manual_seed(0)
            module = SelfReplayModule(num_stages=args.num_stages, keypoints=args.keypoints,
                                      shared_encoder=args.shared_encoder)
            seconds = runs[name](module, frame_loader(frames, args.batch, seed=0), args.warmup,
                                 args.steps)
            rates[name].append(args.steps * args.batch / seconds)
    median = {name: float(np.median(r)) for name, r in rates.items()}
    print(f"SelfReplayModule num_stages={args.num_stages} keypoints={args.keypoints} "
          f"shared_encoder={args.shared_encoder}, batch {args.batch}, {args.steps} timed steps "
          f"after {args.warmup} warm-up, median of {args.repeats}, "
          f"torch threads {torch.get_num_threads()}")
    for name in ("lightning", "bare"):
        each = ", ".join(f"{r:.1f}" for r in rates[name])
        print(f"{name:>9}: {median[name]:8.1f} samples/s ({1e3 * args.batch / median[name]:.1f} "
              f"ms/step; runs: {each})")
    print(f"    ratio lightning/bare: {median['lightning'] / median['bare']:.3f}")


if __name__ == "__main__":
    main()
