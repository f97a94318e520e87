"""DDPGfD's replay, losses and networks (:mod:`srlab.methods.ddpgfd`): an actor and a critic,
each a DSAE on the wrist image with an MLP head (:class:`srlab.learning.networks.DSAE`,
:class:`srlab.learning.networks.MLPHead`), their target copies, and a LightningModule with
manual optimisation whose every training step is one control step of exploration
(``explorer.step``) and, every ``update_every`` of them, one gradient update of both.

Transitions (N steps, stored episode by episode, each episode's steps consecutive):
    frames    (F, H, W, 3) uint8, every wrist image seen: an episode of T steps keeps T + 1
    frame     (N,) int64, the frame each step acted on; the frame after it is ``frame + 1``
    action    (N, 5) float32 in [-1, 1]: gripper-frame (vx, vy, vz, vyaw) as fractions of the
              robot's limits, and the grip (> 0 closes)
    reward    (N,) float32, the sparse reward: 1 on the step that completes the task, else 0
    terminal  (N,) bool, the task is complete after this step (its episode ends, nothing to
              bootstrap from); a step limit or the end of what is stored is not terminal
    episode   (N,) int64, each step's episode
A batch (B transitions): ``image`` (B, H, W, 3) uint8 and ``action`` (B, 5), the 1-step and
n-step target parts (``return_1``, ``discount_1``, ``next_1``; ``return_n``, ``discount_n``,
``next_n``: (B,) float32 and (B, H, W, 3) uint8), and ``is_demo`` (B,) bool.
"""

from __future__ import annotations

import copy
from pathlib import Path

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from srlab.data.npzio import read_npz, write_npz
from srlab.learning.networks import MLPHead, build_encoder, frames_to_input
from srlab.learning.train import load_checkpoint
from srlab.seeding import ddpgfd_rng

# The draws of (seed, DDPGFD) (srlab.seeding.ddpgfd_rng): an episode's scene, an epoch's
# minibatches, an epoch's exploration noise.
PLACEMENT, MINIBATCH, NOISE = 0, 1, 2
ACTION_DIM = 5
STEP_FIELDS = {"frame": ((), np.int64), "action": ((ACTION_DIM,), np.float32),
               "reward": ((), np.float32), "terminal": ((), bool), "episode": ((), np.int64)}


def n_step_returns(reward: np.ndarray, terminal: np.ndarray, episode: np.ndarray,
                   index: np.ndarray, n: int, gamma: float):
    """For the steps ``index`` (B,) of transitions stored episode by episode (``reward``,
    ``terminal``, ``episode``: (N,), see the module), the discounted sum of the rewards of up to
    ``n`` steps from each, never past its episode's last stored step. Returns ``returns`` (B,)
    sum_{i<k} gamma^i r_{t+i}, ``steps`` (B,) int the k summed (the state bootstrapped from is
    the one after step t + k - 1), and ``discount`` (B,) gamma^k, or 0 where step t + k - 1
    completed the task (no value after it)."""
    index = np.asarray(index, np.int64)
    ends = np.flatnonzero(np.append(episode[1:] != episode[:-1], True))
    last = ends[np.searchsorted(ends, index)]
    steps = np.minimum(n, last - index + 1)
    offsets = np.arange(n)
    inside = offsets[None, :] < steps[:, None]
    rewards = reward[np.minimum(index[:, None] + offsets, len(reward) - 1)] * inside
    returns = (rewards * gamma ** offsets).sum(1)
    discount = np.where(terminal[index + steps - 1], 0.0, gamma ** steps)
    return returns.astype(np.float32), steps, discount.astype(np.float32)


def q_filtered_bc_loss(policy_action: torch.Tensor, demo_action: torch.Tensor,
                       q_demo: torch.Tensor, q_policy: torch.Tensor, is_demo: torch.Tensor,
                       q_filter: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """Nair et al.'s behaviour-cloning loss with the Q filter: the squared error of the
    policy's action against the demo's, summed over the action's dimensions, on demo
    transitions only and, with ``q_filter``, only where the critic values the demo's action
    above the policy's (Q(s, a_demo) > Q(s, pi(s))); summed and divided by the number of demo
    transitions in the batch (their 1 / N_D). ``policy_action``, ``demo_action`` (B, 5);
    ``q_demo``, ``q_policy`` (B,); ``is_demo`` (B,) bool. Returns the loss and the share of
    the demo transitions it kept."""
    keep = is_demo & (q_demo > q_policy) if q_filter else is_demo
    demos = is_demo.sum().clamp(min=1)
    error = (policy_action - demo_action).pow(2).sum(1)
    return (error * keep).sum() / demos, keep.sum() / demos


class _Column:
    """An array that grows along its first axis (its room doubling as it fills)."""

    def __init__(self, shape: tuple, dtype, capacity: int = 16):
        self.data, self.n = np.empty((max(1, capacity), *shape), dtype), 0

    def extend(self, values: np.ndarray) -> None:
        values = np.asarray(values, self.data.dtype)
        need = self.n + len(values)
        if need > len(self.data):
            grown = np.empty((max(need, 2 * len(self.data)), *self.data.shape[1:]), self.data.dtype)
            grown[:self.n] = self.data[:self.n]
            self.data = grown
        self.data[self.n:need] = values
        self.n = need

    def view(self) -> np.ndarray:
        return self.data[:self.n]


class Transitions:
    """Transitions stored episode by episode (arrays: the module's docstring); an episode is
    begun by :meth:`start_episode` with its first frame, each step then :meth:`add`-ed with
    the frame after it, so every stored transition is complete. ``capacity``: the frames
    (and steps) room is made for at once (more doubles it)."""

    def __init__(self, image_shape: tuple = (64, 64, 3), capacity: int = 16):
        self.frames = _Column(tuple(image_shape), np.uint8, capacity)
        self.steps = {k: _Column(*spec, capacity) for k, spec in STEP_FIELDS.items()}
        self._episode = -1

    def __len__(self) -> int:
        return self.steps["frame"].n

    @property
    def num_frames(self) -> int:
        return self.frames.n

    def view(self, name: str) -> np.ndarray:
        return self.frames.view() if name == "frames" else self.steps[name].view()

    def last_frame(self) -> np.ndarray:
        """(H, W, 3) the newest frame: what the robot sees now during an episode."""
        return self.frames.view()[-1]

    def start_episode(self, frame: np.ndarray, episode: int) -> None:
        self.frames.extend(frame[None])
        self._episode = episode

    def add(self, action: np.ndarray, reward: float, terminal: bool, next_frame: np.ndarray):
        """One step of the current episode: from the newest frame, ``action`` (5,), then
        ``next_frame``."""
        row = {"frame": self.num_frames - 1, "action": action, "reward": reward,
               "terminal": terminal, "episode": self._episode}
        for name, value in row.items():
            self.steps[name].extend(np.asarray(value)[None])
        self.frames.extend(next_frame[None])

    def arrays(self, steps_from: int = 0, frames_from: int = 0) -> dict[str, np.ndarray]:
        """The steps and frames stored since those counts (frame indices stay global)."""
        return {"frames": self.frames.view()[frames_from:],
                **{k: c.view()[steps_from:] for k, c in self.steps.items()}}

    def extend(self, arrays: dict[str, np.ndarray]) -> None:
        """Append what :meth:`arrays` gave (of the transitions that followed these)."""
        self.frames.extend(arrays["frames"])
        for name, column in self.steps.items():
            column.extend(arrays[name])
        if len(arrays["episode"]):
            self._episode = int(arrays["episode"][-1])

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "Transitions":
        out = cls(arrays["frames"].shape[1:])
        out.extend(arrays)
        return out

    def save(self, path: Path, meta: dict | None = None, **since) -> None:
        write_npz(path, self.arrays(**since), meta)

    @classmethod
    def load(cls, path: Path) -> "Transitions":
        return cls.from_arrays(read_npz(path)[0])

    def sample(self, index: np.ndarray, n: int, gamma: float) -> dict[str, np.ndarray]:
        """Steps ``index`` (B,) with their 1-step and ``n``-step targets' parts (a batch as
        the module's docstring says, without ``is_demo``)."""
        frames, frame = self.frames.view(), self.steps["frame"].view()
        reward, terminal, episode = (self.steps[k].view()
                                     for k in ("reward", "terminal", "episode"))
        return_1, _, discount_1 = n_step_returns(reward, terminal, episode, index, 1, gamma)
        return_n, steps, discount_n = n_step_returns(reward, terminal, episode, index, n, gamma)
        return {"image": frames[frame[index]], "action": self.steps["action"].view()[index],
                "return_1": return_1, "discount_1": discount_1, "next_1": frames[frame[index] + 1],
                "return_n": return_n, "discount_n": discount_n,
                "next_n": frames[frame[index + steps - 1] + 1]}


class Replay:
    """The demo buffer, kept whole for the whole fit, and the exploration's transitions; each
    batch takes ``round(demo_fraction * B)`` (at least one) from the demo, the rest from the
    exploration, each uniformly with replacement (all from the demo while nothing is
    explored yet). ``capacity``: the exploration's frames, to make room for at once."""

    def __init__(self, demo: Transitions, capacity: int = 16):
        self.demo, self.capacity = demo, capacity
        self.exploration = self.empty()

    def empty(self) -> Transitions:
        """An exploration with nothing in it yet."""
        return Transitions(self.demo.frames.data.shape[1:], self.capacity)

    def __len__(self) -> int:
        return len(self.demo) + len(self.exploration)

    def batch(self, rng: np.random.Generator, size: int, demo_fraction: float, n: int,
              gamma: float) -> dict[str, np.ndarray]:
        from_demo = size if not len(self.exploration) else max(1, round(demo_fraction * size))
        parts = [(self.demo, from_demo), (self.exploration, size - from_demo)]
        samples = [store.sample(rng.integers(len(store), size=k), n, gamma)
                   for store, k in parts if k]
        out = {key: np.concatenate([s[key] for s in samples]) for key in samples[0]}
        out["is_demo"] = np.arange(size) < from_demo
        return out


class Actor(nn.Module):
    """pi(o) -> a: a DSAE's keypoints of the wrist image through an MLP, tanh: (B, 5) in
    [-1, 1] (the module's actions)."""

    def __init__(self, encoder: dict, keypoints: int, image_size: int, hidden: tuple):
        super().__init__()
        self.encoder = build_encoder(encoder, keypoints, image_size)
        self.head = MLPHead(2 * keypoints, ACTION_DIM, hidden)

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """images float (B, 3, H, W) in [0, 1] -> action (B, 5), reconstruction (B, 1, r, r)."""
        keypoints, reconstruction = self.encoder(images)
        return torch.tanh(self.head(keypoints.flatten(1))), reconstruction


class Critic(nn.Module):
    """Q(o, a): a DSAE's keypoints of the wrist image and the action (5,) through an MLP."""

    def __init__(self, encoder: dict, keypoints: int, image_size: int, hidden: tuple):
        super().__init__()
        self.encoder = build_encoder(encoder, keypoints, image_size)
        self.head = MLPHead(2 * keypoints + ACTION_DIM, 1, hidden)

    def features(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """images float (B, 3, H, W) -> keypoints (B, 2K), reconstruction (B, 1, r, r)."""
        keypoints, reconstruction = self.encoder(images)
        return keypoints.flatten(1), reconstruction

    def value(self, keypoints: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(B, 2K) keypoints and (B, 5) actions -> (B,) Q."""
        return self.head(torch.cat([keypoints, action], 1)).squeeze(1)

    def forward(self, images: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.value(self.features(images)[0], action)


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) target + tau source, parameter by parameter."""
    with torch.no_grad():
        for mine, theirs in zip(target.parameters(), source.parameters()):
            mine.lerp_(theirs, tau)


class DDPGfDModule(L.LightningModule):
    """Actor, critic and their targets, updated by DDPGfD (see :mod:`srlab.methods.ddpgfd`).

    Each training step is one control step of ``self.explorer`` (attached by the fit, with
    ``step(act)``, ``steps``, ``replay``, ``save_epoch(epoch)``, ``state_dict()`` and
    ``load_state_dict(state)``); every ``update_every`` steps a batch of ``batch_size`` from
    its replay updates actor and critic once (:meth:`update`). ``limits`` (m/s x3, rad/s)
    travel with the checkpoint, so a policy scales the actions as they were learnt."""

    def __init__(self, keypoints: int = 8, hidden: tuple = (256, 256), image_size: int = 64,
                 encoder: dict | None = None, recon_weight: float = 1.0,
                 weight_decay: float = 0.0, limits: tuple = (0.1, 0.1, 0.1, 0.8),
                 actor_lr: float = 1e-4, critic_lr: float = 1e-3, gamma: float = 0.99,
                 n_step: int = 10, n_step_weight: float = 1.0, tau: float = 0.005,
                 q_weight: float = 1e-3, bc_weight: float = 1.0, q_filter: bool = True,
                 batch_size: int = 32, demo_fraction: float = 0.25, update_every: int = 5,
                 noise_std: float = 0.2, seed: int = 0):
        super().__init__()
        self.save_hyperparameters()
        self.automatic_optimization = False
        nets = (encoder, keypoints, image_size, tuple(hidden))
        self.actor, self.critic = Actor(*nets), Critic(*nets)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.explorer = None
        self.batch_rng = self.noise_rng = None

    def images_to_input(self, images: np.ndarray | torch.Tensor) -> torch.Tensor:
        return frames_to_input(images, self.device)

    @torch.no_grad()
    def act(self, images: np.ndarray | torch.Tensor) -> np.ndarray:
        """uint8 (B, H, W, 3) or one (H, W, 3) frame -> the actor's actions (B, 5) in [-1, 1]."""
        return self.actor(self.images_to_input(images))[0].cpu().numpy()

    def exploring(self, image: np.ndarray) -> np.ndarray:
        """The actor's action (5,) on one frame with Gaussian noise (``noise_std``), clipped."""
        noise = self.noise_rng.normal(0.0, self.hparams.noise_std, ACTION_DIM)
        return np.clip(self.act(image)[0] + noise, -1.0, 1.0)

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        """``actor`` and ``critic`` (the two totals, each minimised by its own optimiser) and
        what is logged, for one batch (the module's docstring), all from the networks as they
        are before the update. The critic: MSE to the 1-step target plus ``n_step_weight``
        times MSE to the n-step one, targets from the target networks; the actor:
        ``q_weight`` * -Q(s, pi(s)) + ``bc_weight`` * the Q-filtered BC loss on the demo's
        transitions; each plus its DSAE's reconstruction (``recon_weight``)."""
        h = self.hparams

        def tensor(key: str) -> torch.Tensor:
            return torch.as_tensor(batch[key], device=self.device)

        images = self.images_to_input(batch["image"])
        action, is_demo = tensor("action"), tensor("is_demo")
        with torch.no_grad():
            following = self.images_to_input(np.concatenate([batch["next_1"], batch["next_n"]]))
            later = self.critic_target(following, self.actor_target(following)[0])
            next_1, next_n = later.split(len(images))
            target_1 = tensor("return_1") + tensor("discount_1") * next_1
            target_n = tensor("return_n") + tensor("discount_n") * next_n
        keypoints, critic_recon = self.critic.features(images)
        q = self.critic.value(keypoints, action)
        policy_action, actor_recon = self.actor(images)
        q_policy = self.critic.value(keypoints.detach(), policy_action)
        bc_loss, kept = q_filtered_bc_loss(policy_action, action, q.detach(), q_policy.detach(),
                                           is_demo, h.q_filter)
        out = {"td_loss": F.mse_loss(q, target_1), "n_step_loss": F.mse_loss(q, target_n),
               "critic_recon_loss": F.mse_loss(critic_recon,
                                               self.critic.encoder.recon_target(images)),
               "policy_loss": -q_policy.mean(), "bc_loss": bc_loss, "q_filter_kept": kept,
               "actor_recon_loss": F.mse_loss(actor_recon, self.actor.encoder.recon_target(images)),
               "q": q.detach().mean(), "q_demo": q.detach()[is_demo].mean()}
        out["critic_loss"] = out["td_loss"] + h.n_step_weight * out["n_step_loss"]
        out["actor_loss"] = h.q_weight * out["policy_loss"] + h.bc_weight * bc_loss
        out["critic"] = out["critic_loss"] + h.recon_weight * out["critic_recon_loss"]
        out["actor"] = out["actor_loss"] + h.recon_weight * out["actor_recon_loss"]
        return out

    def update(self, batch: dict) -> dict[str, torch.Tensor]:
        """One step of each optimiser on ``batch``, then the targets' soft update."""
        actor_opt, critic_opt = self.optimizers()
        out = self.losses(batch)
        actor_opt.zero_grad()
        self.manual_backward(out["actor"])
        actor_opt.step()
        # (the actor's loss reached the critic's head through Q(s, pi(s)): cleared here)
        critic_opt.zero_grad()
        self.manual_backward(out["critic"])
        critic_opt.step()
        soft_update(self.actor_target, self.actor, self.hparams.tau)
        soft_update(self.critic_target, self.critic, self.hparams.tau)
        return out

    def on_train_epoch_start(self) -> None:
        # Keyed by the epoch, so a fit resumed at an epoch's end draws as an uninterrupted one.
        seed, epoch = self.hparams.seed, self.current_epoch
        self.batch_rng = ddpgfd_rng(seed, MINIBATCH, epoch)
        self.noise_rng = ddpgfd_rng(seed, NOISE, epoch)

    def training_step(self, batch, batch_idx: int) -> None:
        ended = self.explorer.step(self.exploring)
        if ended is not None:
            for name in ("success", "stages_completed"):
                self.log(f"explore/episode_{name}", float(ended[name]), on_step=False,
                         on_epoch=True, batch_size=1)
        h = self.hparams
        if self.explorer.steps % h.update_every:
            return
        replay = self.explorer.replay.batch(self.batch_rng, h.batch_size, h.demo_fraction,
                                            h.n_step, h.gamma)
        out = self.update(replay)
        for name in ("critic_loss", "actor_loss", "bc_loss", "td_loss", "n_step_loss",
                     "policy_loss", "q_filter_kept", "q", "q_demo", "critic_recon_loss",
                     "actor_recon_loss"):
            self.log(f"train/{name}", out[name].detach(), on_step=True, on_epoch=True,
                     prog_bar=name == "critic_loss", batch_size=h.batch_size)

    def on_train_epoch_end(self) -> None:
        # Before the epoch's checkpoint (Lightning saves it after the module's hook).
        self.explorer.save_epoch(self.current_epoch)

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        if self.explorer is not None:
            checkpoint["exploration"] = self.explorer.state_dict()

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        if self.explorer is not None and "exploration" in checkpoint:
            self.explorer.load_state_dict(checkpoint["exploration"])

    def configure_optimizers(self):
        h = self.hparams
        return [torch.optim.Adam(self.actor.parameters(), lr=h.actor_lr,
                                 weight_decay=h.weight_decay),
                torch.optim.Adam(self.critic.parameters(), lr=h.critic_lr,
                                 weight_decay=h.weight_decay)]


def load_module(run_dir: Path) -> DDPGfDModule:
    """The trained networks of ``run_dir`` (its ``policy.ckpt``), in eval mode on the CPU."""
    return load_checkpoint(DDPGfDModule, Path(run_dir))
