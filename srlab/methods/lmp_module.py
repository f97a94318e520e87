"""Latent Motor Plans' networks and training (:mod:`srlab.methods.lmp`): one DSAE that turns
every wrist image into keypoints; a plan recogniser, a bidirectional GRU over a window of the
demo (keypoints and actions) that gives a Gaussian posterior over latent plans; a plan
proposer, an MLP from the window's first and goal keypoints to a Gaussian prior; and a policy,
an MLP from the present's keypoints, the goal's and a plan to the action.

Training (Lynch et al. 2019, "Learning Latent Plans from Play", their Algorithm 1): a window
of ``window`` control steps from frame k of a demo, the goal its frame k + window (a demo's
last frame where the demo ends sooner); a plan z drawn from the recogniser's posterior (the
reparameterisation trick) is decoded by the policy into every step's action of the window;
loss = the action loss + ``beta`` KL(posterior || prior) (+ the DSAE's reconstruction, as
every DSAE here is trained). On a 2-core CPU the window is read every ``stride`` steps: the
recogniser sees those frames and their actions, and the action loss is the mean over them
(an unbiased estimate of the mean over every step of the window), so a window costs
window/stride + 1 images instead of window + 1. Each epoch takes one window in every
``stride`` frames, its start shifted by a draw keyed by (seed, epoch, window), so every frame
is a window's start about as often as in Lynch et al.'s uniform sampling and a resumed fit
draws as an uninterrupted one would.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from srlab.learning.datamodule import SplitDataModule
from srlab.learning.networks import MLPHead
from srlab.learning.train import load_checkpoint
from srlab.methods.bc_module import (
    DemoFrames, DemoPolicyModule, DemoTensors, build_module, fit_on_demos, validation_demos,
)
from srlab.seeding import TRAIN, generator

WINDOWS = 6  # the sub-stream of (seed, TRAIN) that shifts the windows' starts


class WindowSet(DemoTensors):
    """Windows of the demos ``demos``: one in every ``stride`` frames of each, its start
    shifted per (seed, epoch, window). Items: ``images`` uint8 (n, H, W, 3), the window read
    every ``stride`` steps (n = window / stride), ``goal`` uint8 (H, W, 3), ``velocity``
    (n, 4) and ``grip`` (n,) of those steps."""

    def __init__(self, frames: DemoFrames, demos: np.ndarray, window: int, stride: int,
                 seed: int):
        super().__init__(frames)
        self.window, self.stride, self.seed = window, stride, seed
        self.starts = np.flatnonzero(np.isin(frames.demo, demos)
                                     & (np.arange(len(frames)) % stride == 0))

    def __len__(self) -> int:
        return len(self.starts)

    def steps(self, i: int) -> tuple[np.ndarray, int]:
        """(the frames window ``i`` reads, its goal frame) this epoch."""
        shift = int(generator(self.seed, TRAIN, WINDOWS, self.epoch, i).integers(self.stride))
        start = int(self.starts[i])
        end = int(self.last[start])
        start = min(start + shift, end)
        steps = np.minimum(start + np.arange(0, self.window, self.stride), end)
        return steps, min(start + self.window, end)

    def __getitem__(self, i):
        steps, goal = self.steps(i)
        index = torch.from_numpy(steps)
        return {"images": self.images[index], "goal": self.images[goal],
                "velocity": self.velocity[index], "grip": self.grip[index]}


class WindowDataModule(SplitDataModule):
    """The demos' windows split into train and validation by whole demos, as BC's frames."""

    def __init__(self, frames: DemoFrames, batch_size: int, seed: int, val_fraction: float,
                 window: int, stride: int):
        super().__init__()
        demos = int(frames.demo.max()) + 1 if len(frames) else 0
        self.val_demos = validation_demos(demos, val_fraction, seed) if demos else np.array([])
        train_demos = np.setdiff1d(np.arange(demos), self.val_demos)
        self.train_set = WindowSet(frames, train_demos, window, stride, seed)
        self.val_set = WindowSet(frames, self.val_demos, window, stride, seed)
        # budget.batch_size counts frames: as many windows as hold that many read steps
        self.batch_size = max(1, batch_size // (window // stride))
        self.seed, self.demos = seed, demos


class LMPModule(DemoPolicyModule):
    """Plan recogniser, plan proposer and plan-conditioned policy on one DSAE's keypoints
    (see the module). The action as BC's: gripper-frame velocity (tanh, fractions of
    ``limits``) and a grip logit. Arguments: those of
    :class:`srlab.methods.bc_module.DemoPolicyModule`, and ``latent`` (the plan's
    dimensions) and ``beta`` (the KL's weight)."""

    def __init__(self, latent: int = 16, beta: float = 0.01, **kwargs):
        super().__init__(**kwargs)  # (it saves latent and beta with the rest)
        keys, hidden = 2 * self.hparams.keypoints, tuple(self.hparams.hidden)
        width = hidden[0] if hidden else 64
        self.recogniser = nn.GRU(keys + 5, width, batch_first=True, bidirectional=True)
        self.posterior = nn.Linear(2 * width, 2 * latent)
        self.proposer = MLPHead(2 * keys, 2 * latent, hidden)
        self.policy = MLPHead(2 * keys + latent, 5, hidden)

    def keypoints(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 frames -> (B, 2K) keypoints."""
        return self.encoder.encode(self.images_to_input(images)).flatten(1)

    def prior(self, present: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The plan proposer: (B, 2K) present and goal keypoints -> (mean, log std) (B, Z)."""
        mean, log_std = self.proposer(torch.cat([present, goal], 1)).chunk(2, 1)
        return mean, log_std.clamp(-5, 2)

    def act(self, present: torch.Tensor, goal: torch.Tensor, plan: torch.Tensor) -> dict:
        """The policy: (B, 2K) present and goal keypoints, (B, Z) plan -> ``velocity`` (B, 4)
        in [-1, 1], ``grip_logit`` (B,)."""
        out = self.policy(torch.cat([present, goal, plan], 1))
        return {"velocity": torch.tanh(out[:, :4]), "grip_logit": out[:, 4]}

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total), ``velocity_loss``, ``grip_loss``, ``kl_loss``,
        ``recon_loss``, and ``grip_acc`` (not a loss), for a batch of :class:`WindowSet`."""
        b, n = batch["images"].shape[:2]
        frames = self.images_to_input(batch["images"].flatten(0, 1))
        keypoints, reconstruction = self.encoder(frames)
        present = keypoints.flatten(1)
        goal = self.keypoints(batch["goal"])
        actions = torch.cat([batch["velocity"], batch["grip"].unsqueeze(-1)], -1)
        windows = present.view(b, n, -1)
        sequence, _ = self.recogniser(torch.cat([windows, actions], -1))
        mean_q, log_std_q = self.posterior(sequence.mean(1)).chunk(2, 1)
        log_std_q = log_std_q.clamp(-5, 2)
        plan = mean_q + log_std_q.exp() * torch.randn_like(mean_q)
        mean_p, log_std_p = self.prior(windows[:, 0], goal)
        kl = (log_std_p - log_std_q + ((2 * log_std_q).exp() + (mean_q - mean_p) ** 2)
              / (2 * (2 * log_std_p).exp()) - 0.5).sum(1).mean()
        out = self.act(present, goal.repeat_interleave(n, 0), plan.repeat_interleave(n, 0))
        grip = batch["grip"].flatten()
        losses = {
            "velocity_loss": F.mse_loss(out["velocity"], batch["velocity"].flatten(0, 1)),
            "grip_loss": F.binary_cross_entropy_with_logits(out["grip_logit"], grip),
            "kl_loss": kl,
            "recon_loss": F.mse_loss(reconstruction, self.encoder.recon_target(frames)),
        }
        losses["loss"] = (losses["velocity_loss"] + losses["grip_loss"]
                          + self.hparams.beta * kl + self.hparams.recon_weight * losses["recon_loss"])
        losses["grip_acc"] = ((out["grip_logit"] > 0) == (grip > 0.5)).float().mean()
        return losses


def fit(cfg, run_dir: Path, frames: DemoFrames, logger=None) -> dict:
    """Train LMP on ``frames`` (:func:`srlab.methods.bc_module.fit_on_demos`)."""
    method = cfg.method
    data = WindowDataModule(frames, cfg.budget.batch_size, cfg.seed, method.val_fraction,
                            method.window, method.stride)
    facts = fit_on_demos(cfg, run_dir, data, lambda: build_module(
        cfg, LMPModule, latent=method.latent, beta=method.beta), logger)
    # (fit_on_demos counts the data module's items, here windows; results.json counts frames)
    read = method.window // method.stride
    is_val = np.isin(frames.demo, data.val_demos)
    facts.update(train_windows=facts["train_frames"], val_windows=facts["val_frames"],
                 train_frames=int((~is_val).sum()), val_frames=int(is_val.sum()))
    if facts["seconds"]:
        facts["samples_per_second"] = facts["train_windows"] * read * cfg.budget.epochs \
            / facts["seconds"]
    return facts


def load_module(run_dir: Path) -> LMPModule:
    return load_checkpoint(LMPModule, Path(run_dir))
