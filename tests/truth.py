"""Test stand-ins from the simulator's truth: a controller that reaches each true bottleneck,
and the scripted operator's demo; evaluation, perturbation and record tests share them."""

import numpy as np

from srlab.demonstration.operator import ScriptedOperator
from srlab.methods.controller import Decision, StagedReplay
from srlab.seeding import demo_rng
from srlab.sim.geometry import world_to_gripper, wrap_angle


class TrueBottleneckController(StagedReplay):
    """The controller interface of :class:`srlab.methods.controller.SelfReplayController`, from the
    simulator's truth: the stage is what the scene shows done, the reaching command is the
    straight line at the limits to that stage's true bottleneck (as ``move_to`` drives; taken
    when the stage is first seen, and again after each replay), and the bottleneck is
    "reached" once the gripper has settled on it.

    ``follow_scene=False``: the stage is instead the number of interactions replayed so far,
    so the controller never notices that a stage was undone. ``idle_episodes``: in those
    episodes (counted by :meth:`reset`) it holds still and never reaches anything.
    """

    def __init__(self, task, robot, demo, follow_scene: bool = True, idle_episodes=()):
        self.task, self.robot, self.demo = task, robot, demo
        self.follow_scene, self.idle_episodes = follow_scene, set(idle_episodes)
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]
        self.episode, self.replays, self.settling, self.goal = -1, 0, 0, None

    def reset(self) -> None:
        self.episode, self.replays, self.settling, self.goal = self.episode + 1, 0, 0, None

    def replayed(self, stage: int) -> None:
        self.replays, self.goal = self.replays + 1, None

    def interaction(self, stage: int) -> np.ndarray:
        return self.demo.interaction_actions[stage]

    def decide(self, image, height=None, yaw=None) -> Decision:
        robot, last = self.robot, self.demo.num_stages - 1
        done = self.task.progress(robot) if self.follow_scene else self.replays
        j = min(done, last)
        if self.episode in self.idle_episodes:
            return Decision(j, False, np.zeros(4), self.grips[j], 1.0, 0.0)
        if self.goal is None or self.goal[0] != j:
            goal = self.demo.true_bottleneck(robot, j)
            goal[:3] = np.clip(goal[:3], robot.cfg.workspace_low, robot.cfg.workspace_high)
            self.goal, self.settling = (j, goal), 0
        goal = self.goal[1]
        delta = goal - robot.target
        delta[3] = wrap_angle(delta[3])
        if np.abs(delta).max() > 1e-9:
            world = delta / (robot.steps_to(goal) * robot.dt)
            return Decision(j, False, world_to_gripper(world, robot.pose()[3]), self.grips[j],
                            1.0, 0.0)
        error = robot.pose() - goal
        settled = ((np.linalg.norm(error[:3]) < robot.cfg.settle_tolerance
                    and abs(wrap_angle(error[3])) < 1e-3)
                   or self.settling >= robot.cfg.max_settle_steps)
        self.settling += 1
        return Decision(j, bool(settled), np.zeros(4), self.grips[j], 1.0, float(settled))


def scripted_demo(task, robot, seed: int = 0):
    return ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(seed)))
