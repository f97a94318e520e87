"""The paper's appendix comparison: each stage's interaction replayed (Self-Replay) against a
policy learnt for it from demonstrations (``eval.interaction=learned``), with the same reaching
networks. A test-time switch, so one run serves both:

    python -m srlab run=<run> phase=eval eval.interaction=learned

What the paper specifies: "a policy network f_BC with 10 human demonstrations using Behavioural
Cloning, collected starting from poses sampled close to the bottleneck pose and then recording
RGB observations and actions in the end-effector frame"; "when the robot predicted that the
bottleneck had been reached, ... we then executed the interaction by predicting actions from
RGB observations o_t using the trained policy network f_BC". What is done here:

- The demonstrations. Per stage j, ``eval.interaction_demos`` of them (10), demo k in a scene
  configuration of its own (the stream ``(seed, INTERACTION_DEMOS, j, k, attempt)``): the
  scene is set up as it is when stage j begins (the stages before it done by their true
  bottleneck and replayed interaction, as the operator would set it up), the gripper put at a
  pose drawn near stage j's true bottleneck (up to ``eval.interaction_start`` = 10 mm across,
  5 mm up and 5 degrees of yaw off), and from there the scripted operator, playing the human,
  brings it onto the bottleneck and performs the stage's interaction, every control step
  recorded (wrist image, gripper-frame velocity and grip). A demo whose stage is not done at
  its end is given again in the next attempt's scene. Saved, each as soon as it is given,
  under ``interaction/stage_<j>/demos/``; an evaluation that finds them reuses them.
- f_BC. One network per stage, BC's (:class:`srlab.methods.bc_module.BCModule`: the
  ``network`` group's DSAE and MLP, ``budget.epochs`` and ``budget.batch_size``, a tenth of
  the demos held out), in ``interaction/stage_<j>/policy.ckpt``.
- At test time, when r_j fires, f_BC_j acts from the wrist image every control step for as
  many steps as stage j's demonstrations took on average; then the controller goes on to the
  next stage as after a replay.

The demonstrations are recorded on the evaluation's own robot, so the first evaluation that
asks for them must be a clean one (no distractors, the light where training had it).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from srlab.config import ConfigError
from srlab.data.npzio import read_meta, read_npz, write_npz
from srlab.demonstration.demo import file_sha256
from srlab.demonstration.operator import DemoFailed, executed_actions
from srlab.demonstration.oracle import oracle_stage
from srlab.evaluation.policy import Act, Observation
from srlab.learning.labels import velocity_limits
from srlab.learning.train import eval_device
from srlab.methods.bc import BCPolicy, demo_path, labelled_frames
from srlab.methods.bc_module import (
    BCModule, DemoDataModule, DemoFrames, build_module, fit_on_demos, load_module,
)
from srlab.seeding import INTERACTION_DEMOS, generator

log = logging.getLogger("srlab")
INTERACTION_DIR = "interaction"
VAL_FRACTION = 0.1  # of each stage's demos, held out for validation (whole demos)


def stage_dir(run_dir: Path, stage: int) -> Path:
    """Where ``stage``'s interaction demos (``demos/``, as BC's) and f_BC (``policy.ckpt``) are."""
    return Path(run_dir) / INTERACTION_DIR / f"stage_{stage}"


def give_interaction(task, robot, demo, seed: int, stage: int, k: int, start: tuple,
                     max_attempts: int) -> tuple[dict, int]:
    """Interaction demo ``k`` of ``stage`` (see the module): its arrays and the attempt."""
    for attempt in range(max_attempts):
        rng = generator(seed, INTERACTION_DEMOS, stage, k, attempt)
        robot.reset(task.sample_placement(rng))
        for before in range(stage):
            oracle_stage(robot, demo, before)
        if task.progress(robot) < stage:
            continue
        goal = demo.true_bottleneck(robot, stage)
        across, up, yaw = start
        angle, radius = rng.uniform(0, 2 * math.pi), across * math.sqrt(rng.uniform())
        begin = goal + [radius * math.cos(angle), radius * math.sin(angle),
                        rng.uniform(0, up), math.radians(rng.uniform(-yaw, yaw))]
        robot.move_to(begin)
        images, poses = [], []
        robot.move_to(goal, on_step=lambda: (images.append(robot.observe()),
                                             poses.append(robot.pose())))
        actions = executed_actions(poses + [robot.pose()], robot)
        for action in demo.interaction_actions[stage]:
            images.append(robot.observe())
            actions.append(np.asarray(action, float))
            robot.step(action)
        if task.progress(robot) > stage:
            return {"images": np.stack(images), "actions": np.stack(actions)}, attempt
    raise DemoFailed(f"eval.interaction: the operator failed interaction demo {k} of stage "
                     f"{stage} {max_attempts} times")


def record_interactions(cfg, task, robot, demo, run_dir: Path) -> list[list[dict]]:
    """Every stage's interaction demos under ``run_dir/interaction/``, each saved as soon as it
    is given and kept by later evaluations; per stage, per demo its steps and attempt."""
    e = cfg.eval
    facts = []
    for stage in range(task.num_stages):
        stage_facts = []
        for k in range(e.interaction_demos):
            path = demo_path(stage_dir(run_dir, stage), k)
            if path.exists():
                meta = read_meta(path)
            else:
                if e.distractors or e.lighting.moved:
                    raise ConfigError("eval.interaction: learned records its demonstrations "
                                      "on its first evaluation, which must be clean (no "
                                      "eval.distractors, no eval.lighting.moved)")
                arrays, attempt = give_interaction(task, robot, demo, cfg.seed, stage, k,
                                                   tuple(e.interaction_start), 3)
                meta = {"stage": stage, "demo": k, "attempt": attempt,
                        "steps": len(arrays["actions"])}
                path.parent.mkdir(parents=True, exist_ok=True)
                write_npz(path, arrays, meta)
            stage_facts.append({"steps": int(meta["steps"]), "attempt": int(meta["attempt"]),
                                "sha256": file_sha256(path)})
        facts.append(stage_facts)
    return facts


def stage_frames(run_dir: Path, stage: int, demos: int, limits: np.ndarray) -> DemoFrames:
    """Stage ``stage``'s demos as BC's frames (:func:`srlab.methods.bc.labelled_frames`)."""
    arrays = [read_npz(demo_path(stage_dir(run_dir, stage), k))[0] for k in range(demos)]
    return labelled_frames([(a["images"], a["actions"]) for a in arrays], limits)


def train_interactions(cfg, task, run_dir: Path) -> list[BCModule]:
    """f_BC per stage, trained once (``interaction/stage_<j>/policy.ckpt``) and then loaded."""
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    modules = []
    for stage in range(task.num_stages):
        where = stage_dir(run_dir, stage)
        if not (where / "policy.ckpt").exists():
            frames = stage_frames(run_dir, stage, cfg.eval.interaction_demos, limits)
            data = DemoDataModule(frames, cfg.budget.batch_size, cfg.seed, VAL_FRACTION)
            fit_on_demos(cfg, where, data, lambda: build_module(cfg), seed=cfg.seed + stage)
        modules.append(load_module(where).to(eval_device(cfg.trainer.accelerator)))
    return modules


class LearnedInteraction:
    """``controller`` (a :class:`srlab.methods.controller.StagedReplay`) with every stage's
    interaction acted by ``policies[j]`` (f_BC_j) for ``steps[j]`` control steps instead of
    replayed: the first step where r_j fires, the rest closed-loop through ``Act.follow``."""

    def __init__(self, controller, policies: list[BCPolicy], steps: list[int], facts: dict):
        self.controller, self.policies, self.steps = controller, policies, steps
        self.facts = facts  # what results.json records of the interaction

    def reset(self) -> None:
        self.controller.reset()

    def act(self, observation: Observation) -> Act:
        act = self.controller.act(observation)
        if not act.replay:
            return act
        policy, left = self.policies[act.stage], self.steps[act.stage] - 1

        def follow(seen: Observation) -> np.ndarray | None:
            nonlocal left
            if left <= 0:
                return None
            left -= 1
            return policy.act(seen).actions[0]

        return Act(policy.act(observation).actions, stage=act.stage, replay=True, done=act.done,
                   info=act.info, follow=follow)


def learned_interaction(cfg, task, robot, demo, run_dir: Path, controller) -> LearnedInteraction:
    """``controller`` with learned interactions (see the module), demos and f_BC made if
    missing."""
    facts = record_interactions(cfg, task, robot, demo, run_dir)
    policies = [BCPolicy(m, np.asarray(m.hparams.limits, float))
                for m in train_interactions(cfg, task, run_dir)]
    steps = [int(round(np.mean([d["steps"] for d in stage]))) for stage in facts]
    record = {"kind": "learned", "demos_per_stage": cfg.eval.interaction_demos,
              "steps_per_stage": steps,
              "operator_demo_s": sum(d["steps"] for s in facts for d in s) / cfg.robot.control_hz,
              "resets": sum(1 + d["attempt"] for s in facts for d in s)}
    log.info("learned interaction: %d demos per stage, %s steps each", cfg.eval.interaction_demos,
             steps)
    return LearnedInteraction(controller, policies, steps, record)
