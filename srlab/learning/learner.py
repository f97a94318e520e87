"""The one training module of Self-Replay: stage classifier, reach policies, reached classifiers.

Nets, named as in the paper and used as keys throughout (``net`` arguments, module dicts):

- ``stage``: the stage classifier n(o), wrist image -> logits over the ``num_stages`` stages.
- ``reach_{j}``: stage j's bottleneck-reaching policy pi_j(o) -> (vx, vy, vz, vyaw), the
  gripper-frame velocity normalised to [-1, 1] (tanh output).
- ``reached_{j}``: stage j's bottleneck-reached classifier r_j(o) -> one logit.

Each net is a DSAE (keypoints) plus an MLP head. By default every net has its own DSAE, as in the
paper, so each learns keypoints for its own question; ``shared_encoder=True`` feeds all heads
from one DSAE. Stage j's reach and reached nets only ever learn from frames of stage j.

``head="pose"`` is the ablation of the paper's velocity and classifier heads: ``reach_{j}``
regresses the bottleneck's pose relative to the gripper, (dx, dy, dz, dyaw) in the gripper
frame, and both the reaching action (the proportional law that labels the velocity head) and
the reached test (inside the task's tolerance) are derived from that estimate; there are no
``reached_{j}`` nets.
"""

from __future__ import annotations

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from srlab.learning.networks import DSAE, MLPHead

SHARED = "shared"


def reach_net(stage: int) -> str:
    return f"reach_{stage}"


def reached_net(stage: int) -> str:
    return f"reached_{stage}"


class SelfReplayModule(L.LightningModule):
    """Trains every Self-Replay net from batches of self-replayed wrist frames.

    A batch is a dict:
      ``image`` uint8 (B, H, W, 3), as rendered; ``stage`` int64 (B,), in [0, num_stages);
      ``stage_image`` (optional) uint8 (B, H, W, 3): the stage classifier's input when given
      (the un-augmented frame; per-network encoders only);
      ``action`` float32 (B, 4), gripper-frame (vx, vy, vz, vyaw) in [-1, 1];
      ``reached`` float32 (B,), 1 where the frame is at its stage's bottleneck;
      ``relative_pose`` float32 (B, 4), gripper pose relative to the bottleneck (not used by
      these losses, accepted so richer heads can share the dataset).
    """

    def __init__(
        self,
        num_stages: int,
        keypoints: int = 16,
        shared_encoder: bool = False,
        lr: float = 1e-3,
        lr_schedule: str = "constant",
        weight_decay: float = 0.0,
        recon_weight: float = 1.0,
        reached_pos_weight: float = 5.0,
        hidden: tuple = (256, 256),
        image_size: int = 64,
        head: str = "velocity",
        pose_scale: tuple = (0.1, 0.1, 0.1, 1.0),
        pose_transform: str = "linear",
        gains: tuple = (5.0, 4.0),
        limits: tuple = (0.1, 0.1, 0.1, 0.8),
        tolerance: tuple = (0.005, 10.0),
        reached_sharpness: float = 8.0,
    ):
        """``head``: "velocity" (the paper) or "pose". For "pose": the regression target is
        the relative pose divided by ``pose_scale`` (m, m, m, rad), or with ``pose_transform``
        "log" sign(x) log(1 + |x| / pose_scale); ``gains`` (linear, yaw),
        ``limits`` (m/s x3, rad/s) and ``tolerance`` (m, deg) turn it into the action and the
        reached logit, ``reached_sharpness`` * (1 - the larger of the two tolerance ratios)."""
        super().__init__()
        self.save_hyperparameters()
        if num_stages < 1:
            raise ValueError(f"num_stages must be >= 1, got {num_stages}")
        if head not in ("velocity", "pose"):
            raise ValueError(f"head must be 'velocity' or 'pose', got {head!r}")
        self.num_stages = num_stages
        self.shared_encoder = shared_encoder
        self.head = head
        out_dims = {"stage": num_stages}
        for j in range(num_stages):
            out_dims[reach_net(j)] = 4
            if head == "velocity":
                out_dims[reached_net(j)] = 1
        self.nets = tuple(out_dims)
        self.register_buffer("pose_scale", torch.tensor(pose_scale, dtype=torch.float32),
                             persistent=False)
        self.register_buffer("limits", torch.tensor(limits, dtype=torch.float32), persistent=False)
        encoder_names = (SHARED,) if shared_encoder else self.nets
        self.encoders = nn.ModuleDict(
            {name: DSAE(keypoints, image_size=image_size) for name in encoder_names})
        self.heads = nn.ModuleDict(
            {name: MLPHead(2 * keypoints, dim, hidden) for name, dim in out_dims.items()})
        self.register_buffer("reached_pos_weight", torch.tensor(float(reached_pos_weight)),
                             persistent=False)

    def encoder(self, net: str) -> DSAE:
        """The DSAE that feeds ``net`` ("stage", "reach_{j}" or "reached_{j}")."""
        if net not in self.heads:
            raise ValueError(f"unknown net {net!r}; expected one of {self.nets}")
        return self.encoders[SHARED if self.shared_encoder else net]

    def images_to_input(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 (B, H, W, 3) or (H, W, 3) -> float (B, 3, H, W) in [0, 1], module's device."""
        if isinstance(images, np.ndarray) and not images.flags.writeable:
            # torch cannot wrap a read-only array without a warning; the copy is one small frame.
            images = images.copy()
        images = torch.as_tensor(images)
        if images.dtype != torch.uint8:
            raise TypeError(f"images must be uint8 as rendered, got {images.dtype}")
        if images.dim() == 3:
            images = images.unsqueeze(0)
        return images.to(self.device).permute(0, 3, 1, 2).float().div_(255)

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        """Every net on every frame.

        images: float (B, 3, H, W) in [0, 1] -> ``stage_logits`` (B, S), ``action`` (B, S, 4) in
        [-1, 1], ``reached_logits`` (B, S), where S = num_stages.
        """
        if self.shared_encoder:
            keypoints = self.encoders[SHARED].encode(images).flatten(1)
            features = dict.fromkeys(self.nets, keypoints)
        else:
            features = {net: self.encoders[net].encode(images).flatten(1) for net in self.nets}
        stages = range(self.num_stages)
        if self.head == "pose":
            pose = torch.stack([self.heads[reach_net(j)](features[reach_net(j)]) for j in stages], 1)
            pose = self.decode_pose(pose)
            return {"stage_logits": self.heads["stage"](features["stage"]),
                    "action": self.action_from_pose(pose),
                    "reached_logits": self.reached_logit_from_pose(pose),
                    "relative_pose": pose}
        return {
            "stage_logits": self.heads["stage"](features["stage"]),
            "action": torch.stack(
                [torch.tanh(self.heads[reach_net(j)](features[reach_net(j)])) for j in stages], 1),
            "reached_logits": torch.cat(
                [self.heads[reached_net(j)](features[reached_net(j)]) for j in stages], 1),
        }

    def encode_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose (m, rad) -> the pose head's regression target."""
        scaled = pose / self.pose_scale
        if self.hparams.pose_transform == "log":
            return torch.sign(scaled) * torch.log1p(scaled.abs())
        return scaled

    def decode_pose(self, output: torch.Tensor) -> torch.Tensor:
        """The inverse of :meth:`encode_pose`: the pose head's output -> (..., 4) m, rad."""
        if self.hparams.pose_transform == "log":
            # (clamped so that an untrained net cannot overflow: e^12 scales is tens of metres)
            output = torch.sign(output) * torch.expm1(output.abs().clamp(max=12.0))
        return output * self.pose_scale

    def action_from_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose -> the reaching action in [-1, 1]: the same proportional,
        norm-clipped law as the velocity head's labels (srlab.learning.labels.reach_velocity)."""
        gain_linear, gain_yaw = self.hparams.gains
        linear = self.clip_speed(gain_linear * pose[..., :3])
        yaw = (gain_yaw * pose[..., 3:]).clamp(-self.limits[3], self.limits[3])
        return torch.cat([linear, yaw], -1) / self.limits

    def clip_speed(self, linear: torch.Tensor) -> torch.Tensor:
        """(..., 3) m/s, shortened by its norm to the speed limit (its direction kept)."""
        speed = linear.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        return linear * (self.limits[0] / speed).clamp(max=1.0)

    def reached_logit_from_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose -> (...) logit, positive inside the task's tolerance."""
        position, yaw_deg = self.hparams.tolerance
        ratio = torch.maximum(pose[..., :3].norm(dim=-1) / position,
                              pose[..., 3].abs() / np.radians(yaw_deg))
        return self.hparams.reached_sharpness * (1.0 - ratio)

    def _run(self, batch: dict) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """Losses of a mixed-stage batch, and the predictions that validation scores.

        Frames are sorted by stage once, so stage j's DSAEs run on stage j's frames only; the
        per-frame reach and reached terms are then means over the whole batch, each frame
        scored by its own stage's heads. A stage with no frames in the batch adds no term.
        """
        images = self.images_to_input(batch["image"])
        stage = batch["stage"]
        recon_target = self.encoder("stage").recon_target(images)
        recon_losses = []

        def encode(net: str, x: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
            keypoints, reconstruction = self.encoders[net](x)
            recon_losses.append(F.mse_loss(reconstruction, target))
            return keypoints.flatten(1)

        if self.shared_encoder:
            shared_features = encode(SHARED, images, recon_target)
            stage_features = shared_features
        else:
            # The stage network sees the frame un-augmented: which other objects are where
            # (cube A on the pad or not) is what distinguishes stages.
            stage_images = images
            if "stage_image" in batch:
                stage_images = self.images_to_input(batch["stage_image"])
            stage_features = encode("stage", stage_images,
                                    self.encoder("stage").recon_target(stage_images))
        stage_logits = self.heads["stage"](stage_features)

        order = torch.argsort(stage, stable=True)
        counts = torch.bincount(stage, minlength=self.num_stages).tolist()
        if len(counts) > self.num_stages:
            raise ValueError(f"stage labels reach {len(counts) - 1}, module has {self.num_stages}")
        if self.shared_encoder:
            stage_splits = shared_features[order].split(counts)
        else:
            stage_splits = tuple(zip(images[order].split(counts),
                                     recon_target[order].split(counts)))
        actions, reached_logits = [], []
        for j, count in enumerate(counts):
            if count == 0:
                continue
            if self.shared_encoder:
                reach_features = reached_features = stage_splits[j]
            else:
                x, target = stage_splits[j]
                reach_features = encode(reach_net(j), x, target)
                if self.head == "velocity":
                    reached_features = encode(reached_net(j), x, target)
            if self.head == "pose":
                actions.append(self.heads[reach_net(j)](reach_features))
                reached_logits.append(self.reached_logit_from_pose(self.decode_pose(actions[-1])))
            else:
                actions.append(torch.tanh(self.heads[reach_net(j)](reach_features)))
                reached_logits.append(self.heads[reached_net(j)](reached_features).squeeze(1))
        action, reached = torch.cat(actions), torch.cat(reached_logits)
        action_target, reached_target = batch["action"][order], batch["reached"][order]
        if self.head == "pose":
            # The regression target: the relative pose, scaled to about unit range.
            action_target = self.encode_pose(batch["relative_pose"][order])
            reached_loss = torch.zeros((), device=action.device)
        else:
            reached_loss = F.binary_cross_entropy_with_logits(
                reached, reached_target, pos_weight=self.reached_pos_weight)

        losses = {
            "stage_loss": F.cross_entropy(stage_logits, stage),
            "reach_loss": F.mse_loss(action, action_target),
            "reached_loss": reached_loss,
            # Summed, not averaged: each DSAE has its own weights, so each gets its full
            # reconstruction gradient however many DSAEs ran on this batch.
            "recon_loss": torch.stack(recon_losses).sum(),
        }
        losses["loss"] = (losses["stage_loss"] + losses["reach_loss"] + losses["reached_loss"]
                          + self.hparams.recon_weight * losses["recon_loss"])
        predictions = {"stage_logits": stage_logits, "reached_logits": reached,
                       "reached_target": reached_target,
                       "relative_pose": self.implied_pose(action),
                       "relative_pose_target": batch["relative_pose"][order]}
        return losses, predictions

    def with_height(self, out: dict[str, torch.Tensor], dz: torch.Tensor) -> dict[str, torch.Tensor]:
        """``out`` (of :meth:`forward`) with the bottleneck's height above the gripper ``dz``
        ((S,) or (B, S), m) put in place of the networks' view of it. The pose head: the
        estimate's dz replaced, its action and reached test derived again. The velocity head:
        the command's vertical part is the same proportional law on ``dz`` (the linear part
        clipped by its norm again), and r_j may fire only within the tolerance of that height.
        """
        dz = dz.expand(out["action"].shape[:2])
        if self.head == "pose":
            pose = out["relative_pose"].clone()
            pose[..., 2] = dz
            return {**out, "relative_pose": pose, "action": self.action_from_pose(pose),
                    "reached_logits": self.reached_logit_from_pose(pose)}
        velocity = out["action"] * self.limits
        velocity[..., 2] = self.hparams.gains[0] * dz
        velocity[..., :3] = self.clip_speed(velocity[..., :3])
        outside = dz.abs() >= self.hparams.tolerance[0]
        reached = out["reached_logits"].masked_fill(outside, -torch.inf)
        return {**out, "action": velocity / self.limits, "reached_logits": reached}

    def implied_pose(self, output: torch.Tensor) -> torch.Tensor:
        """(..., 4) the bottleneck pose (m, rad, gripper frame) the reaching output stands for:
        the pose head's estimate, or what the velocity head's command implies through the
        proportional law (exact where the command is not clipped: within limit / gain)."""
        if self.head == "pose":
            return self.decode_pose(output)
        gain_linear, gain_yaw = self.hparams.gains
        gains = torch.tensor([gain_linear] * 3 + [gain_yaw], device=output.device)
        return output * self.limits / gains

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total to minimise), ``stage_loss``, ``reach_loss``, ``reached_loss``,
        ``recon_loss``: scalar tensors for one batch (the dict described on the class)."""
        return self._run(batch)[0]

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        losses = self.losses(batch)
        batch_size = batch["stage"].shape[0]
        for name, value in losses.items():
            self.log(f"train/{name}", value, on_step=True, on_epoch=True,
                     prog_bar=name == "loss", batch_size=batch_size)
        return losses["loss"]

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        losses, predictions = self._run(batch)
        stage = batch["stage"]
        batch_size = stage.shape[0]
        reached_pred = predictions["reached_logits"] > 0
        reached_true = predictions["reached_target"] > 0.5
        metrics = {
            "val/loss": losses["loss"],
            "val/stage_acc": (predictions["stage_logits"].argmax(1) == stage).float().mean(),
            "val/reach_mse": losses["reach_loss"],
            "val/reached_acc": (reached_pred == reached_true).float().mean(),
        }
        for name, value in metrics.items():
            self.log(name, value, on_epoch=True, prog_bar=name == "val/loss",
                     batch_size=batch_size)
        # Precision where it decides the interaction: frames within 2 cm of the bottleneck.
        target = predictions["relative_pose_target"]
        near = target[:, :3].norm(dim=1) < 0.02
        if near.any():
            error = predictions["relative_pose"][near] - target[near]
            self.log("val/near_error_mm", 1000 * error[:, :3].norm(dim=1).mean(), on_epoch=True,
                     batch_size=int(near.sum()))
            self.log("val/near_yaw_error_deg", torch.rad2deg(error[:, 3].abs()).mean(),
                     on_epoch=True, batch_size=int(near.sum()))
        positives = int(reached_true.sum())
        if positives:
            # Weighting each batch by its positives makes the epoch mean the pooled recall.
            self.log("val/reached_recall", reached_pred[reached_true].float().mean(),
                     on_epoch=True, batch_size=positives)

    def optimizer(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr,
                                weight_decay=self.hparams.weight_decay)

    def configure_optimizers(self):
        """Adam; with ``lr_schedule="cosine"`` and a Trainer, the rate decays along a cosine to
        1% of ``lr`` over the fit's steps, so the last epochs settle the fine precision that
        a constant rate keeps shaking."""
        optimizer = self.optimizer()
        if self.hparams.lr_schedule != "cosine" or self._trainer is None:
            return optimizer
        steps = max(1, int(self.trainer.estimated_stepping_batches))
        schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=steps,
                                                              eta_min=0.01 * self.hparams.lr)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}

    @torch.no_grad()
    def predict(self, images: np.ndarray | torch.Tensor,
                dz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """What the controller needs at one control step, for every stage at once.

        images: uint8 (B, H, W, 3), or one (H, W, 3) frame, taken as a batch of one ->
        ``stage_probs`` (B, S), ``action`` (B, S, 4) in [-1, 1] (gripper-frame normalised
        velocity per stage's reach policy), ``reached_prob`` (B, S). Runs in eval mode and
        restores the previous mode.

        ``dz`` (S,) or (B, S), m: each stage's bottleneck height above the gripper, known
        without the image (see :meth:`with_height`); the reaching outputs then take it in
        place of their own estimate of it.
        """
        was_training = self.training
        self.eval()
        try:
            out = self(self.images_to_input(images))
            if dz is not None:
                out = self.with_height(out, torch.as_tensor(dz, dtype=torch.float32,
                                                             device=self.device))
        finally:
            self.train(was_training)
        return {
            "stage_probs": torch.softmax(out["stage_logits"], 1).cpu().numpy(),
            "action": out["action"].cpu().numpy(),
            "reached_prob": torch.sigmoid(out["reached_logits"]).cpu().numpy(),
        }
