"""The scripted operator: it plays the human who gives the one demonstration.

It knows the objects' poses. For each stage it drives the gripper in free space to the stage's
bottleneck (the task's offset in the reference object's frame), keeps only that final pose, read
back from kinematics, then performs the interaction, every commanded action recorded.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from srlab.demo import Demo
from srlab.geometry import compose, relative, world_to_gripper, wrap_angle
from srlab.task import Task, segments_to_actions


class DemoFailed(RuntimeError):
    """The operator's own demonstration did not solve the task."""


class ScriptedOperator:
    def __init__(self, task: Task, robot):
        self.task = task
        self.robot = robot

    def demonstrate(self, placement: Mapping[str, np.ndarray], seed: int = 0) -> Demo:
        task, robot = self.task, self.robot
        robot.reset(placement)
        traj = {k: [] for k in ("images", "poses", "actions", "stages", "phases")}
        poses, offsets, images, interactions = [], [], [], []

        def record(stage: int, phase: int, action: np.ndarray) -> None:
            traj["images"].append(robot.observe())
            traj["poses"].append(robot.pose())
            traj["actions"].append(action)
            traj["stages"].append(stage)
            traj["phases"].append(phase)

        for j, stage in enumerate(task.stages):
            reference = robot.body_pose(stage.reference)
            goal = compose(reference, stage.bottleneck_offset)
            # Free-space reach: the operator's path is recorded for the baselines; the method
            # keeps only its end.
            start = len(traj["actions"])
            robot.move_to(goal, on_step=lambda j=j: record(j, 0, np.full(5, np.nan)))
            # Reach actions are what the backend executed: the recorded pose differences.
            self._fill_reach_actions(traj, start, robot)
            bottleneck = robot.pose()
            poses.append(bottleneck)
            offsets.append(relative(robot.body_pose(stage.reference), bottleneck))
            images.append(robot.observe())
            actions = segments_to_actions(stage.interaction, robot.dt, robot.grip_command(),
                                          robot.cfg.max_yaw_rate)
            for a in actions:
                record(j, 1, a)
                robot.step(a)
            interactions.append(actions)
        return Demo(
            task=task.name, seed=seed, success=task.success(robot),
            placement={k: np.asarray(v, float) for k, v in placement.items()},
            references=[s.reference for s in task.stages],
            bottleneck_poses=np.array(poses), bottleneck_offsets=np.array(offsets),
            bottleneck_images=np.array(images),
            interaction_actions=interactions,
            trajectory={"images": np.array(traj["images"], dtype=np.uint8),
                        "poses": np.array(traj["poses"]),
                        "actions": np.array(traj["actions"]),
                        "stages": np.array(traj["stages"], dtype=np.int64),
                        "phases": np.array(traj["phases"], dtype=np.int64)},
        )

    @staticmethod
    def _fill_reach_actions(traj, start: int, robot) -> None:
        """Label reach steps with the gripper-frame velocity that took each pose to the next."""
        poses = traj["poses"][start:] + [robot.pose()]
        for k in range(start, len(traj["actions"])):
            delta = poses[k - start + 1] - poses[k - start]
            delta[3] = wrap_angle(delta[3])
            velocity = world_to_gripper(delta / robot.dt, poses[k - start][3])
            traj["actions"][k] = np.append(velocity, robot.grip_command())
