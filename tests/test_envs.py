"""Every task is a Gymnasium env that passes Gymnasium's own checker."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import srlab.envs
from srlab.config import group_options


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
