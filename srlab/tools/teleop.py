"""Keyboard teleoperation: a person gives the one demonstration, as in the paper.

    python -m srlab.tools.teleop task=cup [seed=0] [--out demo.npz]

A window shows the overview camera and the wrist camera. Every key press is one control step
(hold a key to repeat):

    w / s    forward / back (gripper +x / -x, up / down in the wrist image)
    a / d    left / right (gripper +y / -y)
    r / f    up / down             q / e   turn left / right (yaw)
    space    close / open the gripper      .   stay still one step
    + / -    faster / slower (a fraction of the backend's speed limits)
    b        here is this stage's bottleneck: the interaction starts (recorded for replay)
    n        this stage's interaction is done: on to the next stage
    escape   quit without saving

The scene is placed from ``seed`` exactly as the scripted operator's would be. When the last
stage's interaction is done the demo is written in the scripted operator's format (versioned
npz); put it in a run directory as ``demo.npz`` and run the other phases there
(``python -m srlab phase=collect hydra.run.dir=<dir>``, then ``train`` and ``eval``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from srlab.demonstration.operator import DemoRecorder

# matplotlib's backends that only write files. Without a display matplotlib falls back to one
# of them (agg), and plt.show() then returns at once with nothing shown.
_FILE_BACKENDS = ("agg", "cairo", "pdf", "pgf", "ps", "svg", "template")

# Key -> direction (v_x, v_y, v_z, v_yaw) as fractions of the limits.
MOVES = {
    "w": (1, 0, 0, 0), "s": (-1, 0, 0, 0), "a": (0, 1, 0, 0), "d": (0, -1, 0, 0),
    "r": (0, 0, 1, 0), "f": (0, 0, -1, 0), "q": (0, 0, 0, 1), "e": (0, 0, 0, -1),
    ".": (0, 0, 0, 0),
}
SPEEDS = (0.1, 0.25, 0.5, 1.0)


class Teleop:
    """The key-to-robot logic, without any window: :meth:`press` one key at a time."""

    def __init__(self, task, robot, placement, seed: int = 0):
        self.task, self.robot, self.seed = task, robot, seed
        self.recorder = DemoRecorder(task, robot, placement)
        self.limits = np.array([robot.cfg.max_linear_speed] * 3 + [robot.cfg.max_yaw_rate])
        self.speed = 2  # index into SPEEDS
        self.grip = 0.0
        self.interacting = False

    @property
    def done(self) -> bool:
        return not self.interacting and self.recorder.stage == self.task.num_stages

    def press(self, key: str) -> str:
        """Apply one key; returns a status line."""
        if self.done:
            return self.status("all stages demonstrated")
        if key in MOVES or key == " ":
            if key == " ":
                self.grip = 1.0 - self.grip
                velocity = np.zeros(4)
            else:
                velocity = np.asarray(MOVES[key], float) * SPEEDS[self.speed] * self.limits
            action = np.append(velocity, self.grip)
            if self.interacting:
                self.recorder.step_interaction(action)
            else:
                self.recorder.record(0, action)
                self.robot.step(action)
            return self.status()
        if key in "+=":
            self.speed = min(self.speed + 1, len(SPEEDS) - 1)
        elif key == "-":
            self.speed = max(self.speed - 1, 0)
        elif key == "b" and not self.interacting:
            self.recorder.mark_bottleneck()
            self.interacting = True
            return self.status("bottleneck marked; demonstrate the interaction, then n")
        elif key == "n" and self.interacting:
            self.interacting = False
            return self.status("stage done" if not self.done else "all stages demonstrated")
        return self.status()

    def status(self, note: str = "") -> str:
        x, y, z, yaw = self.robot.pose()
        stage = min(self.recorder.stage, self.task.num_stages) - (1 if self.interacting else 0)
        mode = "interaction" if self.interacting else "reach"
        text = (f"stage {stage + 1 if not self.done else self.task.num_stages}/"
                f"{self.task.num_stages} {mode} | speed {SPEEDS[self.speed]:.2f} | grip "
                f"{'closed' if self.grip else 'open'} | tcp ({x:+.3f}, {y:+.3f}, {z:.3f}) m, "
                f"yaw {np.degrees(yaw):+.0f} deg | progress {self.task.progress(self.robot)}")
        return f"{text} | {note}" if note else text

    def demo(self):
        return self.recorder.finish(self.seed)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("demo.npz"))
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args(argv)
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        raise SystemExit("srlab: error: the teleop window needs matplotlib: "
                         "pip install matplotlib") from None
    backend = plt.get_backend()
    if backend.lower() in _FILE_BACKENDS:
        print(f"srlab: error: no display for the teleop window (matplotlib backend "
              f"'{backend}'); run it where a display is, or set DISPLAY", file=sys.stderr)
        raise SystemExit(2)
    from srlab.sim.build import make_robot, make_task
    from srlab.config import compose_config, validate
    from srlab.seeding import demo_rng

    cfg = validate(compose_config(args.overrides))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    teleop = Teleop(task, robot, task.sample_placement(demo_rng(cfg.seed)), cfg.seed)
    for key in ("s", "q", "a", "d", "f", "e"):  # keys matplotlib would otherwise take
        for name in [k for k in plt.rcParams if k.startswith("keymap.")]:
            plt.rcParams[name] = [v for v in plt.rcParams[name] if v != key]
    fig, (overview_ax, wrist_ax) = plt.subplots(1, 2, figsize=(10, 4.5))
    overview = overview_ax.imshow(robot.render())
    wrist = wrist_ax.imshow(robot.observe(), interpolation="nearest")
    for ax in (overview_ax, wrist_ax):
        ax.axis("off")
    title = fig.suptitle(teleop.status(), fontsize=8)

    def on_key(event) -> None:
        if event.key == "escape":
            plt.close(fig)
            raise SystemExit("srlab: teleop: quit without saving")
        title.set_text(teleop.press(" " if event.key == " " else (event.key or "")))
        overview.set_data(robot.render())
        wrist.set_data(robot.observe())
        fig.canvas.draw_idle()
        if teleop.done:
            demo = teleop.demo()
            digest = demo.save(args.out)
            print(f"{args.out}: {task.num_stages} stages, success {demo.success}, sha256 {digest[:12]}")
            plt.close(fig)

    fig.canvas.mpl_connect("key_press_event", on_key)
    plt.show()


if __name__ == "__main__":
    main(sys.argv[1:])
