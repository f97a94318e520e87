"""The scripted operator: it plays the human who gives the one demonstration.

It knows the objects' poses. For each stage it drives the gripper in free space to the stage's
bottleneck (the task's offset in the reference object's frame), keeps only that final pose, read
back from kinematics, then performs the interaction, every commanded action recorded.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from srlab.demonstration.demo import Demo, held_at_bottleneck
from srlab.sim.geometry import compose, relative, world_to_gripper, wrap_angle
from srlab.sim.task import Task, segments_to_actions


class DemoFailed(RuntimeError):
    """The operator's own demonstration did not solve the task."""


class DemoRecorder:
    """Builds a :class:`Demo` while someone (the scripted operator, a person at the keyboard)
    drives the robot: every control step recorded, each stage's bottleneck marked, the
    interaction actions kept for replay."""

    def __init__(self, task: Task, robot, placement: Mapping[str, np.ndarray]):
        self.task, self.robot = task, robot
        self.placement = {k: np.asarray(v, float) for k, v in placement.items()}
        self.traj = {k: [] for k in ("images", "poses", "actions", "stages", "phases")}
        self.poses, self.offsets, self.images, self.interactions = [], [], [], []
        self.held, self.held_offsets = [], []
        robot.reset(placement)

    @property
    def stage(self) -> int:
        """The stage being demonstrated: bottlenecks marked so far."""
        return len(self.interactions)

    def record(self, phase: int, action: np.ndarray) -> None:
        """Record the current frame and the action about to be executed (phase 0 reach,
        1 interaction)."""
        robot, traj = self.robot, self.traj
        traj["images"].append(robot.observe())
        traj["poses"].append(robot.pose())
        traj["actions"].append(np.asarray(action, float))
        traj["stages"].append(self.stage if phase == 0 else self.stage - 1)
        traj["phases"].append(phase)

    def mark_bottleneck(self) -> None:
        """The gripper is at this stage's bottleneck: keep the pose, its offset in the stage's
        reference frame and the image; the interaction starts."""
        robot = self.robot
        reference = self.task.stages[self.stage].reference
        bottleneck = robot.pose()
        self.poses.append(bottleneck)
        self.offsets.append(relative(robot.body_pose(reference), bottleneck))
        self.images.append(robot.observe())
        body, offset = held_at_bottleneck(self.task, robot, reference)
        self.held.append(body)
        self.held_offsets.append(offset)
        self.interactions.append([])

    def step_interaction(self, action: np.ndarray) -> None:
        """Record and execute one interaction step of the current stage."""
        self.record(1, action)
        self.interactions[-1].append(np.asarray(action, float))
        self.robot.step(action)

    def finish(self, seed: int = 0) -> Demo:
        if len(self.interactions) != self.task.num_stages:
            raise DemoFailed(f"{len(self.interactions)} of {self.task.num_stages} stages demonstrated")
        traj = self.traj
        return Demo(
            task=self.task.name, seed=seed, success=self.task.success(self.robot),
            placement=self.placement, references=[s.reference for s in self.task.stages],
            bottleneck_poses=np.array(self.poses), bottleneck_offsets=np.array(self.offsets),
            bottleneck_images=np.array(self.images),
            interaction_actions=[np.array(a, dtype=np.float64).reshape(-1, 5)
                                 for a in self.interactions],
            held=list(self.held), held_offsets=np.array(self.held_offsets).reshape(-1, 4),
            trajectory={"images": np.array(traj["images"], dtype=np.uint8),
                        "poses": np.array(traj["poses"]),
                        "actions": np.array(traj["actions"]),
                        "stages": np.array(traj["stages"], dtype=np.int64),
                        "phases": np.array(traj["phases"], dtype=np.int64)},
        )


class ScriptedOperator:
    def __init__(self, task: Task, robot):
        self.task = task
        self.robot = robot

    def demonstrate(self, placement: Mapping[str, np.ndarray], seed: int = 0) -> Demo:
        task, robot = self.task, self.robot
        recorder = DemoRecorder(task, robot, placement)
        for stage in task.stages:
            goal = compose(robot.body_pose(stage.reference), stage.bottleneck_offset)
            # Free-space reach: the operator's path is recorded for the baselines; the method
            # keeps only its end.
            start = len(recorder.traj["actions"])
            robot.move_to(goal, on_step=lambda: recorder.record(0, np.full(5, np.nan)))
            # Reach actions are what the backend executed: the recorded pose differences.
            self._fill_reach_actions(recorder.traj, start, robot)
            recorder.mark_bottleneck()
            actions = segments_to_actions(stage.interaction, robot.dt, robot.grip_command(),
                                          robot.cfg.max_yaw_rate)
            for a in actions:
                recorder.step_interaction(a)
        return recorder.finish(seed)

    @staticmethod
    def _fill_reach_actions(traj, start: int, robot) -> None:
        """Label reach steps with the gripper-frame velocity that took each pose to the next."""
        traj["actions"][start:] = executed_actions(traj["poses"][start:] + [robot.pose()], robot)


def executed_actions(poses: list, robot) -> list[np.ndarray]:
    """The actions (gripper-frame velocity, the grip ``robot`` holds) that took each of
    ``poses`` (world, one per control step, the last where the steps ended) to the next."""
    actions = []
    for before, after in zip(poses[:-1], poses[1:]):
        delta = after - before
        delta[3] = wrap_angle(delta[3])
        actions.append(np.append(world_to_gripper(delta / robot.dt, before[3]),
                                 robot.grip_command()))
    return actions
