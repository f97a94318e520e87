"""The one training module of Self-Replay: stage classifier, reach policies, reached classifiers.

Nets, named as in the paper and used as keys throughout (``net`` arguments, module dicts):

- ``stage``: the stage classifier n(o), wrist image -> logits over the ``num_stages`` stages.
- ``reach_{j}``: stage j's bottleneck-reaching policy pi_j(o) -> (vx, vy, vz, vyaw), the
  gripper-frame velocity normalised to [-1, 1] (tanh output).
- ``reached_{j}``: stage j's bottleneck-reached classifier r_j(o) -> one logit.

Each net is a DSAE (keypoints) plus an MLP head. By default every net has its own DSAE, as in the
paper, so each learns keypoints for its own question; ``shared_encoder=True`` feeds all heads
from one DSAE. Stage j's reach and reached nets only ever learn from frames of stage j. A
one-stage module (a one-stage task, or the active collector's networks of one stage) has no
stage net: there is nothing to tell apart, and its DSAE would double the convolutions.

What the reach nets output is the head's (:mod:`srlab.learning.heads`, named by a config node
with ``_target_``): the paper's velocity and classifier heads, or a pose head from whose
estimate the action and the reached test are derived (no ``reached_{j}`` nets). The encoder
of every net is named the same way (``encoder``, by default :class:`DSAE`), and the module
fills in its sizes (keypoints, image size).
"""

from __future__ import annotations

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from hydra.utils import instantiate
from torch import nn

from srlab.learning.heads import ReachHead, head_node
from srlab.learning.optim import adam, adam_with_schedule
from srlab.learning.networks import DSAE, MLPHead, build_encoder, frames_to_input, normalise_input

SHARED = "shared"
NEAR_SLOPE_M = 0.004  # (m) frames this close to the bottleneck measure the estimate's slope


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
        head: str | dict = "velocity",
        encoder: dict | None = None,
        pose_scale: tuple = (0.1, 0.1, 0.1, 1.0),
        pose_transform: str = "linear",
        gains: tuple = (5.0, 4.0),
        limits: tuple = (0.1, 0.1, 0.1, 0.8),
        tolerance: tuple = (0.005, 10.0),
        reached_sharpness: float = 8.0,
        stage_downsample: int = 1,
        input_norm: str = "none",
        stage_input_norm: str | None = None,
    ):
        """``head``: the reach nets' head, a config node (``_target_`` a
        :class:`srlab.learning.heads.ReachHead` and its settings), or "velocity" (the paper) /
        "pose" with ``pose_scale``, ``pose_transform`` and ``reached_sharpness`` (see
        :class:`srlab.learning.heads.PoseHead`); it is built with ``limits`` (m/s x3, rad/s),
        ``gains`` (linear, yaw) and ``tolerance`` (m, deg). ``encoder``: every net's encoder,
        a config node built with ``keypoints`` and ``image_size`` (None: :class:`DSAE`).
        ``stage_downsample``: the stage net sees the frame area-averaged by this factor (2: a
        32x32 image from a 64x64 one, a quarter of its convolutions; which stage a frame is in
        shows in what is held and where, not in millimetres); 1: the frame itself.
        ``input_norm``: what the reach and reached nets' input is normalised by
        (:func:`normalise_input`); ``stage_input_norm`` the stage net's (None: the same)."""
        super().__init__()
        self.save_hyperparameters()
        self._slope_sums: torch.Tensor | None = None  # (validation only)
        if num_stages < 1:
            raise ValueError(f"num_stages must be >= 1, got {num_stages}")
        self.num_stages = num_stages
        self.shared_encoder = shared_encoder
        if stage_downsample < 1 or image_size % stage_downsample:
            raise ValueError(f"stage_downsample must be a positive divisor of the image size "
                             f"{image_size}, got {stage_downsample}")
        if shared_encoder and stage_downsample != 1:
            raise ValueError("stage_downsample needs per-net encoders (shared_encoder=False)")
        self.norms = {"reach": input_norm, "stage": stage_input_norm or input_norm}
        if shared_encoder and self.norms["stage"] != input_norm:
            raise ValueError("stage_input_norm other than input_norm needs per-net encoders "
                             "(shared_encoder=False)")
        self.stage_downsample = stage_downsample
        self.reach_head: ReachHead = instantiate(
            head_node(head, pose_scale, pose_transform, reached_sharpness),
            limits=limits, gains=gains, tolerance=tolerance, _convert_="all")
        out_dims = {"stage": num_stages} if num_stages > 1 else {}
        for j in range(num_stages):
            out_dims[reach_net(j)] = 4
            if self.reach_head.reached_nets:
                out_dims[reached_net(j)] = 1
        self.nets = tuple(out_dims)
        encoder_names = (SHARED,) if shared_encoder else self.nets
        self.encoders = nn.ModuleDict({
            name: build_encoder(encoder, keypoints,
                                image_size // (stage_downsample if name == "stage" else 1))
            for name in encoder_names})
        self.heads = nn.ModuleDict(
            {name: MLPHead(2 * keypoints, dim, hidden) for name, dim in out_dims.items()})
        self.register_buffer("reached_pos_weight", torch.tensor(float(reached_pos_weight)),
                             persistent=False)

    def encoder(self, net: str) -> DSAE:
        """The DSAE that feeds ``net`` ("stage", "reach_{j}" or "reached_{j}")."""
        if net not in self.heads:
            raise ValueError(f"unknown net {net!r}; expected one of {self.nets}")
        return self.encoders[SHARED if self.shared_encoder else net]

    @property
    def has_stage_net(self) -> bool:
        return "stage" in self.heads

    def stage_logits(self, features: dict[str, torch.Tensor], batch_size: int) -> torch.Tensor:
        """(B, S) the stage net's logits from its features; with one stage, zeros."""
        if self.has_stage_net:
            return self.heads["stage"](features["stage"])
        return torch.zeros(batch_size, 1, device=self.device)

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        """As nn.Module's; a one-stage module drops the stage net of checkpoints from before
        one-stage modules had none (its weights never decided anything)."""
        if not self.has_stage_net:
            state_dict = {k: v for k, v in state_dict.items()
                          if not k.startswith(("encoders.stage.", "heads.stage."))}
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    def images_to_input(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 (B, H, W, 3) or (H, W, 3) -> float (B, 3, H, W) in [0, 1], module's device."""
        return frames_to_input(images, self.device)

    def net_input(self, net: str, images: torch.Tensor) -> torch.Tensor:
        """``net``'s encoder input from a float (B, 3, H, W) batch as rendered: the batch
        normalised by the net's norm, for the stage net then area-averaged by
        ``stage_downsample``."""
        if net != "stage":
            return normalise_input(images, self.norms["reach"])
        images = normalise_input(images, self.norms["stage"])
        factor = self.stage_downsample
        return images if factor == 1 else F.avg_pool2d(images, factor)

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        """Every net on every frame.

        images: float (B, 3, H, W) in [0, 1] as rendered (:meth:`images_to_input`) ->
        ``stage_logits`` (B, S), ``action`` (B, S, 4) in [-1, 1], ``reached_logits`` (B, S),
        where S = num_stages.
        """
        reach_input = self.net_input(self.nets[-1], images)
        if self.shared_encoder:
            keypoints = self.encoders[SHARED].encode(reach_input).flatten(1)
            features = dict.fromkeys(self.nets, keypoints)
        else:
            features = {net: self.encoders[net].encode(
                self.net_input(net, images) if net == "stage" else reach_input).flatten(1)
                for net in self.nets}
        stages = range(self.num_stages)
        raw = torch.stack([self.heads[reach_net(j)](features[reach_net(j)]) for j in stages], 1)
        reached = None
        if self.reach_head.reached_nets:
            reached = torch.cat([self.heads[reached_net(j)](features[reached_net(j)])
                                 for j in stages], 1)
        return {"stage_logits": self.stage_logits(features, len(images)),
                **self.reach_head.outputs(raw, reached)}

    def _run(self, batch: dict) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """Losses of a mixed-stage batch, and the predictions that validation scores.

        Frames are sorted by stage once, so stage j's DSAEs run on stage j's frames only; the
        per-frame reach and reached terms are then means over the whole batch, each frame
        scored by its own stage's heads. A stage with no frames in the batch adds no term.
        """
        rendered = self.images_to_input(batch["image"])
        images = self.net_input(self.nets[-1], rendered)
        stage, head = batch["stage"], self.reach_head
        recon_target = self.encoder(self.nets[0]).recon_target(images)
        recon_losses = []

        def encode(net: str, x: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
            keypoints, reconstruction = self.encoders[net](x)
            recon_losses.append(F.mse_loss(reconstruction, target))
            return keypoints.flatten(1)

        features = {}
        if self.shared_encoder:
            shared_features = encode(SHARED, images, recon_target)
            features["stage"] = shared_features
        elif self.has_stage_net:
            # The stage network sees the frame un-augmented: which other objects are where
            # (cube A on the pad or not) is what distinguishes stages.
            stage_images = rendered
            if "stage_image" in batch:
                stage_images = self.images_to_input(batch["stage_image"])
            stage_images = self.net_input("stage", stage_images)
            features["stage"] = encode("stage", stage_images,
                                       self.encoder("stage").recon_target(stage_images))
        stage_logits = self.stage_logits(features, len(stage))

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
                if head.reached_nets:
                    reached_features = encode(reached_net(j), x, target)
            raw = self.heads[reach_net(j)](reach_features)
            actions.append(head.fitted(raw))
            if head.reached_nets:
                reached_logits.append(self.heads[reached_net(j)](reached_features).squeeze(1))
            else:
                reached_logits.append(head.outputs(raw, None)["reached_logits"])
        action, reached = torch.cat(actions), torch.cat(reached_logits)
        reached_target = batch["reached"][order]
        action_target = head.target(batch["action"][order], batch["relative_pose"][order])
        if head.reached_nets:
            reached_loss = F.binary_cross_entropy_with_logits(
                reached, reached_target, pos_weight=self.reached_pos_weight)
        else:
            reached_loss = torch.zeros((), device=action.device)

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
        ((S,) or (B, S), m) put in place of the networks' view of it (the head's
        ``with_height``)."""
        return self.reach_head.with_height(out, dz.expand(out["action"].shape[:2]))

    def with_yaw_prior(self, out: dict[str, torch.Tensor], centre: torch.Tensor,
                       trusted: torch.Tensor, half_turn: bool) -> dict[str, torch.Tensor]:
        """``out`` with the yaw prior put in (the head's ``with_yaw_prior``); ``centre`` (rad)
        and ``trusted`` (bool) are (S,) or (B, S)."""
        s = out["action"].shape[:2]
        return self.reach_head.with_yaw_prior(out, centre.expand(s), trusted.expand(s), half_turn)

    def implied_pose(self, output: torch.Tensor) -> torch.Tensor:
        """(..., 4) the bottleneck pose (m, rad, gripper frame) a reach output (as fitted)
        stands for: the pose head's estimate, or what the velocity head's command implies
        through the proportional law (exact where the command is not clipped)."""
        return self.reach_head.implied_pose(output)

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``loss`` (the total to minimise), ``stage_loss``, ``reach_loss``, ``reached_loss``,
        ``recon_loss``: scalar tensors for one batch (the dict described on the class)."""
        return self._run(batch)[0]

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        losses = self.losses(batch)
        batch_size = batch["stage"].shape[0]
        for name, value in losses.items():  # (sync_dist: on several devices, the whole batch's)
            self.log(f"train/{name}", value, on_step=True, on_epoch=True,
                     prog_bar=name == "loss", batch_size=batch_size, sync_dist=True)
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
        # ...and how the estimate follows the truth right at it: see on_validation_epoch_end.
        close = target[:, :3].norm(dim=1) < NEAR_SLOPE_M
        if close.any() and self._slope_sums is not None:
            t = target[close][:, [0, 1, 3]]
            p = predictions["relative_pose"][close][:, [0, 1, 3]]
            self._slope_sums += torch.stack([(p * t).sum(0), (t * t).sum(0)]).detach().cpu()
        positives = int(reached_true.sum())
        if positives:
            # Weighting each batch by its positives makes the epoch mean the pooled recall.
            self.log("val/reached_recall", reached_pred[reached_true].float().mean(),
                     on_epoch=True, batch_size=positives)

    def on_validation_epoch_start(self) -> None:
        self._slope_sums = torch.zeros(2, 3, dtype=torch.float64)  # sum(p t), sum(t t): x, y, yaw

    def on_validation_epoch_end(self) -> None:
        """``val/near_slope_xy`` and ``val/near_slope_yaw``: on validation frames within
        ``NEAR_SLOPE_M`` of the bottleneck, the least-squares slope (through 0) of the estimated
        offset against the true one (x and y averaged). 1: the estimate follows; well under 1:
        it is flat there, and r_j fires anywhere in that zone."""
        sums, self._slope_sums = self._slope_sums, None
        if sums is None or not (sums[1] > 0).all():
            return
        slope = (sums[0] / sums[1]).float()
        self.log("val/near_slope_xy", slope[:2].mean())
        self.log("val/near_slope_yaw", slope[2])

    def optimizer(self) -> torch.optim.Optimizer:
        return adam(self)

    def configure_optimizers(self):
        return adam_with_schedule(self)

    @torch.no_grad()
    def predict(self, images: np.ndarray | torch.Tensor, dz: np.ndarray | None = None,
                yaw_prior: tuple | None = None) -> dict[str, np.ndarray]:
        """What the controller needs at one control step, for every stage at once.

        images: uint8 (B, H, W, 3), or one (H, W, 3) frame, taken as a batch of one ->
        ``stage_probs`` (B, S), ``action`` (B, S, 4) in [-1, 1] (gripper-frame normalised
        velocity per stage's reach policy), ``reached_prob`` (B, S). Runs in eval mode and
        restores the previous mode.

        ``dz`` (S,) or (B, S), m: each stage's bottleneck height above the gripper, known
        without the image (see :meth:`with_height`), taken in place of the nets' estimate of
        it. ``yaw_prior``: (centre, trusted, half_turn) for :meth:`with_yaw_prior`."""
        was_training = self.training
        if was_training:  # (a switch visits every submodule: a millisecond a control step)
            self.eval()
        try:
            out = self(self.images_to_input(images))
            if dz is not None:
                out = self.with_height(out, torch.as_tensor(dz, dtype=torch.float32,
                                                             device=self.device))
            if yaw_prior is not None:
                centre, trusted, half_turn = yaw_prior
                out = self.with_yaw_prior(out, torch.as_tensor(centre, device=self.device).float(),
                                          torch.as_tensor(trusted, device=self.device), half_turn)
        finally:
            if was_training:
                self.train()
        return {
            "stage_probs": torch.softmax(out["stage_logits"], 1).cpu().numpy(),
            "action": out["action"].cpu().numpy(),
            "reached_prob": torch.sigmoid(out["reached_logits"]).cpu().numpy(),
        }
