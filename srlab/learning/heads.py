"""What the reaching networks output, and how that becomes the action, the reached test and the
pose estimate. The ``head`` config group names the class (``_target_``); the training module
builds it with the scalings it is trained under (action limits, the labels' gains, the task's
tolerance), which its checkpoint keeps.

- :class:`VelocityHead` (the paper): pi_j outputs the gripper-frame velocity in [-1, 1]
  (tanh), and a separate classifier r_j per stage says "bottleneck reached".
- :class:`PoseHead`: pi_j regresses the bottleneck's pose relative to the gripper (dx, dy, dz,
  dyaw) through a transform; the action (the same proportional law that labels the velocity
  head) and the reached test (inside the tolerance) are derived from it; no r_j nets.

A head holds no weights (its buffers are not saved), so swapping the class changes no
checkpoint key.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import torch
from torch import nn

POSE_TRANSFORMS = ("linear", "log")
HEAD_CLASSES = {"velocity": f"{__name__}.VelocityHead",
                "pose": f"{__name__}.PoseHead"}


def head_node(head: str | dict, pose_scale, pose_transform: str, reached_sharpness: float) -> dict:
    """The head's config node; ``head`` a kind ("velocity", "pose") as checkpoints from before
    heads were classes recorded it, with its settings from the arguments beside it."""
    if isinstance(head, dict):
        return head
    if head not in HEAD_CLASSES:
        raise ValueError(f"head must be 'velocity', 'pose' or a config node, got {head!r}")
    if head == "velocity":
        return {"_target_": HEAD_CLASSES[head]}
    return {"_target_": HEAD_CLASSES[head], "pose_scale": list(pose_scale),
            "pose_transform": pose_transform, "reached_sharpness": reached_sharpness}


class ReachHead(nn.Module, ABC):
    """The common part: the scalings, and the norm clip of the proportional law; a head gives
    the five abstract methods below.

    ``limits`` (m/s x3, rad/s) scale the [-1, 1] action; ``gains`` (linear, yaw) are the
    labels' proportional gains; ``tolerance`` (m, deg) is the task's reached tolerance."""

    kind = ""
    reached_nets = False  # whether every stage has a reached classifier r_j

    def __init__(self, limits, gains, tolerance):
        super().__init__()
        self.register_buffer("limits", torch.tensor(limits, dtype=torch.float32), persistent=False)
        self.gains = tuple(float(g) for g in gains)
        self.tolerance = tuple(float(t) for t in tolerance)

    def yaw_command(self, yaw: torch.Tensor) -> torch.Tensor:
        """(...) yaw offset (rad) -> the labels' proportional yaw rate, clipped, in [-1, 1]."""
        return (self.gains[1] * yaw).clamp(-self.limits[3], self.limits[3]) / self.limits[3]

    def clip_speed(self, linear: torch.Tensor) -> torch.Tensor:
        """(..., 3) m/s, shortened by its norm to the speed limit (its direction kept)."""
        speed = linear.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        return linear * (self.limits[0] / speed).clamp(max=1.0)

    @abstractmethod
    def fitted(self, raw: torch.Tensor) -> torch.Tensor:
        """pi_j's raw output -> what its loss compares with :meth:`target`."""

    @abstractmethod
    def target(self, action: torch.Tensor, relative_pose: torch.Tensor) -> torch.Tensor:
        """The regression target from a batch's ``action`` and ``relative_pose`` labels."""

    @abstractmethod
    def implied_pose(self, fitted: torch.Tensor) -> torch.Tensor:
        """(..., 4) the bottleneck pose (m, rad, gripper frame) that ``fitted`` stands for."""

    @abstractmethod
    def outputs(self, raw: torch.Tensor, reached: torch.Tensor | None) -> dict[str, torch.Tensor]:
        """(B, S, 4) pi_j outputs and (B, S) r_j logits (None without r_j nets) ->
        ``action`` (B, S, 4) in [-1, 1] and ``reached_logits`` (B, S), and any more."""

    @abstractmethod
    def with_height(self, out: dict, dz: torch.Tensor) -> dict:
        """``out`` (of :meth:`outputs`) with the bottleneck's height above the gripper ``dz``
        ((B, S), m) put in place of the networks' view of it."""

    @abstractmethod
    def with_yaw_prior(self, out: dict, centre: torch.Tensor, trusted: torch.Tensor,
                       half_turn: bool) -> dict:
        """``out`` with the yaw prior put in: where not ``trusted`` ((B, S) bool) the yaw
        estimate replaced by ``centre`` ((B, S), rad, gripper frame: where the bottleneck's
        yaw is expected); where trusted, with ``half_turn``, the estimate or its half turn,
        whichever is nearer ``centre``."""


class VelocityHead(ReachHead):
    """The paper's heads: pi_j -> tanh velocity, r_j -> reached logit."""

    kind = "velocity"
    reached_nets = True

    def fitted(self, raw):
        return torch.tanh(raw)

    def target(self, action, relative_pose):
        return action

    def implied_pose(self, fitted):
        """What the command implies through the proportional law (exact where it is not
        clipped: within limit / gain)."""
        gain_linear, gain_yaw = self.gains
        gains = torch.tensor([gain_linear] * 3 + [gain_yaw], device=fitted.device)
        return fitted * self.limits / gains

    def outputs(self, raw, reached):
        return {"action": torch.tanh(raw), "reached_logits": reached}

    def with_height(self, out, dz):
        """The command's vertical part is the proportional law on ``dz`` (the linear part
        clipped by its norm again), and r_j may fire only within the tolerance of that height."""
        velocity = out["action"] * self.limits
        velocity[..., 2] = self.gains[0] * dz
        velocity[..., :3] = self.clip_speed(velocity[..., :3])
        outside = dz.abs() >= self.tolerance[0]
        reached = out["reached_logits"].masked_fill(outside, -torch.inf)
        return {**out, "action": velocity / self.limits, "reached_logits": reached}

    def with_yaw_prior(self, out, centre, trusted, half_turn):
        """Where not ``trusted``, the yaw command is the proportional law on ``centre`` and
        r_j may not fire; a velocity says no yaw to turn round (``half_turn`` is refused)."""
        if half_turn:
            raise ValueError("network.yaw_prior=half_turn needs a pose head (head=pose_log or "
                             "head=pose): a velocity head estimates no yaw")
        action = out["action"].clone()
        action[..., 3] = torch.where(trusted, action[..., 3], self.yaw_command(centre))
        reached = out["reached_logits"].masked_fill(~trusted, -torch.inf)
        return {**out, "action": action, "reached_logits": reached}


class PoseHead(ReachHead):
    """pi_j regresses the relative pose divided by ``pose_scale`` (m, m, m, rad), or with
    ``pose_transform="log"`` sign(x) log(1 + |x| / pose_scale); the reached logit is
    ``reached_sharpness`` * (1 - the larger of the two tolerance ratios)."""

    kind = "pose"

    def __init__(self, limits, gains, tolerance, pose_scale=(0.1, 0.1, 0.1, 1.0),
                 pose_transform: str = "linear", reached_sharpness: float = 8.0):
        super().__init__(limits, gains, tolerance)
        if pose_transform not in POSE_TRANSFORMS:
            raise ValueError(f"pose_transform must be one of {POSE_TRANSFORMS}, "
                             f"got {pose_transform!r}")
        self.register_buffer("pose_scale", torch.tensor(pose_scale, dtype=torch.float32),
                             persistent=False)
        self.pose_transform = pose_transform
        self.reached_sharpness = float(reached_sharpness)

    def encode(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose (m, rad) -> the regression target."""
        scaled = pose / self.pose_scale
        if self.pose_transform == "log":
            return torch.sign(scaled) * torch.log1p(scaled.abs())
        return scaled

    def decode(self, output: torch.Tensor) -> torch.Tensor:
        """The inverse of :meth:`encode`: the head's output -> (..., 4) m, rad."""
        if self.pose_transform == "log":
            # (clamped so that an untrained net cannot overflow: e^12 scales is tens of metres)
            output = torch.sign(output) * torch.expm1(output.abs().clamp(max=12.0))
        return output * self.pose_scale

    def action(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose -> the reaching action in [-1, 1]: the same proportional,
        norm-clipped law as the velocity head's labels (srlab.learning.labels.reach_velocity)."""
        linear = self.clip_speed(self.gains[0] * pose[..., :3]) / self.limits[:3]
        return torch.cat([linear, self.yaw_command(pose[..., 3:])], -1)

    def reached_logit(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., 4) relative pose -> (...) logit, positive inside the task's tolerance."""
        position, yaw_deg = self.tolerance
        ratio = torch.maximum(pose[..., :3].norm(dim=-1) / position,
                              pose[..., 3].abs() / np.radians(yaw_deg))
        return self.reached_sharpness * (1.0 - ratio)

    def fitted(self, raw):
        return raw

    def target(self, action, relative_pose):
        return self.encode(relative_pose)

    def implied_pose(self, fitted):
        return self.decode(fitted)

    def outputs(self, raw, reached):
        pose = self.decode(raw)
        return {"action": self.action(pose), "reached_logits": self.reached_logit(pose),
                "relative_pose": pose}

    def with_height(self, out, dz):
        """The estimate's dz replaced, its action and reached test derived again."""
        pose = out["relative_pose"].clone()
        pose[..., 2] = dz
        return self._with_pose(out, pose)

    def with_yaw_prior(self, out, centre, trusted, half_turn):
        """The yaw estimate (or, with ``half_turn``, of it and its half turn the one nearer
        ``centre``) where ``trusted``, ``centre`` elsewhere; the action and reached test
        derived again."""
        pose = out["relative_pose"].clone()
        yaw = pose[..., 3]
        if half_turn:
            yaw = torch.where(_wrap(yaw - centre).abs() > np.pi / 2, _wrap(yaw + np.pi), yaw)
        pose[..., 3] = torch.where(trusted, yaw, centre)
        return self._with_pose(out, pose)

    def _with_pose(self, out, pose):
        return {**out, "relative_pose": pose, "action": self.action(pose),
                "reached_logits": self.reached_logit(pose)}


def _wrap(angle: torch.Tensor) -> torch.Tensor:
    """Angles (rad) to [-pi, pi)."""
    return torch.remainder(angle + np.pi, 2 * np.pi) - np.pi
