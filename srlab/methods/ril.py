"""Relay Imitation Learning (Gupta et al. 2019), the Self-Replay paper's RIL-N baseline, as a
method (``method=ril``).

collect  the scripted operator demonstrates the whole task ``method.demos`` times, each demo in
         a scene configuration of its own, exactly as BC's (:mod:`srlab.methods.bc`)
train    a goal-conditioned two-level policy with relay relabelling on every frame of the
         demos (:mod:`srlab.methods.ril_module`)                          -> policy.ckpt
eval     every ``method.replan_every`` control steps the high level proposes a subgoal from
         the wrist image and the goal image; every step the low level acts towards it, for
         the task's step limit

What the paper specifies: RIL as one of two "state-of-the-art methods from the recent
literature to learn multi-stage tasks from demonstrations ... [that] use human demonstrations
to learn a goal-conditioned policy, that can also learn to decompose a longer task into
sub-tasks"; end-to-end demos from N configurations, RGB observations and end-effector-frame
actions, "the same network architecture we use as our bottleneck reaching network"; RIL-1 and
RIL-20 in Table 1 (cup 0 and 60, fork 0 and 52, stack 0 and 38, cut 0 and 17, insert 0 and
18, push 3 and 37, pan 2 and 48, hammer 2 and 52 %) and RIL-10, RIL-30 on stack with 1, 2 and
4 stages (60/40/15, 90/75/35).

Where it leaves choices open, what is done here, following Gupta et al.:

- Relay relabelling as they describe it; the high level decides every 30 control steps,
  its subgoal held fixed meanwhile (their H = 30, ``method.replan_every``). The windows are
  choices made here (their project page gives no W_l or W_h): the low level's as long as H
  (``method.low_window`` = 30, so a subgoal is one the low level learnt to reach in that
  time), the high level's to the demo's end (``method.high_window`` null), since the
  test-time goal is a demo's end.
- Goals are images. Gupta et al.'s goals are states; with a wrist camera the state is the
  image, so the high level proposes the subgoal in the DSAE's keypoint space (see
  :mod:`srlab.methods.ril_module`). The network is BC's: the ``network`` group's DSAE and MLP
  sizes and optimiser, no augmentation, ``budget.epochs`` and ``budget.batch_size``.
- The goal at test time is the last wrist frame of the run's own demonstration (the one
  demonstration every method gets): what the finished task looks like from the wrist, the
  one goal image an operator would give. In training the goals are the demos' own frames.
- Like BC, RIL has no notion of being done: an episode runs to the task's step limit.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np
import torch

from srlab.evaluation.policy import Act, Observation
from srlab.learning.train import eval_device
from srlab.methods.bc import BehaviouralCloning, network_act
from srlab.methods.ril_module import fit, load_module


class GoalPolicy(ABC):
    """A goal-conditioned policy on a module's keypoints (RIL's, LMP's): every
    ``replan_every`` steps a new plan from the present and the goal (:meth:`propose`), every
    step the action from the present and the plan (:meth:`decode`); ``goal``: the goal image
    (H, W, 3) uint8. A subclass gives the two."""

    def __init__(self, module, limits: np.ndarray, goal: np.ndarray, replan_every: int):
        self.module, self.limits = module.eval(), np.asarray(limits, float)
        self.replan_every = replan_every
        with torch.no_grad():
            self.goal = module.keypoints(goal)
        self.plan: torch.Tensor | None = None
        self.steps = 0

    @abstractmethod
    def propose(self, present: torch.Tensor) -> torch.Tensor:
        """The plan from the present's (1, 2K) keypoints and ``self.goal``."""

    @abstractmethod
    def decode(self, present: torch.Tensor) -> dict[str, torch.Tensor]:
        """``velocity`` (1, 4) in [-1, 1] and ``grip_logit`` (1,) from the present's keypoints
        and ``self.plan``."""

    def reset(self) -> None:
        self.plan, self.steps = None, 0

    @torch.no_grad()
    def act(self, observation: Observation) -> Act:
        present = self.module.keypoints(observation.wrist)
        if self.plan is None or self.steps % self.replan_every == 0:
            self.plan = self.propose(present)
        self.steps += 1
        out = self.decode(present)
        return network_act(out["velocity"][0].cpu().numpy(),
                           float(torch.sigmoid(out["grip_logit"][0])), self.limits)


class RILPolicy(GoalPolicy):
    """The high level's subgoal, refreshed every ``replan_every`` steps, and the low level's
    action towards it (see the module)."""

    def propose(self, present: torch.Tensor) -> torch.Tensor:
        return self.module.subgoal(present, self.goal)

    def decode(self, present: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.module.act(present, self.plan)


class GoalConditioned(BehaviouralCloning):
    """A method on BC's demos whose policy (``policy_class``, a :class:`GoalPolicy`) heads for
    the goal image, the last wrist frame of the run's own demo, replanning every
    ``method.<replan_key>`` steps."""

    policy_class: type[GoalPolicy]
    replan_key: str

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> GoalPolicy:
        module = self.load_module(run_dir).to(eval_device(cfg.trainer.accelerator))
        return self.policy_class(module, np.asarray(module.hparams.limits, float),
                                 demo.trajectory["images"][-1],
                                 getattr(self.cfg, self.replan_key))


class RelayImitation(GoalConditioned):
    """RIL-N (see the module): BC's N demos, a two-level goal-conditioned policy."""

    fit = staticmethod(fit)
    load_module = staticmethod(load_module)
    policy_class = RILPolicy
    replan_key = "replan_every"
