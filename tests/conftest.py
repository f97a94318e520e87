import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from srlab.config import compose_config, validate
from srlab.methods.bc_module import DemoFrames
from srlab.sim.build import make_robot, make_task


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


def run_srlab(*args: str, cwd=None, timeout: float = 300, module: str = "srlab",
              env: dict | None = None) -> subprocess.CompletedProcess:
    """``python -m srlab ARGS`` (or another ``module``) in a subprocess, as a user would run it;
    ``env``: variables to set on top of this process's environment."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **(env or {})})


SMOKE_RUN = ("budget=smoke", "logger=none", "eval.videos=1")


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory):
    """A whole smoke run of cup (demo, collection, training, evaluation), made once; tests
    that change it work on a copy (:func:`copy_run`)."""
    run_dir = tmp_path_factory.mktemp("finished") / "cup"
    result = run_srlab(*SMOKE_RUN, f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    return run_dir


def copy_run(run_dir, to):
    shutil.copytree(run_dir, to)
    return to


def run_in_terminal(*args: str, timeout: float = 300) -> tuple[int, list[str]]:
    """``python -m srlab ARGS`` on a pseudo-terminal, as a user at a terminal sees it: the
    exit status and the lines left on the screen (a progress bar's redraws, which end in
    ``\\r`` or move the cursor up, count once)."""
    import fcntl
    import pty
    import re
    import select
    import struct
    import termios
    import time

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, 120, 0, 0))  # rows, columns
    proc = subprocess.Popen([sys.executable, "-m", "srlab", *args], stdin=slave, stdout=slave,
                            stderr=slave, close_fds=True)
    os.close(slave)
    chunks, deadline = [], time.time() + timeout
    while time.time() < deadline:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    os.close(master)
    code = proc.wait(timeout=10)
    text = b"".join(chunks).decode(errors="replace").replace("\r\n", "\n")
    screen: list[str] = []
    for line in text.split("\n"):
        ups = len(re.findall(r"\x1b\[A", line))  # tqdm's nested bars move the cursor up
        del screen[max(0, len(screen) - ups):]
        visible = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", line).split("\r")[-1]
        screen.append(visible)
    return code, [s for s in screen if s.strip()]


def sequence_frames(demos: int = 3, steps: int = 20) -> DemoFrames:
    """Each demo a bright square sliding left to right, its velocity towards the right; frame
    ``k`` of the whole set has pixel (0, 0) = k, so a test can read which frame a goal is."""
    n = demos * steps
    images = np.full((n, 64, 64, 3), 90, np.uint8)
    for k in range(n):
        x = 8 + 2 * (k % steps)
        images[k, 26:38, x:x + 12] = (240, 200, 40)
        images[k, 0, 0] = k
    velocity = np.tile([[0.5, 0.0, 0.0, 0.0]], (n, 1)).astype(np.float32)
    grip = ((np.arange(n) % steps) >= steps // 2).astype(np.float32)
    return DemoFrames(images=images, velocity=velocity, grip=grip,
                      demo=np.repeat(np.arange(demos), steps))
