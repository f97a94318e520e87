"""DDPG from demonstrations (Vecerik et al. 2017, "Leveraging demonstrations for deep RL on
robotics problems with sparse rewards"; Nair et al. 2018, "Overcoming exploration in RL with
demonstrations"), the Self-Replay paper's DDPGfD baseline, as a method (``method=ddpgfd``).

demo     the operator's one demonstration, the run's own (demo.npz), as every one-demo method's
collect  its transitions as the demo buffer: each control step's wrist image and action (BC's
         units), the sparse reward                                      -> replay/demo.npz
train    ``method.exploration_s`` robot seconds of RL in simulation, each episode from an
         automatic reset; actor and critic learn from the demo buffer and the exploration
         (:mod:`srlab.methods.ddpgfd_module`)         -> policy.ckpt, replay/explore_<e>.npz
eval     every control step the actor's output (no noise) is executed, for the task's step limit

What the paper specifies: DDPGfD "takes human demonstrations to train a policy, and then uses
autonomous Reinforcement Learning to increase its performance"; one demonstration; "around 30
minutes of exploration, the same time we spend providing demonstrations to BC methods"; "a
sparse reward as in [Nair et al.] ... rewarding the robot if the task is successfully
completed", given by a person, who also resets the scene after every episode; Table 1's row
(cup 3, fork 0, stack 0, cut 0, insert 0, push 0, pan 0, hammer 7 %). It says nothing of the
networks, the buffer or the hyperparameters.

Where it leaves choices open, what is done here, following Vecerik et al. and Nair et al.:

- Networks. Actor and critic each on a DSAE of its own (the ``network`` group's encoder,
  K = ``task.keypoints``, its hidden layers), the paper's one architecture for its learnt
  baselines: the actor keypoints -> MLP -> tanh, 5 numbers in [-1, 1], the gripper-frame
  velocity as fractions of the robot's limits and the grip (> 0 closes, the convention of
  :mod:`srlab.envs`); the critic keypoints and action -> MLP -> Q. Each DSAE is also trained
  on its reconstruction (``network.recon_weight``), as every DSAE here. Target copies of
  both, soft-updated after every update (``method.tau``). Adam, the actor at 1e-4, the critic
  at 1e-3 (DDPG's usual rates, a choice), ``network.weight_decay`` as Vecerik et al.'s L2 term.
- Demo transitions. The run's demo, every control step: its image, its action as BC's label
  (:func:`srlab.methods.bc.labelled_frames`: velocity / limits clipped to [-1, 1]; the grip
  -1 open, +1 closed), reward 1 on its last step (the operator's demo is judged a success
  there) and 0 before, the last step terminal.
- Reward. 1 on the step at which the task's success predicate holds, which ends the episode
  (terminal: nothing is bootstrapped after it); 0 otherwise. No reward per stage: the paper
  rewards completion only (as Nair et al.), and a per-stage reward would be a shaped one the
  paper's operator did not give. An episode's step limit is not terminal (it is bootstrapped).
- Replay. The demo buffer is kept whole for the whole fit and every batch takes a fixed share
  of it, ``method.demo_fraction`` (0.25), uniformly; the rest uniformly from the exploration.
  Vecerik et al. draw from one buffer by prioritised replay with a bonus for demo
  transitions; Nair et al. keep a separate demo buffer and take a fixed share of each batch
  (128 of 1024) from it. Nair's is done here: simpler, and with a demo of a few hundred steps
  beside tens of thousands explored it keeps the demo in every batch.
- Returns. The critic's loss is the MSE to the 1-step target plus ``method.n_step_weight``
  (1) times the MSE to the n-step one (n = 10, Vecerik et al.'s); an n-step sum stops at its
  episode's end (terminal: no bootstrap) or at the newest stored step (bootstrapped there).
- The actor's loss. Nair et al.'s: ``q_weight`` * -Q(s, pi(s)) over the batch plus
  ``bc_weight`` * the behaviour-cloning loss on the batch's demo transitions, each kept only
  where the critic values the demo's action above the actor's (the Q filter), summed and
  divided by the number of demo transitions; their weights, 1e-3 and 1 / N_D, are
  ``method.q_weight`` = 1e-3 and ``method.bc_weight`` = 1 here. Both losses come from the
  networks as they are before the update; then the actor's and the critic's optimisers step
  once each.
- Exploration. Gaussian noise (``method.noise_std`` = 0.2 of the limits) on the actor's
  action, clipped to [-1, 1] (DDPG's Ornstein-Uhlenbeck noise carries a state from step to
  step; Gaussian noise, which Nair et al. use, has none to carry over a resume). Episodes as
  long as a test episode (``task.max_episode_steps``, capped by ``budget.max_episode_steps``;
  ``method.episode_steps`` sets another), each begun by the simulator's ordinary reset to a
  new scene configuration drawn from ``(seed, DDPGFD, 0, episode)``
  (:func:`srlab.seeding.ddpgfd_rng`): apart from the demo's and every test set; nothing is
  moved by hand during an episode. No pre-training on the demo alone (neither paper has one):
  updates begin with the first control steps.
- Budget. ``method.exploration_s`` = 1800 robot seconds, the paper's half hour, at
  ``robot.control_hz`` (36000 control steps at 20 Hz), in epochs of ``method.epoch_steps``
  (1000). One update of actor and critic every ``method.update_every`` = 5 control steps on
  ``method.batch_size`` = 32 transitions: Vecerik et al. update several times per control
  step, which two CPU cores cannot do within an hour. Measured on 2026-12-17 on this 2-core
  machine, one torch thread, while two other trainings ran on it: 800 control steps of cup
  with 160 updates took 65 s, the same 800 steps with one update 13 s, so about 16 ms a
  control step (render, physics, the actor) and 0.32 s an update (both DSAE networks, and
  their targets on the 1-step and n-step next frames); the default's 36000 steps and 7200
  updates then take about 48 minutes. ``budget.exploration_s`` caps the exploration (the
  smoke budget's: 10 robot seconds).
- Effort. One demonstration and its operator seconds; ``resets``: the demo's scene, as every
  one-demo method counts it, and one per exploration episode begun (each a scene a person
  sets up on the real robot); ``supervised_exploration_s`` and ``robot_collection_s``: the
  robot seconds explored (a person watches them and gives the rewards); ``datapoints``: the
  transitions trained on, the demo's and the exploration's.
- Lightning. A LightningModule with manual optimisation; each training step is one control
  step (the data module yields the epoch's step numbers), each epoch ``method.epoch_steps``
  of them, checkpointed by :func:`srlab.learning.train.resumable_fit`. An interrupted fit
  resumes from ``checkpoints/last.ckpt``, which holds the weights, the optimisers, the
  exploration's counters and episode records and, mid-episode, the simulator's state; the
  transitions are on disk, each epoch's in ``replay/explore_<epoch>.npz``, written just before
  its checkpoint (one of an epoch after the checkpoint is removed and that epoch explored
  again); minibatches and noise are drawn per (seed, epoch). So a resumed fit ends with the
  same weights as an uninterrupted one.
- The policy. Every control step the actor's output without noise, the velocity times the
  limits the checkpoint was trained with, the grip closed where its output is > 0. Like BC it
  has no notion of being done: an episode runs to the task's step limit.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset

from srlab.data.dataset import DatasetError
from srlab.data.npzio import read_npz
from srlab.demonstration.demo import file_sha256
from srlab.evaluation.policy import Act, Observation
from srlab.learning.labels import velocity_limits
from srlab.learning.train import RESUME_FILE, eval_device, resumable_fit, save_policy
from srlab.methods.bc import labelled_frames, network_act
from srlab.methods.ddpgfd_module import (
    PLACEMENT, DDPGfDModule, Replay, Transitions, load_module,
)
from srlab.methods.method import Method
from srlab.seeding import ddpgfd_rng
from srlab.sim.build import make_robot
from srlab.sim.robot import PhysicsError

log = logging.getLogger("srlab")
REPLAY_DIR = "replay"
DEMO_BUFFER = Path(REPLAY_DIR) / "demo.npz"


def demo_transitions(images: np.ndarray, actions: np.ndarray, limits: np.ndarray) -> Transitions:
    """The demo buffer from the demo's ``images`` (T, H, W, 3) and ``actions`` (T, 5): each
    action as BC's label, the grip as -1 / +1; reward 1 and terminal on the last step (its
    frame after that is the last frame again: a terminal step bootstraps nothing)."""
    labels = labelled_frames([(images, actions)], limits)
    steps = len(images)
    reward = np.zeros(steps, np.float32)
    reward[-1] = 1.0
    return Transitions.from_arrays({
        "frames": np.concatenate([images, images[-1:]]), "frame": np.arange(steps),
        "action": np.column_stack([labels.velocity, 2 * labels.grip - 1]),
        "reward": reward, "terminal": np.arange(steps) == steps - 1,
        "episode": np.zeros(steps, np.int64)})


def actor_act(action: np.ndarray, limits: np.ndarray) -> Act:
    """The actor's action (5,) in [-1, 1] as one control step: the velocity scaled by
    ``limits``, the grip's [-1, 1] as a [0, 1] number (closed where the actor's is > 0)."""
    return network_act(action[:4], (float(action[4]) + 1) / 2, limits)


class Explorer:
    """The exploration in simulation (see the module): ``total_steps`` control steps in
    episodes of at most ``episode_steps``, each begun by a reset of ``robot`` to a scene
    configuration of its own; every transition into ``replay.exploration``, each epoch's
    written to ``replay_dir`` at its end."""

    def __init__(self, task, robot, replay: Replay, seed: int, episode_steps: int,
                 total_steps: int, replay_dir: Path):
        self.task, self.robot, self.replay, self.seed = task, robot, replay, seed
        self.episode_steps, self.total_steps = episode_steps, total_steps
        self.replay_dir = Path(replay_dir)
        self.limits = velocity_limits(robot.cfg.max_linear_speed, robot.cfg.max_yaw_rate)
        self.steps = 0  # control steps explored
        self.episodes = 0  # episodes begun, each by a reset
        self.active = False
        self.records: list[dict] = []
        self.saved = {"epochs": 0, "steps": 0, "frames": 0}

    def epoch_path(self, epoch: int) -> Path:
        return self.replay_dir / f"explore_{epoch:03d}.npz"

    def clear(self) -> None:
        """Remove the epoch files of a fit that ended before its first checkpoint."""
        for path in self.replay_dir.glob("explore_*.npz"):
            path.unlink()

    def step(self, act) -> dict | None:
        """One control step of ``act`` (a (H, W, 3) frame -> a (5,) action in [-1, 1]);
        the episode's record if it ended with it."""
        if not self.active:
            placement = self.task.sample_placement(ddpgfd_rng(self.seed, PLACEMENT, self.episodes))
            self.robot.reset(placement)
            self.replay.exploration.start_episode(self.robot.observe(), self.episodes)
            self.episodes += 1
            self.active = True
        action = np.asarray(act(self.replay.exploration.last_frame()), np.float32)
        self.steps += 1
        try:
            self.robot.step(actor_act(action, self.limits).actions[0])
        except PhysicsError as err:
            # (the state is not to be trusted: the step is not stored, the episode ends)
            return self._end(False, 0, f"physics: {err}")
        stages = self.task.progress(self.robot)
        success = stages == self.task.num_stages
        self.replay.exploration.add(action, float(success), success, self.robot.observe())
        if success or self.robot.steps >= self.episode_steps:
            return self._end(success, stages, "success" if success else "step_limit")
        return None

    def _end(self, success: bool, stages: int, end: str) -> dict:
        record = {"episode": self.episodes - 1, "steps": int(self.robot.steps),
                  "success": bool(success), "stages_completed": int(stages), "end": end}
        self.records.append(record)
        self.active = False
        return record

    def finish(self) -> None:
        """The budget is spent: an episode still running ends here (its reset was made)."""
        if self.active:
            self._end(False, self.task.progress(self.robot), "budget_spent")

    def save_epoch(self, epoch: int) -> None:
        """The transitions of ``epoch`` to their file (atomically)."""
        exploration = self.replay.exploration
        self.replay_dir.mkdir(parents=True, exist_ok=True)
        exploration.save(self.epoch_path(epoch), {"epoch": epoch},
                         steps_from=self.saved["steps"], frames_from=self.saved["frames"])
        self.saved = {"epochs": epoch + 1, "steps": len(exploration),
                      "frames": exploration.num_frames}

    def state_dict(self) -> dict:
        """What a checkpoint keeps (tensors and plain values only, what torch.load reads
        with ``weights_only``): counters, episode records, the simulator mid-episode."""
        state = {"steps": self.steps, "episodes": self.episodes, "active": self.active,
                 "records": [dict(r) for r in self.records], "saved": dict(self.saved)}
        if self.active:
            state["robot"] = {k: torch.from_numpy(np.array(v))
                              for k, v in self.robot.get_state().items()}
        return state

    def load_state_dict(self, state: dict) -> None:
        """Back to a checkpoint's ``state``: the transitions of its epochs read back, those
        of later epochs removed, the simulator where it was."""
        epochs = state["saved"]["epochs"]
        for path in self.replay_dir.glob("explore_*.npz"):
            if int(path.stem.split("_")[1]) >= epochs:
                path.unlink()
        exploration = self.replay.empty()
        for epoch in range(epochs):
            path = self.epoch_path(epoch)
            if not path.exists():
                raise DatasetError(f"{path}: missing; the checkpoint needs the transitions of "
                                   f"its {epochs} epochs")
            exploration.extend(read_npz(path)[0])
        if (len(exploration), exploration.num_frames) != (state["saved"]["steps"],
                                                          state["saved"]["frames"]):
            raise DatasetError(f"{self.replay_dir}: {len(exploration)} transitions on disk, "
                               f"the checkpoint's {epochs} epochs had {state['saved']['steps']}")
        self.replay.exploration = exploration
        self.steps, self.episodes, self.active = state["steps"], state["episodes"], state["active"]
        self.records, self.saved = [dict(r) for r in state["records"]], dict(state["saved"])
        if self.active:
            self.robot.set_state({k: v.numpy() for k, v in state["robot"].items()})

    def facts(self, control_hz: float) -> dict:
        """The exploration, for results.json."""
        return {"control_steps": self.steps, "robot_s": self.steps / control_hz,
                "episodes": self.episodes, "successes": sum(r["success"] for r in self.records),
                "episode_steps": self.episode_steps, "transitions": len(self.replay.exploration),
                "per_episode": list(self.records)}


class ExplorationSteps(IterableDataset):
    """The numbers of the control steps of the exploration's current epoch (from where it
    stands, at an epoch's start, to the epoch's end or the last step): each one training
    step of :class:`srlab.methods.ddpgfd_module.DDPGfDModule`."""

    def __init__(self, explorer: Explorer, epoch_steps: int):
        self.explorer, self.epoch_steps = explorer, epoch_steps

    def __iter__(self):
        start = self.explorer.steps
        return iter(range(start, min(self.explorer.total_steps, start + self.epoch_steps)))


class ExplorationData(L.LightningDataModule):
    def __init__(self, explorer: Explorer, epoch_steps: int):
        super().__init__()
        self.explorer, self.epoch_steps = explorer, epoch_steps

    def train_dataloader(self) -> DataLoader:
        return DataLoader(ExplorationSteps(self.explorer, self.epoch_steps), batch_size=None)


def episode_steps(cfg) -> int:
    """Control steps per exploration episode: ``method.episode_steps``, else a test episode's."""
    if cfg.method.episode_steps is not None:
        return cfg.method.episode_steps
    return min(cfg.task.max_episode_steps, cfg.budget.max_episode_steps or 10**9)


def build_module(cfg) -> DDPGfDModule:
    """The networks from a run's config: the task's keypoints, the ``network`` group's
    encoder, hidden layers, reconstruction weight and weight decay, the robot's image size
    and limits, and the method's DDPGfD settings."""
    net, m = cfg.network, cfg.method
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    return DDPGfDModule(
        keypoints=cfg.task.keypoints, hidden=tuple(net.hidden), image_size=cfg.robot.image_size,
        encoder=dict(net.encoder), recon_weight=net.recon_weight, weight_decay=net.weight_decay,
        limits=tuple(float(v) for v in limits), actor_lr=m.actor_lr, critic_lr=m.critic_lr,
        gamma=m.gamma, n_step=m.n_step, n_step_weight=m.n_step_weight, tau=m.tau,
        q_weight=m.q_weight, bc_weight=m.bc_weight, q_filter=m.q_filter,
        batch_size=m.batch_size, demo_fraction=m.demo_fraction, update_every=m.update_every,
        noise_std=m.noise_std, seed=cfg.seed)


def exploration_s(cfg) -> float:
    """Robot seconds to explore: ``method.exploration_s``, capped by ``budget.exploration_s``."""
    return min(cfg.method.exploration_s, cfg.budget.exploration_s or math.inf)


def fit(cfg, task, run_dir: Path, logger=None, callbacks=()) -> dict:
    """DDPGfD's exploration and training (see the module) on ``run_dir``'s demo buffer, in a
    simulator of its own; writes ``run_dir/policy.ckpt`` (while it runs,
    ``checkpoints/last.ckpt`` and ``replay/explore_<epoch>.npz``, from which an interrupted
    fit resumes); returns the training facts for results.json."""
    m, run_dir = cfg.method, Path(run_dir)
    total = max(1, round(exploration_s(cfg) * cfg.robot.control_hz))
    epochs = math.ceil(total / m.epoch_steps)
    steps_per_episode = episode_steps(cfg)
    # (room for every frame at once: an episode keeps one frame more than its steps)
    replay = Replay(Transitions.load(run_dir / DEMO_BUFFER),
                    capacity=total + math.ceil(total / steps_per_episode) + 1)
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    module = build_module(cfg)
    robot = make_robot(cfg.robot, task)
    try:
        explorer = Explorer(task, robot, replay, cfg.seed, steps_per_episode, total,
                            run_dir / REPLAY_DIR)
        if not (run_dir / RESUME_FILE).exists():
            explorer.clear()
        module.explorer = explorer
        # (DDPGfD's epochs are its exploration's, not budget.epochs)
        trainer, seconds = resumable_fit(epochs, run_dir, module,
                                         ExplorationData(explorer, m.epoch_steps), logger,
                                         callbacks, cfg.trainer)
        module.explorer = None  # (policy.ckpt: the networks alone)
        save_policy(trainer, run_dir)
        explorer.finish()
    finally:
        robot.close()
    exploration = explorer.facts(cfg.robot.control_hz)
    updates = explorer.steps // m.update_every
    log.info("explored %d control steps (%.0f robot s) in %d episodes, %d successful; %d "
             "updates on %d transitions (%s) in %.0f s", explorer.steps, exploration["robot_s"],
             explorer.episodes, exploration["successes"], updates, len(replay),
             trainer.strategy.root_device, seconds)
    return {"epochs": trainer.current_epoch, "train_frames": len(replay),
            "demo_transitions": len(replay.demo), "val_frames": 0, "updates": updates,
            "batch_size": m.batch_size, "seconds": seconds,
            "updates_per_second": updates / seconds if seconds > 0 else None,
            "final_metrics": {k: float(v) for k, v in trainer.callback_metrics.items()},
            "exploration": exploration}


class DDPGfDPolicy:
    """The actor's output executed every control step (see the module); ``limits`` (m/s x3,
    rad/s) scale its [-1, 1] velocity."""

    def __init__(self, module: DDPGfDModule, limits: np.ndarray):
        self.module, self.limits = module, np.asarray(limits, float)

    def reset(self) -> None:
        """Nothing to forget: the actor decides from the frame alone."""

    def act(self, observation: Observation) -> Act:
        return actor_act(self.module.act(observation.wrist)[0], self.limits)


class DDPGfD(Method):
    """DDPGfD (see the module): one demo, supervised exploration in simulation, the actor."""

    def collect(self, cfg, task, robot, run_dir: Path, demo) -> dict:
        limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
        buffer = demo_transitions(demo.trajectory["images"], demo.trajectory["actions"], limits)
        path = Path(run_dir) / DEMO_BUFFER
        path.parent.mkdir(parents=True, exist_ok=True)
        buffer.save(path, {"task": task.name, "seed": cfg.seed})
        digest = file_sha256(path)
        log.info("demo buffer: %d transitions of the run's demo", len(buffer))
        return {"collection": {"demos": 1, "frames": len(buffer), "file": str(DEMO_BUFFER),
                               "sha256": digest, "fingerprint": digest},
                "dataset_fingerprint": digest, "robot_time_collecting_s": 0.0}

    def train(self, cfg, task, run_dir: Path, logger) -> dict:
        return {"training": fit(cfg, task, run_dir, logger)}

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> DDPGfDPolicy:
        module = load_module(run_dir).to(eval_device(cfg.trainer.accelerator))
        return DDPGfDPolicy(module, np.asarray(module.hparams.limits, float))

    def effort(self, cfg, record: dict) -> dict:
        """One demonstration; a reset for its scene and one per exploration episode; the
        robot seconds explored, watched by a person; the transitions trained on."""
        exploration = record.get("training", {}).get("exploration", {})
        seconds = float(exploration.get("robot_s", 0.0))
        return {**super().effort(cfg, record), "resets": 1 + int(exploration.get("episodes", 0)),
                "supervised_exploration_s": seconds, "robot_collection_s": seconds}
