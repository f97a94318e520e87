"""The main job: phases run on one Hydra run directory, each on what earlier phases left there.

    demo    the operator's single demonstration        -> demo.npz
    oracle  true bottlenecks + replay on test configs  -> results.json
    collect, train, eval  (Self-Replay; see the README for what exists yet)
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from omegaconf import OmegaConf

from srlab.build import make_robot, make_task
from srlab.config import Config
from srlab.demo import Demo, file_sha256
from srlab.oracle import run_oracle
from srlab.operator import DemoFailed, ScriptedOperator
from srlab.results import summarize, write_results
from srlab.seeding import demo_rng, seed_everything

log = logging.getLogger("srlab")
DEMO_FILE = "demo.npz"


class PhaseUnavailable(RuntimeError):
    """A phase that this version of srlab does not provide yet."""


def record_demo(cfg: Config, task, robot, run_dir: Path) -> Demo:
    """The operator's demo in the demo configuration, saved to ``run_dir/demo.npz``."""
    placement = task.sample_placement(demo_rng(cfg.seed))
    demo = ScriptedOperator(task, robot).demonstrate(placement, seed=cfg.seed)
    if not demo.success:
        raise DemoFailed(f"the operator's demo of '{task.name}' (seed {cfg.seed}) did not succeed")
    digest = demo.save(run_dir / DEMO_FILE)
    write_results(run_dir, {"demo": {
        "file": DEMO_FILE, "sha256": digest, "steps": int(len(demo.trajectory["actions"])),
        "bottleneck_poses": demo.bottleneck_poses, "placement": demo.placement,
        "interaction_steps": [len(a) for a in demo.interaction_actions]}})
    log.info("demo: %d stages, %d steps, sha256 %s", demo.num_stages,
             len(demo.trajectory["actions"]), digest[:12])
    return demo


def load_or_record_demo(cfg: Config, task, robot, run_dir: Path) -> Demo:
    path = run_dir / DEMO_FILE
    if path.exists():
        return Demo.load(path, task=task.name, num_stages=task.num_stages)
    return record_demo(cfg, task, robot, run_dir)


def phase_oracle(cfg: Config, task, robot, run_dir: Path) -> dict:
    demo = load_or_record_demo(cfg, task, robot, run_dir)
    records = run_oracle(task, robot, demo, cfg.eval.episodes, cfg.eval.seed)
    summary = summarize(records)
    log.info("oracle on %s: %d/%d = %.2f", task.name, summary["successes"], summary["episodes"],
             summary["success_rate"])
    return {"oracle": {**summary, "per_episode": records}, **summary, "method": "oracle"}


def run(cfg: Config, run_dir: Path) -> dict:
    """Run ``cfg.phase`` in ``run_dir``; returns what was written to ``results.json``."""
    run_dir.mkdir(parents=True, exist_ok=True)
    seed_everything(cfg.seed)
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    start = time.perf_counter()
    common = {"task": task.name, "seed": cfg.seed, "eval_seed": cfg.eval.seed,
              "phase": cfg.phase, "config": OmegaConf.to_container(OmegaConf.structured(cfg))}
    try:
        if cfg.phase == "demo":
            record_demo(cfg, task, robot, run_dir)
            out = {}
        elif cfg.phase == "oracle":
            out = phase_oracle(cfg, task, robot, run_dir)
        else:
            raise PhaseUnavailable(
                f"phase={cfg.phase}: Self-Replay collection, training and evaluation are not "
                "in this version yet; available phases: demo, oracle")
    finally:
        robot.close()
    wall = {"wall_time_s": {cfg.phase: time.perf_counter() - start}}
    write_results(run_dir, {**common, **out, **wall})
    return out
