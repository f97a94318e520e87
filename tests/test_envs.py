"""Every task is a Gymnasium env that passes Gymnasium's own checker."""

import hashlib
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import srlab.envs
from srlab.config import group_options
from srlab.demonstration.operator import ScriptedOperator
from srlab.seeding import demo_rng
from srlab.sim.geometry import world_to_gripper, wrap_angle

from conftest import typed_config


@pytest.mark.parametrize("task_name", group_options("task"))
def test_check_env(task_name):
    env = gym.make(srlab.envs.env_id(task_name), render_mode="rgb_array")
    try:
        check_env(env.unwrapped)
        obs, info = env.reset(seed=0)
        assert obs.shape == (64, 64, 3) and obs.dtype == np.uint8
        assert env.render().ndim == 3
    finally:
        env.close()


def test_env_renders_headless_when_mujoco_is_imported_before_srlab():
    """MuJoCo picks its OpenGL backend when it is first imported; srlab's MUJOCO_GL=egl comes
    too late then, and without a display the default (GLFW) cannot render."""
    script = (
        "import hashlib, mujoco, gymnasium, srlab.envs\n"
        "env = gymnasium.make('srlab/Cup-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape, hashlib.sha256(obs.tobytes()).hexdigest())\n"
        "obs = env.step(env.action_space.sample())[0]\n"
        "print(obs.shape, obs.dtype)\n")
    environ = {k: v for k, v in os.environ.items()
               if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, "-c", script], env=environ, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    first, second = result.stdout.splitlines()
    assert second == "(64, 64, 3) uint8"
    # The same pixels as this process, which had MUJOCO_GL=egl before importing mujoco.
    env = gym.make("srlab/Cup-v0")
    try:
        obs, _ = env.reset(seed=0)
    finally:
        env.close()
    assert first == f"(64, 64, 3) {hashlib.sha256(obs.tobytes()).hexdigest()}"


@pytest.mark.parametrize("task_name", group_options("task"))
def test_env_spec_carries_the_task_episode_limit(task_name):
    spec = gym.spec(srlab.envs.env_id(task_name))
    assert spec.max_episode_steps == typed_config(f"task={task_name}").task.max_episode_steps


def test_the_spec_limit_truncates_at_exactly_max_episode_steps():
    # The task's own limit raised, so only the TimeLimit from the registered spec can stop it.
    env = gym.make("srlab/Cup-v0", overrides=("task.max_episode_steps=5000",))
    try:
        limit = gym.spec("srlab/Cup-v0").max_episode_steps
        env.reset(seed=0)
        still = np.zeros(5, np.float32)
        for step in range(1, limit + 1):
            _, _, terminated, truncated, info = env.step(still)
            assert not terminated and not info["is_success"]
            assert truncated == (step == limit), step
    finally:
        env.close()


def _limits(robot):
    """What an env action of 1 means: the backend's speed limits (m/s x3, rad/s)."""
    return np.array([robot.cfg.max_linear_speed] * 3 + [robot.cfg.max_yaw_rate])


def _drive(env, goal, grip):
    """Env actions that take the gripper to ``goal`` in a straight line at the limits (as
    :meth:`MujocoGripper.move_to` does), then hold still until it has settled."""
    robot = env.unwrapped.robot
    scale = _limits(robot)
    for _ in range(400):
        delta = goal - robot.target
        delta[3] = wrap_angle(delta[3])
        err = goal - robot.pose()
        if (np.abs(delta).max() < 1e-9 and np.linalg.norm(err[:3]) < 5e-4
                and abs(wrap_angle(err[3])) < 1e-3):
            return
        velocity = world_to_gripper(delta / (robot.steps_to(goal) * robot.dt), robot.pose()[3])
        env.step(np.append(velocity / scale, grip).astype(np.float32))
    raise AssertionError(f"did not reach {goal}")


def test_info_reports_is_success_false_in_a_fresh_scene_and_true_once_solved():
    env = gym.make("srlab/Cup-v0")
    try:
        robot, task = env.unwrapped.robot, env.unwrapped.task
        scale = _limits(robot)
        demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
        _, info = env.reset(seed=3)
        assert info["is_success"] is False
        _, reward, terminated, _, info = env.step(np.zeros(5, np.float32))
        assert info["is_success"] is False and reward == 0.0 and not terminated
        # Solve it through env actions only: each stage's true bottleneck, then the demo's
        # interaction (gripper-frame velocities and grip) as env actions.
        for j in range(demo.num_stages):
            interaction = demo.interaction_actions[j]
            grip = 1.0 if interaction[0][4] > 0.5 else -1.0
            _drive(env, demo.true_bottleneck(robot, j), grip)
            assert not task.success(robot)
            for action in interaction:
                env_action = np.append(action[:4] / scale, 1.0 if action[4] > 0.5 else -1.0)
                _, reward, terminated, truncated, info = env.step(env_action.astype(np.float32))
                assert info["is_success"] == task.success(robot)
                if terminated:
                    break
        assert info["is_success"] is True and terminated and reward == 1.0 and not truncated
        assert info["stages_completed"] == task.num_stages
    finally:
        env.close()
