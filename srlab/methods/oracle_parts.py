"""Self-Replay's test-time controller with any of its three learned parts replaced by ground
truth from the simulator (``eval.oracle``), for failure attribution only: ``stage`` from
``task.progress``, ``reach`` from the true relative bottleneck through the same proportional
law the collector executes and the reaching network learns, ``reached`` from the task's
tolerance. With all three replaced an evaluation is the oracle check (``phase=oracle``) driven
step by step.
"""

from __future__ import annotations

import math

import numpy as np

from srlab.config import ORACLE_PARTS
from srlab.evaluation.attribution import true_stage
from srlab.learning.labels import reach_velocity, relative_bottleneck
from srlab.methods.controller import Decision, StagedReplay
from srlab.sim.geometry import pose_error


class OracleParts(StagedReplay):
    """A test-time controller whose ``parts`` (a subset of :data:`ORACLE_PARTS`) are ground
    truth read from ``robot``; the others are ``controller``'s learned ones. Same interface
    as :class:`srlab.methods.controller.SelfReplayController`."""

    def __init__(self, controller, parts, task, robot, labels, limits):
        unknown = set(parts) - set(ORACLE_PARTS)
        if unknown:
            raise ValueError(f"unknown oracle parts {sorted(unknown)}; valid: {ORACLE_PARTS}")
        self.learned, self.parts = controller, set(parts)
        self.task, self.robot, self.demo = task, robot, controller.demo
        self.labels, self.limits = labels, np.asarray(limits, float)
        self.tolerance = (task.cfg.reached_position, math.radians(task.cfg.reached_yaw_deg))

    def reset(self) -> None:
        self.learned.reset()

    def sense(self, observation) -> None:
        self.learned.sense(observation)

    def replayed(self, stage: int) -> None:
        self.learned.replayed(stage)

    def interaction(self, stage: int) -> np.ndarray:
        return self.learned.interaction(stage)

    def decide(self, image: np.ndarray, height: float | None = None,
               yaw: float | None = None) -> Decision:
        learned = None
        if self.parts != set(ORACLE_PARTS):
            out = self.learned.predict(image, height, yaw)
            j = true_stage(self.task, self.robot) if "stage" in self.parts else \
                self.learned.stage_of(out)
            learned = self.learned.decision(out, j)
        else:
            j = true_stage(self.task, self.robot)
        pose = self.robot.pose()
        bottleneck = self.demo.true_bottleneck(self.robot, j)
        if "reach" in self.parts:
            velocity = reach_velocity(relative_bottleneck(pose, bottleneck), self.labels,
                                      self.limits)[0]
        else:
            velocity = learned.velocity
        if "reached" in self.parts:
            position, yaw = pose_error(pose, bottleneck)
            reached, reached_prob = position < self.tolerance[0] and yaw < self.tolerance[1], 1.0
        else:
            reached, reached_prob = learned.reached, learned.reached_prob
        return Decision(stage=j, reached=bool(reached), velocity=velocity,
                        grip=self.learned.grips[j],
                        stage_prob=1.0 if learned is None else learned.stage_prob,
                        reached_prob=float(reached_prob))
