"""Latent Motor Plans (Lynch et al. 2019, "Learning Latent Plans from Play"), the Self-Replay
paper's LMP-N baseline, as a method (``method=lmp``).

collect  the scripted operator demonstrates the whole task ``method.demos`` times, each demo in
         a scene configuration of its own, exactly as BC's (:mod:`srlab.methods.bc`)
train    plan recogniser, plan proposer and plan-conditioned policy on windows of the demos
         (:mod:`srlab.methods.lmp_module`)                                  -> policy.ckpt
eval     every ``method.window`` control steps the proposer gives a plan from the wrist image
         and the goal image; every step the policy acts on the image, the goal and the plan,
         for the task's step limit

What the paper specifies: LMP as one of two "state-of-the-art methods from the recent
literature to learn multi-stage tasks from demonstrations ... [that] use human demonstrations
to learn a goal-conditioned policy, that can also learn to decompose a longer task into
sub-tasks"; end-to-end demos from N configurations, RGB observations and end-effector-frame
actions, "the same network architecture we use as our bottleneck reaching network"; LMP-1 and
LMP-20 in Table 1 (cup 3 and 62, fork 0 and 48, stack 0 and 38, cut 0 and 23, insert 0 and 20,
push 0 and 33, pan 0 and 50, hammer 0 and 53 %).

Where it leaves choices open, what is done here, following Lynch et al.:

- Windows of 32 control steps, the goal the window's last frame, replanning every 32 steps at
  test time (their kappa = 32; ``method.window``); a bidirectional recurrent recogniser;
  Gaussian posterior and prior with diagonal covariance; the KL weighted by beta < 1 to keep
  the plan from being ignored (``method.beta`` = 0.01; they give no number here).
- The networks see the wrist image through BC's DSAE (the ``network`` group's), as the paper
  says; the policy is an MLP on the present's and the goal's keypoints and the plan, the
  reaching networks' kind of head (Lynch et al.'s is recurrent).
- The window is read every ``method.stride`` steps (4) on a 2-core CPU (see
  :mod:`srlab.methods.lmp_module`); ``budget.batch_size`` counts the frames a batch reads.
- At test time the plan is the proposer's mean, not a sample, so an episode does not depend
  on the draws of the ones before it. The goal is the last wrist frame of the run's own
  demonstration, as RIL's (:mod:`srlab.methods.ril`). No notion of done: an episode runs to
  the task's step limit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from srlab.evaluation.policy import Act, Observation
from srlab.learning.labels import velocity_limits
from srlab.methods.bc import BehaviouralCloning, demo_frames
from srlab.methods.lmp_module import fit, load_module


class LMPPolicy:
    """The proposer's plan, refreshed every ``replan_every`` steps, decoded every step (see
    the module); ``goal``: the goal image (H, W, 3) uint8."""

    def __init__(self, module, limits: np.ndarray, goal: np.ndarray, replan_every: int):
        self.module, self.limits = module.eval(), np.asarray(limits, float)
        self.replan_every = replan_every
        with torch.no_grad():
            self.goal = module.keypoints(goal)
        self.plan: torch.Tensor | None = None
        self.steps = 0

    def reset(self) -> None:
        self.plan, self.steps = None, 0

    @torch.no_grad()
    def act(self, observation: Observation) -> Act:
        present = self.module.keypoints(observation.wrist)
        if self.plan is None or self.steps % self.replan_every == 0:
            self.plan = self.module.prior(present, self.goal)[0]
        self.steps += 1
        out = self.module.act(present, self.goal, self.plan)
        velocity = np.clip(out["velocity"][0].numpy(), -1, 1) * self.limits
        grip = float(torch.sigmoid(out["grip_logit"][0]))
        return Act(np.append(velocity, float(grip > 0.5)), stage=None, info={"grip_prob": grip})


class LatentMotorPlans(BehaviouralCloning):
    """LMP-N (see the module): BC's N demos, a latent-plan goal-conditioned policy."""

    def train(self, cfg, task, run_dir: Path, logger) -> dict:
        limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
        frames = demo_frames(task, run_dir, self.cfg.demos, limits)
        return {"training": fit(cfg, run_dir, frames, logger)}

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> LMPPolicy:
        module = load_module(run_dir)
        return LMPPolicy(module, np.asarray(module.hparams.limits, float),
                         demo.trajectory["images"][-1], self.cfg.window)
