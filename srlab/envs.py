"""Every srlab task as a Gymnasium env, so other libraries can use the suite.

    observation: (64, 64, 3) uint8 wrist image
    action:      (5,) float32 in [-1, 1]: gripper-frame (v_x, v_y, v_z, v_yaw) as fractions of
                 the backend's limits, and grip (> 0 closes)
    reward:      1.0 when the task's success predicate holds (the episode then terminates)
    truncation:  after the task's ``max_episode_steps`` control steps (also the registered
                 spec's ``max_episode_steps``, so ``gymnasium.make`` adds a TimeLimit)
    info:        ``is_success`` (the task's success predicate), ``pose``, ``stages_completed``
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from omegaconf import OmegaConf

from srlab.config import CONF_DIR, TaskConfig, compose_config, group_options, validate
from srlab.sim.build import make_robot, make_task


class SelfReplayEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, task: str = "cup", overrides: tuple[str, ...] = (),
                 render_mode: Optional[str] = None):
        cfg = validate(compose_config([f"task={task}", *overrides]))
        self.task = make_task(cfg.task)
        self.robot = make_robot(cfg.robot, self.task)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(cfg.robot.control_hz)}
        size = cfg.robot.image_size
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (5,), np.float32)
        self._scale = np.array([cfg.robot.max_linear_speed] * 3 + [cfg.robot.max_yaw_rate])

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        placement = self.task.sample_placement(self.np_random)
        self.robot.reset(placement)
        return self.robot.observe(), self._info()

    def step(self, action):
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self.robot.step(np.append(action[:4] * self._scale, 1.0 if action[4] > 0 else 0.0))
        success = bool(self.task.success(self.robot))
        truncated = self.robot.steps >= self.task.cfg.max_episode_steps
        return self.robot.observe(), float(success), success, truncated, self._info(success)

    def _info(self, success: Optional[bool] = None) -> dict[str, Any]:
        if success is None:
            success = bool(self.task.success(self.robot))
        return {"is_success": success, "pose": self.robot.pose(),
                "stages_completed": self.task.progress(self.robot)}

    def render(self):
        if self.render_mode == "rgb_array":
            return self.robot.render()
        return None

    def close(self):
        self.robot.close()


def env_id(task: str) -> str:
    return f"srlab/{task.capitalize()}-v0"


def max_episode_steps(task: str) -> int:
    """The task's ``max_episode_steps`` as its YAML sets it, else the schema's default.

    Read from ``conf/task/<task>.yaml`` directly: composing every task's config with Hydra
    would make ``import srlab.envs`` several times slower.
    """
    steps = OmegaConf.load(CONF_DIR / "task" / f"{task}.yaml").get("max_episode_steps")
    return int(TaskConfig.max_episode_steps if steps is None else steps)


def register_envs() -> None:
    for task in group_options("task"):
        if env_id(task) not in gym.registry:
            gym.register(env_id(task), entry_point="srlab.envs:SelfReplayEnv",
                         max_episode_steps=max_episode_steps(task), kwargs={"task": task})


register_envs()
