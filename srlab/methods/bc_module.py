"""The behavioural-cloning network and its training (:mod:`srlab.methods.bc`): one DSAE with
an MLP head, as each of Self-Replay's reaching nets (:class:`srlab.learning.networks.DSAE`,
:class:`srlab.learning.networks.MLPHead`), trained by a Lightning Trainer on the operator's
demonstrations, with Self-Replay's logger, resume checkpoint and ``policy.ckpt``.

Frames (F of them, from D demos):
    images    (F, H, W, 3) uint8, the wrist camera as rendered
    velocity  (F, 4) float32, the gripper-frame (vx, vy, vz, vyaw) the operator commanded, as
              fractions of the robot's limits in [-1, 1] (the units of Self-Replay's labels)
    grip      (F,) float32, 1 where the operator's grip was closed
    demo      (F,) int64, the demo each frame is from: the validation split takes whole demos
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import Dataset

from srlab.config import TrainerConfig
from srlab.learning.datamodule import SplitDataModule
from srlab.learning.labels import velocity_limits
from srlab.learning.optim import adam_with_schedule
from srlab.learning.networks import MLPHead, build_encoder, frames_to_input
from srlab.learning.train import fit_facts, load_checkpoint, resumable_fit, save_policy
from srlab.seeding import bc_split_rng

log = logging.getLogger(__name__)


@dataclass
class DemoFrames:
    """Every frame of the demos with its labels (shapes: the module's docstring)."""

    images: np.ndarray
    velocity: np.ndarray
    grip: np.ndarray
    demo: np.ndarray

    def __len__(self) -> int:
        return len(self.grip)


def last_frames(demo: np.ndarray) -> np.ndarray:
    """(F,) for every frame the index of its demo's last frame (a demo's frames are
    consecutive, in time order)."""
    ends = np.flatnonzero(np.append(demo[1:] != demo[:-1], True))
    return ends[np.searchsorted(ends, np.arange(len(demo)))]


class DemoTensors(Dataset):
    """Every frame of the demos as tensors (``images``, ``velocity``, ``grip``) and each
    frame's demo's last frame (``last``), for data sets that read other frames than the one
    they are at (goals, windows: RIL's, LMP's). ``epoch``: set by
    :class:`srlab.learning.datamodule.EpochShuffle` at the start of every epoch."""

    def __init__(self, frames: DemoFrames):
        self.images = torch.from_numpy(np.ascontiguousarray(frames.images))
        self.velocity = torch.from_numpy(frames.velocity.astype(np.float32))
        self.grip = torch.from_numpy(frames.grip.astype(np.float32))
        self.last = last_frames(frames.demo)
        self.epoch = 0


def validation_demos(demos: int, val_fraction: float, seed: int) -> np.ndarray:
    """The demos held out: ``round(val_fraction * demos)`` of them (at least one left to train
    on), drawn from the run's seed."""
    n_val = min(int(round(val_fraction * demos)), demos - 1)
    return np.sort(bc_split_rng(seed).choice(demos, size=n_val, replace=False))


class FrameSet(Dataset):
    """Some of the frames, as batches of ``image`` uint8 (B, H, W, 3), ``velocity`` (B, 4),
    ``grip`` (B,). ``epoch``: set by :class:`srlab.learning.datamodule.EpochShuffle`."""

    def __init__(self, frames: DemoFrames, index: np.ndarray):
        self.images = torch.from_numpy(np.ascontiguousarray(frames.images[index]))
        self.velocity = torch.from_numpy(frames.velocity[index].astype(np.float32))
        self.grip = torch.from_numpy(frames.grip[index].astype(np.float32))
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.grip)

    def __getitem__(self, i):
        return {"image": self.images[i], "velocity": self.velocity[i], "grip": self.grip[i]}


class DemoDataModule(SplitDataModule):
    """The frames, split into train and validation by whole demos (:func:`validation_demos`);
    each epoch's order from (seed, epoch) alone, so a resumed fit goes on as an uninterrupted
    one would."""

    def __init__(self, frames: DemoFrames, batch_size: int, seed: int, val_fraction: float):
        super().__init__()
        demos = int(frames.demo.max()) + 1 if len(frames) else 0
        self.val_demos = validation_demos(demos, val_fraction, seed) if demos else np.array([])
        is_val = np.isin(frames.demo, self.val_demos)
        self.train_set = FrameSet(frames, np.flatnonzero(~is_val))
        self.val_set = FrameSet(frames, np.flatnonzero(is_val))
        self.batch_size, self.seed = batch_size, seed
        self.demos = demos


class DemoPolicyModule(L.LightningModule, ABC):
    """What every network trained on the operator's demos shares (BC's, RIL's): uint8 frames
    in, ``losses(batch)`` (a dict with ``loss``, the total) logged per step and per epoch, Adam
    (``lr_schedule="cosine"``: to 1% of ``lr`` over the fit, as Self-Replay's). A subclass
    adds its heads and defines ``losses``; every one has this constructor, so one builder
    (:func:`build_module`) and one checkpoint loader serve them all. ``limits`` (m/s x3,
    rad/s) travel with the checkpoint, so a policy scales the output as it was trained."""

    def __init__(self, keypoints: int = 8, hidden: tuple = (256, 256), image_size: int = 64,
                 encoder: dict | None = None, lr: float = 1e-3, lr_schedule: str = "constant",
                 weight_decay: float = 0.0, recon_weight: float = 1.0,
                 limits: tuple = (0.1, 0.1, 0.1, 0.8)):
        super().__init__()
        self.save_hyperparameters()
        self.encoder = build_encoder(encoder, keypoints, image_size)

    def images_to_input(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 (B, H, W, 3) or (H, W, 3) -> float (B, 3, H, W) in [0, 1], module's device."""
        return frames_to_input(images, self.device)

    @abstractmethod
    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total to minimise) and whatever else is logged, for one batch."""

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        losses = self.losses(batch)
        for name, value in losses.items():
            self.log(f"train/{name}", value, on_step=True, on_epoch=True,
                     prog_bar=name == "loss", batch_size=len(batch["grip"]))
        return losses["loss"]

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        for name, value in self.losses(batch).items():
            self.log(f"val/{name}", value, on_epoch=True, prog_bar=name == "loss",
                     batch_size=len(batch["grip"]))

    def configure_optimizers(self):
        return adam_with_schedule(self)


class BCModule(DemoPolicyModule):
    """f_BC(o) -> a: wrist image -> gripper-frame velocity (tanh, fractions of ``limits``) and
    a grip logit. Losses: MSE on the velocity, BCE on the grip, and the DSAE's reconstruction
    (weighted ``recon_weight``), as Self-Replay's nets are trained. Arguments: those of
    :class:`DemoPolicyModule`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.head = MLPHead(2 * self.hparams.keypoints, 5, tuple(self.hparams.hidden))

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        """images: float (B, 3, H, W) in [0, 1] -> ``velocity`` (B, 4) in [-1, 1],
        ``grip_logit`` (B,), ``reconstruction`` (B, 1, r, r)."""
        keypoints, reconstruction = self.encoder(images)
        out = self.head(keypoints.flatten(1))
        return {"velocity": torch.tanh(out[:, :4]), "grip_logit": out[:, 4],
                "reconstruction": reconstruction}

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total), ``velocity_loss``, ``grip_loss``, ``recon_loss``, and
        ``grip_acc`` (not a loss): scalars for one batch (see :class:`FrameSet`)."""
        images = self.images_to_input(batch["image"])
        out = self(images)
        losses = {
            "velocity_loss": F.mse_loss(out["velocity"], batch["velocity"]),
            "grip_loss": F.binary_cross_entropy_with_logits(out["grip_logit"], batch["grip"]),
            "recon_loss": F.mse_loss(out["reconstruction"], self.encoder.recon_target(images)),
        }
        losses["loss"] = (losses["velocity_loss"] + losses["grip_loss"]
                          + self.hparams.recon_weight * losses["recon_loss"])
        losses["grip_acc"] = ((out["grip_logit"] > 0) == (batch["grip"] > 0.5)).float().mean()
        return losses

    @torch.no_grad()
    def predict(self, images: np.ndarray | torch.Tensor) -> dict[str, np.ndarray]:
        """uint8 (B, H, W, 3) or one (H, W, 3) frame -> ``velocity`` (B, 4) in [-1, 1],
        ``grip_prob`` (B,). Runs in eval mode and restores the previous mode."""
        was_training = self.training
        self.eval()
        try:
            out = self(self.images_to_input(images))
        finally:
            self.train(was_training)
        return {"velocity": out["velocity"].cpu().numpy(),
                "grip_prob": torch.sigmoid(out["grip_logit"]).cpu().numpy()}


def build_module(cfg, module_class: type[DemoPolicyModule] | None = None,
                 **extra) -> DemoPolicyModule:
    """The network (``module_class``, :class:`BCModule` by default) from a run's config: the
    task's keypoints, the ``network`` group's encoder, hidden layers and optimiser, the
    robot's image size and limits; ``extra``: the class's own arguments."""
    net = cfg.network
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    return (module_class or BCModule)(
        keypoints=cfg.task.keypoints, hidden=tuple(net.hidden), image_size=cfg.robot.image_size,
        encoder=dict(net.encoder), lr=net.lr, lr_schedule=net.lr_schedule,
        weight_decay=net.weight_decay, recon_weight=net.recon_weight,
        limits=tuple(float(v) for v in limits), **extra)


def fit(cfg, run_dir: Path, frames: DemoFrames, logger=None) -> dict:
    """Train BC on ``frames`` (:func:`fit_on_demos`)."""
    data = DemoDataModule(frames, cfg.budget.batch_size, cfg.seed, cfg.method.val_fraction)
    return fit_on_demos(cfg, run_dir, data, lambda: build_module(cfg), logger)


def fit_on_demos(cfg, run_dir: Path, data, build: Callable[[], DemoPolicyModule], logger=None,
                 seed: int | None = None) -> dict:
    """``budget.epochs`` of the module ``build()`` makes, its weights drawn from ``seed``
    (None: the run's), on ``data`` (a data module split by whole demos, with ``demos`` and
    ``val_demos``); writes ``run_dir/policy.ckpt`` (while it runs, ``checkpoints/last.ckpt``,
    from which an interrupted fit resumes); returns the training facts for results.json."""
    L.seed_everything(cfg.seed if seed is None else seed, workers=True, verbose=False)
    module = build()
    # (no demo held out, as with BC-1: nothing to validate on). One device: a few demos' nets,
    # and only Self-Replay's fit is checked on several (trainer.devices is refused for BC).
    trainer, seconds = resumable_fit(cfg.budget.epochs, run_dir, module, data, logger,
                                     trainer_cfg=TrainerConfig(cfg.trainer.accelerator,
                                                              precision=cfg.trainer.precision),
                                     limit_val_batches=1.0 if len(data.val_set) else 0)
    save_policy(trainer, run_dir)
    log.info("trained %d epochs on %d frames of %d demos (%s) in %.0f s", cfg.budget.epochs,
             len(data.train_set), data.demos - len(data.val_demos),
             trainer.strategy.root_device, seconds)
    return {**fit_facts(cfg, trainer, data, seconds),
            "val_demos": [int(k) for k in data.val_demos]}


def load_module(run_dir: Path) -> BCModule:
    """The trained network of ``run_dir`` (its ``policy.ckpt``), in eval mode on the CPU."""
    return load_checkpoint(BCModule, Path(run_dir))
