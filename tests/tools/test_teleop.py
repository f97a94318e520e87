"""The keyboard recorder: key presses drive the robot and make a demo the pipeline can use."""

import os
import subprocess
import sys

import numpy as np
import pytest

from srlab.demonstration.demo import Demo
from srlab.demonstration.oracle import oracle_episode, run_oracle
from srlab.seeding import demo_rng
from srlab.sim.geometry import compose, world_to_gripper, wrap_angle
from srlab.tools.teleop import Teleop


def _drive_to(teleop, goal, tolerance=0.0015):
    """Press keys as a person watching the scene would, until the TCP is at ``goal``."""
    robot = teleop.robot
    for _ in range(600):
        delta = goal - robot.pose()
        delta[3] = wrap_angle(delta[3])
        local = world_to_gripper(delta, robot.pose()[3])
        if np.abs(local[:3]).max() < tolerance and abs(local[3]) < np.radians(1):
            return
        teleop.speed = 2 if np.abs(local[:3]).max() > 0.01 else 0
        axis = int(np.argmax(np.abs(local[:3]) / tolerance)) if np.abs(local[:3]).max() >= tolerance else 3
        keys = {0: "ws", 1: "ad", 2: "rf", 3: "qe"}[axis]
        teleop.press(keys[0] if local[axis] > 0 else keys[1])
    raise AssertionError("did not get there")


def _press(teleop, key, n):
    for _ in range(n):
        teleop.press(key)


def test_keyboard_demo_of_cup_is_a_working_demo(world, tmp_path):
    """Working: every stage's bottleneck is recorded where the person marked it, the demo
    solved its scene, replaying it there solves the scene again, and Self-Replay's premise
    holds with it (true bottlenecks + its interactions solve every test configuration, as
    with the scripted operator's demo in tests/demonstration/test_oracle.py)."""
    cfg, task, robot = world("task=cup")
    teleop = Teleop(task, robot, task.sample_placement(demo_rng(0)))
    marked = []
    for j, stage in enumerate(task.stages):
        _drive_to(teleop, compose(robot.body_pose(stage.reference), stage.bottleneck_offset))
        marked.append(robot.pose())
        teleop.press("b")
        teleop.speed = 2  # 2.5 mm per step
        if j == 0:
            _press(teleop, "f", 30)
            teleop.press(" ")
            _press(teleop, ".", 12)
            _press(teleop, "r", 40)
        else:
            _press(teleop, "f", 11)
            teleop.press(" ")
            _press(teleop, ".", 10)
            _press(teleop, "r", 30)
        teleop.press("n")
    assert teleop.done and task.progress(robot) == 2
    demo = teleop.demo()
    assert demo.success and demo.num_stages == 2
    demo.save(tmp_path / "demo.npz")
    loaded = Demo.load(tmp_path / "demo.npz", task="cup", num_stages=2)
    np.testing.assert_allclose(loaded.bottleneck_poses, np.array(marked), atol=1e-9)
    assert loaded.bottleneck_images.shape == (2, 64, 64, 3)
    assert [len(a) for a in loaded.interaction_actions] == [30 + 1 + 12 + 40, 11 + 1 + 10 + 30]
    assert loaded.trajectory["phases"].tolist().count(1) == sum(len(a) for a in loaded.interaction_actions)
    replay = oracle_episode(task, robot, loaded, loaded.placement)
    assert replay["success"] and replay["physics_error"] is None, replay
    records = run_oracle(task, robot, loaded, episodes=4, eval_seed=cfg.eval.seed)
    assert all(r["success"] for r in records), records


def test_teleop_without_a_display_says_so_in_one_line_and_exits_2(tmp_path):
    pytest.importorskip("matplotlib")
    environ = {k: v for k, v in os.environ.items()
               if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    result = subprocess.run([sys.executable, "-m", "srlab.tools.teleop", "task=cup", "--out",
                             str(tmp_path / "demo.npz")], env=environ, cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srlab: error: "), result.stderr
    assert "display" in lines[0] and "DISPLAY" in lines[0]
    assert not (tmp_path / "demo.npz").exists()
