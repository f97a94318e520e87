"""What the one-demonstration servoing baselines share (:mod:`srlab.methods.flowcontrol`,
:mod:`srlab.methods.sift`): the demo's goal views, the servo-then-replay controller, and the
method that builds it. Neither collects nor trains: their phases are demo and eval.

Per stage j, in order (open-loop: neither baseline has a stage classifier): every control
step an *estimator* compares the live wrist image with the demo's wrist image at stage j's
bottleneck and returns where that bottleneck is from the gripper (``offset``, the gripper
frame's (dx, dy, dz, dyaw), :mod:`srlab.methods.servo_geometry`); the gripper moves by the
proportional law the collector uses (:func:`srlab.learning.labels.reach_velocity`, with the
method's own gains) within the robot's limits; once the offset is inside the thresholds the
demo's interaction of stage j is replayed exactly as Self-Replay's controller replays it
(:class:`srlab.methods.controller.StagedReplay`), and stage j + 1 begins.

The operator's one-time mark: for each stage, the wrist camera's segmentation of the
reference object (the one the stage interacts with, ``demo.references[j]``) in the demo's
bottleneck frame, as a person would outline it once on the demo's images. ``demo.npz``
keeps RGB only, so the mark and the demo's depth (FlowControl's RGB-D camera) are rendered
again in the demo's own scene, replayed to each bottleneck on a robot of its own (its poses
within a tenth of a millimetre of the demo's, as :func:`srlab.demonstration.demo.reconstruct_held`
replays it); the goal colour image is the demo's own.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from srlab.learning.labels import reach_velocity, velocity_limits
from srlab.methods.controller import Decision, StagedReplay
from srlab.methods.method import Method
from srlab.sim.build import make_robot


@dataclass(frozen=True)
class StageGoal:
    """What the demo gives one stage's servoing: its bottleneck view."""

    image: np.ndarray  # (H, W, 3) uint8, the demo's wrist image at the bottleneck
    depth: np.ndarray  # (H, W) float32 m, the wrist camera's depth there
    mark: np.ndarray  # (H, W) bool, the operator's mark: the reference object's pixels
    pose: np.ndarray  # (4,) world frame, the demo's bottleneck pose (kinematics)


def demo_goals(robot_cfg, task, demo) -> list[StageGoal]:
    """Per stage, the demo's bottleneck view with its depth and the operator's mark (see the
    module), rendered on a robot of its own in the demo's scene (never the evaluation's,
    which may hold distractors or moved lights)."""
    robot = make_robot(robot_cfg, task)
    try:
        robot.reset(demo.placement)
        goals = []
        for j in range(demo.num_stages):
            robot.move_to(demo.bottleneck_poses[j])
            reference = robot.model.body(demo.references[j]).id
            goals.append(StageGoal(image=demo.bottleneck_images[j], depth=robot.observe_depth(),
                                   mark=robot.pixel_bodies() == reference,
                                   pose=np.asarray(demo.bottleneck_poses[j], float)))
            for action in demo.interaction_actions[j]:
                robot.step(action)
        return goals
    finally:
        robot.close()


class Estimator(ABC):
    """Where stage j's bottleneck is, from the live wrist image. Subclasses define
    :meth:`offset` and may keep diagnostics of the last estimate in ``info``."""

    info: dict

    def reset(self) -> None:
        """A new episode begins."""
        self.info = {}

    @abstractmethod
    def offset(self, stage: int, image: np.ndarray, height: float) -> np.ndarray | None:
        """(4,) the bottleneck in the gripper frame (dx, dy, dz m, dyaw rad), or None when
        the image gives too little to tell. ``image`` (H, W, 3) uint8 is the live wrist
        frame; ``height`` the gripper's (m, world frame, its kinematics)."""


class ServoReplay(StagedReplay):
    """The servo-then-replay policy (:class:`srlab.evaluation.policy.Policy`); see the module.

    ``cfg``: the method's config (gains, thresholds, ``max_steps_per_stage``).
    ``tolerance``: (m, rad) the thresholds on the estimated offset. When the estimator can
    tell nothing (too few points or matches: "lost"), the gripper holds its x, y and yaw and
    goes to the height of the demo's bottleneck (its own kinematics against the demo's),
    where the goal view was taken, then holds still: FlowControl's code does the same
    (no motion from a fit of too few points, z always from the demo's height); it never
    searches sideways. A stage not reached after ``max_steps_per_stage`` control steps is
    replayed where the gripper is, so that a lost stage ends the episode's try instead of its
    clock (the attribution still names what went wrong first: mostly ``reach_stalled``, the
    gripper held still while lost). ``info`` of every step: the estimator's diagnostics
    (``estimate_mm``, ``estimate_yaw_deg``, points or matches), ``lost``, ``timed_out``."""

    def __init__(self, demo, estimator: Estimator, cfg, tolerance: tuple[float, float],
                 limits: np.ndarray):
        self.demo, self.estimator, self.cfg = demo, estimator, cfg
        self.tolerance = tolerance
        self.limits = np.asarray(limits, float)
        # Reaching keeps the grip the operator had at each bottleneck (as Self-Replay's).
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]
        self.reset()

    def reset(self) -> None:
        self.stage = 0
        self.steps = 0  # control steps spent on this stage
        self.estimator.reset()

    def decide(self, image: np.ndarray, height: float | None = None,
               yaw: float | None = None) -> Decision:
        j = self.stage
        self.steps += 1
        offset = self.estimator.offset(j, image, height)
        lost = offset is None
        if not lost:
            self.estimator.info.update(estimate_mm=float(1000 * np.linalg.norm(offset[:3])),
                                       estimate_yaw_deg=float(np.degrees(offset[3])))
        else:
            # Hold x, y and yaw, and go to the height the demo's bottleneck had (the robot's
            # own kinematics), as FlowControl's code does with too few points.
            offset = np.array([0.0, 0.0, self.demo.bottleneck_poses[j][2] - height, 0.0])
        velocity = reach_velocity(offset, self.cfg, self.limits)[0]
        aligned = not lost and bool(np.linalg.norm(offset[:3]) < self.tolerance[0]
                                    and abs(offset[3]) < self.tolerance[1])
        timed_out = self.steps >= self.cfg.max_steps_per_stage
        self.estimator.info.update(lost=lost, timed_out=timed_out and not aligned)
        return Decision(stage=j, reached=aligned or timed_out, velocity=velocity,
                        grip=self.grips[j], stage_prob=1.0, reached_prob=float(aligned))

    def act(self, observation):
        act = super().act(observation)
        act.info.update(self.estimator.info)
        return act

    def interaction(self, stage: int) -> np.ndarray:
        """(T, 5) the demo's recorded interaction actions of ``stage``, replayed open-loop."""
        return self.demo.interaction_actions[stage]

    def replayed(self, stage: int) -> None:
        self.stage = min(stage + 1, self.demo.num_stages - 1)
        self.steps = 0


def tolerance(cfg, task_cfg) -> tuple[float, float]:
    """(m, rad) the method's thresholds; a null key takes the task's reached tolerance (what
    Self-Replay's r_j is trained to say, and what the task's interaction tolerates)."""
    position = task_cfg.reached_position if cfg.reached_position is None else cfg.reached_position
    yaw = task_cfg.reached_yaw_deg if cfg.reached_yaw_deg is None else cfg.reached_yaw_deg
    return float(position), math.radians(yaw)


class ServoMethod(Method):
    """A one-demo servoing baseline: the demo, then at test time :class:`ServoReplay` with the
    subclass's :meth:`estimator`. Nothing collected or trained."""

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> ServoReplay:
        # (OpenCV's own threads: a 256x256 DIS flow took 6.8 ms on one, 8.2 ms on two cores)
        cv2.setNumThreads(1)
        goals = demo_goals(cfg.robot, task, demo)
        limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
        return ServoReplay(demo, self.estimator(cfg, robot, goals), self.cfg,
                           tolerance(self.cfg, cfg.task), limits)

    @abstractmethod
    def estimator(self, cfg, robot, goals: list[StageGoal]) -> Estimator:
        """The method's estimator for ``robot`` (the evaluation's) and the demo's ``goals``."""
