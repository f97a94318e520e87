"""A Lightning DataModule over the self-collected dataset, with labels derived from poses.

Batches are dicts:
    image          (B, H, W, 3) uint8 wrist image, augmented for training
                   (:class:`srlab.learning.augment.Augmentation`)
    stage_image    (B, H, W, 3) uint8 the same frame, its other objects not shuffled away: what
                   the stage classifier sees, since the other objects are what tells stages
                   apart (colour jitter and pasted distractors it gets as the image does; with
                   ``stage_shuffle`` its object groups moved apart,
                   :func:`srlab.learning.augment.shuffle_groups`)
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
from srlab.data.dataset import DatasetError, Frames, TrajectoryStore, segment_groups
from srlab.learning.augment import Augmentation
from srlab.learning.labels import reach_action, reached, relative_bottleneck
from srlab.seeding import TRAIN, generator


class FrameDataset(Dataset):
    """Frames with their labels, augmented by ``augment`` (:class:`Augmentation`), drawn from
    a stream of its own per (seed, epoch, frame)."""

    def __init__(self, frames: Frames, index: np.ndarray, labels: LabelConfig, limits: np.ndarray,
                 tolerance: tuple[float, float], augment: Augmentation = Augmentation(),
                 seed: int = 0):
        rel = relative_bottleneck(frames.poses[index], frames.bottlenecks[index])
        self.augment = augment
        self.seed = seed
        self.epoch = 0  # set by EpochShuffle at the start of every epoch
        if augment.stage_shuffle and not any(
                segment_groups(frames.segments[index[k:k + 4096]]).any()
                for k in range(0, len(index), 4096)):
            raise DatasetError("network.stage_shuffle: this dataset has no object groups "
                               "(collected before srlab recorded them); collect it again")
        # The frames stay where the load put them, in memory or memory-mapped
        # (TrajectoryStore.load), shared by the training and validation sets, and are read a
        # frame at a time: row ``rows[i]`` is this set's frame i.
        self.images, self.segments, self.rows = frames.images, frames.segments, np.asarray(index)
        self.stage = torch.from_numpy(frames.stages[index])
        self.action = torch.from_numpy(reach_action(rel, labels, limits).astype(np.float32))
        self.reached = torch.from_numpy(reached(rel, *tolerance).astype(np.float32))
        self.relative_pose = torch.from_numpy(rel.astype(np.float32))

    def __len__(self) -> int:
        return len(self.stage)

    def frame(self, i: int) -> tuple[torch.Tensor, np.ndarray]:
        """Frame ``i``'s image (uint8 (H, W, 3)) and segments ((H, W)), copies of their own."""
        row = self.rows[i]
        return torch.from_numpy(np.array(self.images[row])), np.array(self.segments[row])

    def __getitem__(self, i):
        image, segments = self.frame(i)
        stage_image = image
        if self.augment:
            rng = generator(self.seed, TRAIN, 1, self.epoch, i)
            image, stage_image = (torch.from_numpy(a) for a in
                                  self.augment.apply(image.numpy(), segments, rng))
        return {"image": image, "stage_image": stage_image, "stage": self.stage[i],
                "action": self.action[i], "reached": self.reached[i],
                "relative_pose": self.relative_pose[i]}


class EpochShuffle(Sampler):
    """A fresh permutation of ``dataset`` per epoch, from ``(seed, epoch)`` alone; it tells the
    dataset the epoch too, for its augmentation. Lightning calls :meth:`set_epoch` before
    every epoch, a resumed fit included.

    Process ``rank`` of ``world`` (several devices) takes the permutation's places ``rank``,
    ``rank + world``, ...: with a batch of ``batch_size / world`` each, the processes' batches
    of a step together are one process's batch of that step (the last ``len % world`` places,
    inside a batch dropped anyway, are left out so that all take as many)."""

    def __init__(self, dataset: FrameDataset, seed: int, rank: int = 0, world: int = 1):
        self.dataset, self.seed, self.epoch = dataset, seed, 0
        self.rank, self.world = rank, world

    def set_epoch(self, epoch: int) -> None:
        self.epoch = self.dataset.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.dataset) // self.world

    def __iter__(self):
        order = generator(self.seed, TRAIN, 2, self.epoch).permutation(len(self.dataset))
        return iter(order[:len(self) * self.world][self.rank::self.world].tolist())


class SplitDataModule(L.LightningDataModule):
    """Loaders over a subclass's ``train_set`` and ``val_set`` with its ``batch_size`` and
    ``seed``: training frames in an order keyed by the seed and the epoch
    (:class:`EpochShuffle`)."""

    train_set: Dataset
    val_set: Dataset
    batch_size: int
    seed: int

    def train_dataloader(self) -> DataLoader:
        # (on several devices, this process's share: srlab.learning.train.resumable_fit leaves
        # the samplers to srlab; every process validates on all the validation frames)
        trainer = self.trainer
        sampler = EpochShuffle(self.train_set, self.seed, *((trainer.global_rank,
                               trainer.world_size) if trainer is not None else (0, 1)))
        return DataLoader(self.train_set, batch_size=self.batch_size, sampler=sampler,
                          drop_last=len(sampler) > self.batch_size, pin_memory=self._pin())

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val_set, batch_size=4 * self.batch_size, pin_memory=self._pin())

    def _pin(self) -> bool:
        """Batches in page-locked memory where the fit runs on a CUDA GPU (faster copies)."""
        trainer = self.trainer
        return trainer is not None and trainer.strategy.root_device.type == "cuda"


class SelfReplayDataModule(SplitDataModule):
    def __init__(self, dataset_dir: Path, labels: LabelConfig, limits: np.ndarray,
                 tolerance: tuple[float, float], batch_size: int, seed: int,
                 val_fraction: float = 0.1, augment: Augmentation = Augmentation(),
                 frames: str = "memory"):
        """``tolerance``: (m, deg) within which a frame counts as at the bottleneck;
        ``augment``: what is done to the training frames (validation frames stay as they are);
        ``frames``: where they are read from (``trainer.frames``)."""
        super().__init__()
        self.frames = frames
        self.tolerance = tolerance
        self.augment = augment
        self.store = TrajectoryStore(dataset_dir)
        self.labels, self.limits = labels, np.asarray(limits, float)
        self.batch_size, self.seed, self.val_fraction = batch_size, seed, val_fraction
        self.train_set: FrameDataset | None = None
        self.val_set: FrameDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return
        frames = self.store.load(mapped=self.store.maps_frames(self.frames))
        trajectories = np.unique(frames.trajectories)
        rng = generator(self.seed, TRAIN, 0)
        n_val = int(round(self.val_fraction * len(trajectories))) if len(trajectories) > 1 else 0
        val_traj = rng.choice(trajectories, size=n_val, replace=False)
        is_val = np.isin(frames.trajectories, val_traj)
        self.train_set = FrameDataset(frames, np.flatnonzero(~is_val), self.labels, self.limits,
                                      self.tolerance, self.augment, self.seed)
        self.val_set = FrameDataset(frames, np.flatnonzero(is_val), self.labels, self.limits,
                                    self.tolerance)
