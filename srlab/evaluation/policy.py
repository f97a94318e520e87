"""The interface every method is evaluated through: a policy that is reset at the start of each
episode and then asked, control step after control step, what to do next.

:func:`srlab.evaluation.evaluate.evaluate` only executes what a policy returns; what a method
learnt, and how, stays inside the method (``srlab.methods``). A policy sees what a real robot
would: the wrist camera's image and the gripper's own pose (its kinematics), never the scene's
truth; tools that replace learned parts by truth for diagnosis (``eval.oracle``) are built with
the simulator in hand and say so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np


@dataclass(frozen=True)
class Observation:
    """What the robot senses at one control step."""

    wrist: np.ndarray  # (H, W, 3) uint8, the wrist camera
    pose: np.ndarray  # (4,) the gripper's x, y, z (m) and yaw (rad) in the world frame
    step: int  # control steps since the episode began
    # The gripper's own sensing: the fingers' mean opening (m per finger) and whether they are
    # commanded closed (None: not sensed).
    fingers: float | None = None
    closed: bool | None = None


@dataclass
class Act:
    """What to execute next: one control step, or a chunk run open-loop (a replayed
    interaction), and what the method meant by it, for the episode's diagnostics."""

    actions: np.ndarray  # (T, 5): gripper-frame velocity (vx, vy, vz m/s, yaw rad/s) and grip
    # The stage the method is working on; None: the method has no stages (the evaluation then
    # measures against the stage the scene is in).
    stage: int | None = None
    # True: ``actions`` are the demo's interaction of ``stage``, started here because the
    # method judged its bottleneck reached (what the failure attribution calls "fired").
    replay: bool = False
    # True: after these actions the method is finished; the episode ends.
    done: bool = False
    # The method's own numbers for this step (confidences, ...), kept beside the evaluation's.
    info: dict = field(default_factory=dict)
    # With ``replay``, an interaction acted closed-loop by a learnt policy: after ``actions``,
    # a function of each next step's observation giving that step's action, or None once the
    # interaction is over. None: ``actions`` is the whole interaction (the demo's, open-loop).
    follow: Callable[["Observation"], np.ndarray | None] | None = None

    def __post_init__(self) -> None:
        self.actions = np.atleast_2d(np.asarray(self.actions, float))
        if self.actions.ndim != 2 or self.actions.shape[1] != 5 or not len(self.actions):
            raise ValueError(f"Act.actions must be (T >= 1, 5), got {self.actions.shape}")


class Policy(Protocol):
    """A method at test time."""

    def reset(self) -> None:
        """A new episode begins."""

    def act(self, observation: Observation) -> Act:
        """What to do at this control step."""
