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
  the plan from being ignored (``method.beta`` = 0.01, a choice: their project page gives
  no number).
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

import torch

from srlab.methods.lmp_module import fit, load_module
from srlab.methods.ril import GoalConditioned, GoalPolicy


class LMPPolicy(GoalPolicy):
    """The proposer's plan, refreshed every ``replan_every`` steps, decoded every step (see
    the module)."""

    def propose(self, present: torch.Tensor) -> torch.Tensor:
        return self.module.prior(present, self.goal)[0]

    def decode(self, present: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.module.act(present, self.goal, self.plan)


class LatentMotorPlans(GoalConditioned):
    """LMP-N (see the module): BC's N demos, a latent-plan goal-conditioned policy."""

    fit = staticmethod(fit)
    load_module = staticmethod(load_module)
    policy_class = LMPPolicy
    replan_key = "window"
