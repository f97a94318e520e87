"""Behavioural cloning, the Self-Replay paper's BC-N baseline, as a method (``method=bc``).

collect  the scripted operator (playing the human) demonstrates the whole task
         ``method.demos`` times, demo k in a scene configuration of its own, drawn from the
         stream ``(seed, BC_DEMOS, 0, k, attempt)`` (:func:`srlab.seeding.bc_demo_rng`): apart
         from the run's own demo configuration and from every test set   -> demos/demo_<k>.npz
train    one network, wrist image -> action, on every frame of the demos -> policy.ckpt
eval     every control step the network's output is executed, for the task's step limit

What the paper specifies: demonstrations of the whole multi-stage task from N different
initial configurations of the scene, "recording RGB observations and actions in the
end-effector frame in the form {(o_0, a_0), ..., (o_T, a_T)}"; "a policy network f_BC
trained with supervised learning on these demonstrations to map f_BC(o_t) -> a_t"; "the same
network architecture we use as our bottleneck reaching network"; 1 and 20 demos for Table 1,
which gives BC-20 (cup 30, fork 25, stack 12, cut 7, insert 8, push 25, pan 28, hammer 42 %;
of one demo the text says only that every baseline fails). (Its 10-demo BC of the
learned-interaction comparison starts near the bottleneck: another setting.)

Where it leaves choices open, what is done here:

- The demos. The scripted operator's, as the run's own demo (:mod:`srlab.demonstration`):
  each stage's reach at the robot's limits, then the interaction; every control step recorded
  (``traj_images``, ``traj_actions``). A demo the operator fails (the task's predicate false at
  its end) is set up again in the configuration of the next attempt, at most
  ``method.max_attempts`` times; each attempt counts as a reset. The run's ``demo.npz`` is
  still made (the evaluation measures alignments against its bottlenecks) but is not one of
  BC's demos: BC-N trains on N demos, none of them the run's own.
- The action. (vx, vy, vz, vyaw) in the gripper frame as fractions of the robot's limits
  (``labels.velocity_limits``, the units of Self-Replay's reaching labels), clipped to
  [-1, 1] (a reach step's executed velocity can exceed the limit by a rounding), through a
  tanh as the reaching nets' output; the grip (0 open, 1 closed) as a logit. Losses: MSE on
  the velocity, BCE on the grip, plus the DSAE's reconstruction loss, unweighted sums as
  Self-Replay's losses are.
- The network. One DSAE (K = ``task.keypoints``) and an MLP head, the ``network`` group's
  encoder, hidden layers and optimiser (``lr``, ``lr_schedule``, ``weight_decay``,
  ``recon_weight``); no augmentation (the paper names none for BC; the ``network`` group's
  augmentation keys are Self-Replay's). ``budget.epochs`` and ``budget.batch_size``;
  ``method.val_fraction`` of the demos (whole demos) held out for validation; the last
  epoch's weights kept.
- The policy. Every control step, from the wrist image alone (no pose, no stage, no replay),
  the velocity scaled back by the limits the checkpoint was trained with; grip closes where
  its probability exceeds 0.5. BC has no notion of being done: an episode runs to the task's
  step limit and is judged there, by the same evaluation as every method.
"""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from srlab.demonstration.demo import Demo, DemoFileError, file_sha256
from srlab.demonstration.operator import DemoFailed, ScriptedOperator
from srlab.evaluation.policy import Act, Observation
from srlab.learning.labels import velocity_limits
from srlab.learning.train import eval_device
from srlab.methods.bc_module import DemoFrames, fit, load_module
from srlab.methods.method import Method
from srlab.seeding import bc_demo_rng

log = logging.getLogger("srlab")
DEMOS_DIR = "demos"


def demo_path(run_dir: Path, k: int) -> Path:
    return Path(run_dir) / DEMOS_DIR / f"demo_{k:03d}.npz"


def demo_placement(task, seed: int, k: int, attempt: int) -> dict:
    """The scene configuration of demo ``k``'s ``attempt``."""
    return task.sample_placement(bc_demo_rng(seed, k, attempt))


def same_placement(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.allclose(a[k], b[k], rtol=0, atol=1e-12) for k in a)


def saved_attempt(task, seed: int, k: int, demo: Demo, max_attempts: int, path: Path) -> int:
    """Which attempt of demo ``k`` the saved ``demo`` is; a file of another seed, task or
    index is refused."""
    for attempt in range(max_attempts):
        if same_placement(demo.placement, demo_placement(task, seed, k, attempt)):
            return attempt
    raise DemoFileError(f"{path}: not demo {k} of seed {seed} (its scene configuration is "
                        "none of that demo's attempts)")


def give_demo(task, robot, seed: int, k: int, max_attempts: int) -> tuple[Demo, int]:
    """The operator's demo ``k`` and the attempt that succeeded."""
    for attempt in range(max_attempts):
        demo = ScriptedOperator(task, robot).demonstrate(demo_placement(task, seed, k, attempt),
                                                         seed=seed)
        if demo.success:
            return demo, attempt
        log.info("BC demo %d, attempt %d: the operator's demo failed; a new configuration", k,
                 attempt)
    raise DemoFailed(f"method.max_attempts: the operator failed demo {k} of '{task.name}' "
                     f"(seed {seed}) {max_attempts} times")


def record_demos(task, robot, seed: int, n: int, max_attempts: int, run_dir: Path,
                 progress_bar=None) -> list[dict]:
    """Demos 0..n-1 under ``run_dir/demos/``, each saved (atomically) as soon as it is given;
    a demo already there is kept as it is, so a rerun after a crash gives only the missing
    ones. Returns per demo its file, sha256, steps and attempt."""
    facts = []
    for k in range(n):
        path = demo_path(run_dir, k)
        if path.exists():
            demo = Demo.load(path, task=task.name, num_stages=task.num_stages)
            attempt = saved_attempt(task, seed, k, demo, max_attempts, path)
            digest = file_sha256(path)
        else:
            demo, attempt = give_demo(task, robot, seed, k, max_attempts)
            path.parent.mkdir(parents=True, exist_ok=True)
            digest = demo.save(path)
        facts.append({"file": str(path.relative_to(run_dir)), "sha256": digest,
                      "steps": int(len(demo.trajectory["actions"])), "attempt": attempt})
        if progress_bar is not None:
            progress_bar.update(1)
    return facts


def labelled_frames(demos: list[tuple[np.ndarray, np.ndarray]], limits: np.ndarray) -> DemoFrames:
    """Demos as (images (T, H, W, 3), actions (T, 5)) -> their frames with labels
    (:class:`srlab.methods.bc_module.DemoFrames`): the velocity as fractions of ``limits``
    (m/s x3, rad/s) clipped to [-1, 1], the grip closed where the action's is over 0.5."""
    actions = np.concatenate([a for _, a in demos])
    return DemoFrames(images=np.concatenate([i for i, _ in demos]),
                      velocity=np.clip(actions[:, :4] / limits, -1, 1).astype(np.float32),
                      grip=(actions[:, 4] > 0.5).astype(np.float32),
                      demo=np.concatenate([np.full(len(a), k, dtype=np.int64)
                                           for k, (_, a) in enumerate(demos)]))


def demo_frames(task, run_dir: Path, n: int, limits: np.ndarray) -> DemoFrames:
    """Every frame of demos 0..n-1 with its labels (:func:`labelled_frames`)."""
    trajectories = [Demo.load(demo_path(run_dir, k), task=task.name,
                              num_stages=task.num_stages).trajectory for k in range(n)]
    return labelled_frames([(t["images"], t["actions"]) for t in trajectories], limits)


def network_act(velocity: np.ndarray, grip_prob: float, limits: np.ndarray) -> Act:
    """One control step of a policy network: its [-1, 1] velocity (4,) scaled by ``limits``
    (m/s x3, rad/s), the grip closed where its probability exceeds 0.5."""
    velocity = np.clip(velocity, -1, 1) * limits
    return Act(np.append(velocity, float(grip_prob > 0.5)), stage=None,
               info={"grip_prob": float(grip_prob)})


class BCPolicy:
    """The trained network's output executed every control step (see the module);
    ``limits`` (m/s x3, rad/s) scale its [-1, 1] velocity."""

    def __init__(self, module, limits: np.ndarray):
        self.module, self.limits = module, np.asarray(limits, float)

    def reset(self) -> None:
        """Nothing to forget: BC decides from the frame alone."""

    def act(self, observation: Observation) -> Act:
        out = self.module.predict(observation.wrist)
        return network_act(out["velocity"][0], float(out["grip_prob"][0]), self.limits)


class BehaviouralCloning(Method):
    """BC-N (see the module): N demos, one network, its output executed. A method on the same
    demos with other networks (RIL, LMP) sets ``fit`` (frames -> training facts) and
    ``load_module`` to its own and gives its policy."""

    fit = staticmethod(fit)
    load_module = staticmethod(load_module)

    def key(self, cfg) -> str:
        """``bc_<N>``, so that BC-1 and BC-20 are told apart in summaries and the paper lookup."""
        return f"{self.cfg.name}_{self.cfg.demos}"

    def collect(self, cfg, task, robot, run_dir: Path, demo) -> dict:
        n = self.cfg.demos
        with tqdm(total=n, desc=f"demos {task.name} (bc)", unit="demo", dynamic_ncols=True,
                  disable=None) as bar:
            demos = record_demos(task, robot, cfg.seed, n, self.cfg.max_attempts, run_dir, bar)
        fingerprint = hashlib.sha256("".join(d["sha256"] for d in demos).encode()).hexdigest()
        steps = [d["steps"] for d in demos]
        log.info("%d operator demos, %d frames; fingerprint %s", n, sum(steps), fingerprint[:12])
        return {"collection": {"demos": n, "frames": sum(steps), "demo_steps": steps,
                               "failed_attempts": sum(d["attempt"] for d in demos),
                               "files": demos, "fingerprint": fingerprint},
                "dataset_fingerprint": fingerprint, "robot_time_collecting_s": 0.0}

    def train(self, cfg, task, run_dir: Path, logger) -> dict:
        limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
        frames = demo_frames(task, run_dir, self.cfg.demos, limits)
        return {"training": self.fit(cfg, run_dir, frames, logger)}

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> BCPolicy:
        module = self.load_module(run_dir).to(eval_device(cfg.trainer.accelerator))
        return BCPolicy(module, np.asarray(module.hparams.limits, float))

    def effort(self, cfg, record: dict) -> dict:
        """N demonstrations and their seconds at the control rate, a reset per demo (and per
        failed attempt), no exploration, no robot collection; the frames trained on."""
        collection = record.get("collection", {})
        steps = sum(collection.get("demo_steps", []))
        return {**super().effort(cfg, record), "demonstrations": self.cfg.demos,
                "operator_demo_s": steps / cfg.robot.control_hz,
                "resets": self.cfg.demos + int(collection.get("failed_attempts", 0))}
