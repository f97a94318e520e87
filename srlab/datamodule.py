"""A Lightning DataModule over the self-collected dataset, with labels derived from poses.

Batches are dicts:
    image          (B, H, W, 3) uint8 wrist image, augmented for training (see shuffle_others)
    stage_image    (B, H, W, 3) uint8 the same frame never augmented: what the stage classifier
                   sees, since the other objects are exactly what tells stages apart
    stage          (B,) int64
    action         (B, 4) float32, the reaching label in [-1, 1] (fractions of the limits)
    reached        (B,) float32 in {0, 1}
    relative_pose  (B, 4) float32, the bottleneck in the gripper frame (m, m, m, rad)
The split into train and validation is by trajectory, never by frame.

Every random draw of a training epoch (the order of the frames, each frame's augmentation) is
keyed by the seed and the epoch number (:class:`EpochShuffle`), never carried over from the
epochs before, so a training resumed from a checkpoint at an epoch's end goes on exactly as an
uninterrupted one would.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from srlab.config import LabelConfig
from srlab.dataset import Frames, TrajectoryStore
from srlab.labels import reach_action, reached, relative_bottleneck
from srlab.seeding import TRAIN, generator


def shuffle_others(image: np.ndarray, segments: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Erase the objects a stage is not about and, half the time, paste them back shifted by up
    to half the image (onto table only, never over the reference or the gripper): where they
    are in the image then tells nothing about the label.

    image (H, W, 3) uint8; segments (H, W) uint8, 0 table, 1 other objects, 2 the rest.
    """
    others, table = segments == 1, segments == 0
    if not others.any() or not table.any():
        return image
    out = image.copy()
    out[others] = np.median(image[table], axis=0).astype(np.uint8)
    if rng.random() < 0.5:
        h, w = others.shape
        dy, dx = rng.integers(-h // 2, h // 2 + 1), rng.integers(-w // 2, w // 2 + 1)
        src_y, dst_y = slice(max(0, -dy), min(h, h - dy)), slice(max(0, dy), min(h, h + dy))
        src_x, dst_x = slice(max(0, -dx), min(w, w - dx)), slice(max(0, dx), min(w, w + dx))
        moved = others[src_y, src_x] & (table | others)[dst_y, dst_x]
        region = out[dst_y, dst_x]
        region[moved] = image[src_y, src_x][moved]
    return out


class FrameDataset(Dataset):
    """Frames with their labels; ``augment_prob`` > 0 applies :func:`shuffle_others`, drawn
    from a stream of its own per (seed, epoch, frame)."""

    def __init__(self, frames: Frames, index: np.ndarray, labels: LabelConfig, limits: np.ndarray,
                 tolerance: tuple[float, float], augment_prob: float = 0.0, seed: int = 0):
        rel = relative_bottleneck(frames.poses[index], frames.bottlenecks[index])
        self.augment_prob = augment_prob
        self.seed = seed
        self.epoch = 0  # set by EpochShuffle at the start of every epoch
        self.segments = frames.segments[index]
        self.images = torch.from_numpy(np.ascontiguousarray(frames.images[index]))
        self.stage = torch.from_numpy(frames.stages[index])
        self.action = torch.from_numpy(reach_action(rel, labels, limits).astype(np.float32))
        self.reached = torch.from_numpy(reached(rel, *tolerance).astype(np.float32))
        self.relative_pose = torch.from_numpy(rel.astype(np.float32))

    def __len__(self) -> int:
        return len(self.stage)

    def __getitem__(self, i):
        image = original = self.images[i]
        if self.augment_prob:
            rng = generator(self.seed, TRAIN, 1, self.epoch, i)
            if rng.random() < self.augment_prob:
                image = torch.from_numpy(shuffle_others(image.numpy(), self.segments[i], rng))
        return {"image": image, "stage_image": original, "stage": self.stage[i], "action": self.action[i],
                "reached": self.reached[i], "relative_pose": self.relative_pose[i]}


class EpochShuffle(Sampler):
    """A fresh permutation of ``dataset`` per epoch, from ``(seed, epoch)`` alone; it tells the
    dataset the epoch too, for its augmentation. Lightning calls :meth:`set_epoch` before
    every epoch, a resumed fit included."""

    def __init__(self, dataset: FrameDataset, seed: int):
        self.dataset, self.seed, self.epoch = dataset, seed, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = self.dataset.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.dataset)

    def __iter__(self):
        return iter(generator(self.seed, TRAIN, 2, self.epoch).permutation(len(self.dataset)).tolist())


class SelfReplayDataModule(L.LightningDataModule):
    def __init__(self, dataset_dir: Path, labels: LabelConfig, limits: np.ndarray,
                 tolerance: tuple[float, float], batch_size: int, seed: int,
                 val_fraction: float = 0.1, augment_prob: float = 0.0):
        """``tolerance``: (m, deg) within which a frame counts as at the bottleneck;
        ``augment_prob``: share of training frames whose other objects are shuffled."""
        super().__init__()
        self.tolerance = tolerance
        self.augment_prob = augment_prob
        self.store = TrajectoryStore(dataset_dir)
        self.labels, self.limits = labels, np.asarray(limits, float)
        self.batch_size, self.seed, self.val_fraction = batch_size, seed, val_fraction
        self.train_set: FrameDataset | None = None
        self.val_set: FrameDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return
        frames = self.store.load()
        trajectories = np.unique(frames.trajectories)
        rng = generator(self.seed, TRAIN, 0)
        n_val = int(round(self.val_fraction * len(trajectories))) if len(trajectories) > 1 else 0
        val_traj = rng.choice(trajectories, size=n_val, replace=False)
        is_val = np.isin(frames.trajectories, val_traj)
        self.train_set = FrameDataset(frames, np.flatnonzero(~is_val), self.labels, self.limits,
                                      self.tolerance, self.augment_prob, self.seed)
        self.val_set = FrameDataset(frames, np.flatnonzero(is_val), self.labels, self.limits,
                                    self.tolerance)

    def train_dataloader(self) -> DataLoader:
        return DataLoader(self.train_set, batch_size=self.batch_size,
                          sampler=EpochShuffle(self.train_set, self.seed),
                          drop_last=len(self.train_set) > self.batch_size)

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val_set, batch_size=4 * self.batch_size)
