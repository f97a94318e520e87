"""Relay Imitation Learning's networks and training (:mod:`srlab.methods.ril`): one DSAE that
turns every wrist image (the present one and the goals) into keypoints, a high-level MLP that
proposes the keypoints of a subgoal from the present's and the goal's, and a low-level MLP that
acts towards a subgoal, trained with relay relabelling on the operator's demos.

Relay relabelling (Gupta et al. 2019, "Relay Policy Learning"): from frame t of a demo,

- the low level learns ``a_t`` from (o_t, o_{t+i}) for an ``i`` in 1..``low_window``: every
  frame a little ahead is a goal that ``a_t`` heads for;
- the high level learns, for a goal o_{t+j} with ``j`` in 1..``high_window`` (None: up to the
  demo's last frame), the subgoal o_{t+min(j, low_window)}: the frame the low level can reach
  on its way there.

Goals past a demo's last frame are its last frame. Each frame's two offsets are drawn per
(seed, epoch, frame), so a resumed fit relabels as an uninterrupted one would. Gupta et al.'s
goals and subgoals are states; here they are images, so the high level proposes the subgoal's
keypoints (the DSAE's, not the pixels) and learns them by MSE against the encoder's keypoints
of the subgoal frame, held fixed (no gradient through the target, so the encoder cannot make
subgoals trivially easy to predict; its reconstruction and the low level's action loss shape
it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from srlab.learning.datamodule import SplitDataModule
from srlab.learning.networks import MLPHead
from srlab.learning.train import load_checkpoint
from srlab.methods.bc_module import (
    DemoFrames, DemoPolicyModule, DemoTensors, build_module, fit_on_demos, validation_demos,
)
from srlab.seeding import TRAIN, generator

RELAY = 5  # the sub-stream of (seed, TRAIN) that draws the relabelling offsets


class RelayFrameSet(DemoTensors):
    """Frames ``index`` of the demos, each with its relabelled goals: batches of ``image``,
    ``low_goal`` (o_{t+i}), ``high_goal`` (o_{t+j}), ``subgoal`` (o_{t+min(j, W_l)}), all uint8
    (B, H, W, 3), and the frame's ``velocity`` (B, 4) and ``grip`` (B,)."""

    def __init__(self, frames: DemoFrames, index: np.ndarray, low_window: int,
                 high_window: int | None, seed: int):
        super().__init__(frames)
        self.index = np.asarray(index, np.int64)
        self.low_window, self.high_window, self.seed = low_window, high_window, seed

    def __len__(self) -> int:
        return len(self.index)

    def offsets(self, i: int) -> tuple[int, int]:
        """(i, j): frame ``i``'s low- and high-level goal offsets this epoch."""
        rng = generator(self.seed, TRAIN, RELAY, self.epoch, i)
        t = int(self.index[i])
        high = max(1, int(self.last[t]) - t)
        if self.high_window is not None:
            high = min(high, self.high_window)
        return int(rng.integers(1, self.low_window + 1)), int(rng.integers(1, high + 1))

    def __getitem__(self, i):
        t = int(self.index[i])
        low, high = self.offsets(i)
        end = int(self.last[t])
        return {"image": self.images[t], "low_goal": self.images[min(t + low, end)],
                "high_goal": self.images[min(t + high, end)],
                "subgoal": self.images[min(t + min(high, self.low_window), end)],
                "velocity": self.velocity[t], "grip": self.grip[t]}


class RelayDataModule(SplitDataModule):
    """The demos' frames split into train and validation by whole demos, as BC's."""

    def __init__(self, frames: DemoFrames, batch_size: int, seed: int, val_fraction: float,
                 low_window: int, high_window: int | None):
        super().__init__()
        demos = int(frames.demo.max()) + 1 if len(frames) else 0
        self.val_demos = validation_demos(demos, val_fraction, seed) if demos else np.array([])
        is_val = np.isin(frames.demo, self.val_demos)
        windows = (low_window, high_window, seed)
        self.train_set = RelayFrameSet(frames, np.flatnonzero(~is_val), *windows)
        self.val_set = RelayFrameSet(frames, np.flatnonzero(is_val), *windows)
        self.batch_size, self.seed, self.demos = batch_size, seed, demos


class RILModule(DemoPolicyModule):
    """pi_h(o, g) -> subgoal keypoints and pi_l(o, s) -> action, on one DSAE's keypoints.

    The action as BC's (:class:`srlab.methods.bc_module.BCModule`): gripper-frame velocity
    (tanh, fractions of ``limits``) and a grip logit. Losses: MSE on the velocity, BCE on the
    grip, MSE of the proposed subgoal keypoints, the DSAE's reconstruction of the present
    frame (weighted ``recon_weight``). Arguments: those of
    :class:`srlab.methods.bc_module.DemoPolicyModule`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        latent, hidden = 2 * self.hparams.keypoints, tuple(self.hparams.hidden)
        self.high = MLPHead(2 * latent, latent, hidden)
        self.low = MLPHead(2 * latent, 5, hidden)

    def keypoints(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 frames -> (B, 2K) keypoints, the latent every goal lives in."""
        return self.encoder.encode(self.images_to_input(images)).flatten(1)

    def subgoal(self, present: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """pi_h: (B, 2K) present and goal keypoints -> (B, 2K) the subgoal's."""
        return self.high(torch.cat([present, goal], 1))

    def act(self, present: torch.Tensor, subgoal: torch.Tensor) -> dict[str, torch.Tensor]:
        """pi_l: (B, 2K) present and subgoal keypoints -> ``velocity`` (B, 4) in [-1, 1],
        ``grip_logit`` (B,)."""
        out = self.low(torch.cat([present, subgoal], 1))
        return {"velocity": torch.tanh(out[:, :4]), "grip_logit": out[:, 4]}

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total), ``velocity_loss``, ``grip_loss``, ``subgoal_loss``,
        ``recon_loss``, and ``grip_acc`` (not a loss), for one batch of
        :class:`RelayFrameSet`."""
        images = self.images_to_input(batch["image"])
        n = len(images)
        goals = torch.cat([self.images_to_input(batch["low_goal"]),
                           self.images_to_input(batch["high_goal"])])
        present, reconstruction = self.encoder(images)
        present = present.flatten(1)
        low_goal, high_goal = self.encoder.encode(goals).flatten(1).split(n)
        with torch.no_grad():
            target = self.keypoints(batch["subgoal"])
        out = self.act(present, low_goal)
        losses = {
            "velocity_loss": F.mse_loss(out["velocity"], batch["velocity"]),
            "grip_loss": F.binary_cross_entropy_with_logits(out["grip_logit"], batch["grip"]),
            "subgoal_loss": F.mse_loss(self.subgoal(present, high_goal), target),
            "recon_loss": F.mse_loss(reconstruction, self.encoder.recon_target(images)),
        }
        losses["loss"] = (losses["velocity_loss"] + losses["grip_loss"] + losses["subgoal_loss"]
                          + self.hparams.recon_weight * losses["recon_loss"])
        losses["grip_acc"] = ((out["grip_logit"] > 0) == (batch["grip"] > 0.5)).float().mean()
        return losses


def fit(cfg, run_dir: Path, frames: DemoFrames, logger=None) -> dict:
    """Train RIL on ``frames`` with relay relabelling (:func:`srlab.methods.bc_module.fit_on_demos`)."""
    method = cfg.method
    data = RelayDataModule(frames, cfg.budget.batch_size, cfg.seed, method.val_fraction,
                           method.low_window, method.high_window)
    return fit_on_demos(cfg, run_dir, data, lambda: build_module(cfg, RILModule), logger)


def load_module(run_dir: Path) -> RILModule:
    return load_checkpoint(RILModule, Path(run_dir))
