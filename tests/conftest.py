import subprocess
import sys

import pytest

from srlab.build import make_robot, make_task
from srlab.config import compose_config, validate


def typed_config(*overrides: str):
    return validate(compose_config(list(overrides)))


@pytest.fixture
def world():
    """Build (cfg, task, robot) from overrides; robots are closed after the test."""
    robots = []

    def build(*overrides: str):
        cfg = typed_config(*overrides)
        task = make_task(cfg.task)
        robot = make_robot(cfg.robot, task)
        robots.append(robot)
        return cfg, task, robot

    yield build
    for r in robots:
        r.close()


def run_srlab(*args: str, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m srlab ARGS`` in a subprocess, as a user would run it."""
    return subprocess.run([sys.executable, "-m", "srlab", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)
