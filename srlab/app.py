"""The main job: phases run on one Hydra run directory, each on what earlier phases left there.

    demo     the operator's single demonstration             -> demo.npz
    collect  Self-Replay: the robot collects its own data     -> dataset/
    train    the networks on that data                        -> checkpoints/, policy.ckpt
    eval     the controller on unseen test configurations    -> results.json, videos/
    all      demo, collect, train, eval; each skipped when its output is already complete
    oracle   true bottlenecks + replay on test configurations (the premise check)
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from hydra.utils import get_class
from omegaconf import OmegaConf
from tqdm.auto import tqdm

from srlab.build import make_robot, make_task
from srlab.config import Config, compose_config, validate
from srlab.controller import SelfReplayController
from srlab.dataset import TrajectoryStore
from srlab.demo import Demo
from srlab.evaluate import evaluate
from srlab.labels import velocity_limits
from srlab.operator import DemoFailed, ScriptedOperator
from srlab.oracle import run_oracle
from srlab.paper import paper_success
from srlab.perturb import Perturbations
from srlab.results import summarize, write_results
from srlab.seeding import demo_rng, seed_everything
from srlab.train import POLICY_FILE, load_policy, make_logger, train

log = logging.getLogger("srlab")
DEMO_FILE = "demo.npz"


class MissingInput(RuntimeError):
    """A phase was asked to run on a run directory that lacks an earlier phase's output."""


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


def load_demo(task, run_dir: Path) -> Demo:
    path = run_dir / DEMO_FILE
    if not path.exists():
        raise MissingInput(f"{path}: no demo in this run directory; run phase=demo first")
    return Demo.load(path, task=task.name, num_stages=task.num_stages)


def load_trained_run(run_dir: Path, overrides: list[str]):
    """(cfg, task, robot, demo, policy) of a trained run directory, its config composed from
    the run's ``overrides``: what the analysis scripts under ``bench/`` start from."""
    cfg = validate(compose_config(list(overrides)))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = load_demo(task, Path(run_dir))
    return cfg, task, robot, demo, load_policy(cfg, Path(run_dir))


def phase_collect(cfg: Config, task, robot, run_dir: Path, demo: Demo) -> dict:
    store = TrajectoryStore(run_dir / "dataset")
    collector = get_class(cfg.collector._target_).from_config(cfg, task, robot, demo, store)
    with tqdm(desc=f"collect {task.name}", unit="traj", dynamic_ncols=True) as bar:
        summary = collector.run(progress_bar=bar)
    frames = sum(s["frames"] for s in summary["sizes"].values())
    log.info("collected %d frames in %.0f s of robot time; fingerprint %s", frames,
             summary["robot_time_s"], summary["fingerprint"][:12])
    return {"collection": {**summary, "frames": frames, "collector": cfg.collector.name,
                           "trajectories_per_stage": cfg.budget.trajectories_per_stage},
            "dataset_fingerprint": summary["fingerprint"],
            "dataset_size_per_stage": {j: s["frames"] for j, s in summary["sizes"].items()},
            "robot_time_collecting_s": summary["robot_time_s"]}


def phase_train(cfg: Config, task, run_dir: Path, logger) -> dict:
    if not (run_dir / "dataset").is_dir():
        raise MissingInput(f"{run_dir / 'dataset'}: no dataset; run phase=collect first")
    return {"training": train(cfg, run_dir, task.num_stages, logger)}


def make_controller(cfg: Config, policy, demo: Demo) -> SelfReplayController:
    agreement = cfg.network.reached_agreement * cfg.task.reached_position
    return SelfReplayController(
        policy, demo, velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate),
        cfg.network.reached_threshold, agreement or None, cfg.labels.gain_linear,
        cfg.network.stage_gate)


def eval_robot(cfg: Config, task, robot):
    """The evaluation's robot and perturbations: ``robot`` itself when the eval config has
    none, else a separate one whose scene holds the distractors (closed by the caller)."""
    e = cfg.eval
    if not (e.distractors or e.lighting.moved or e.disturbance):
        return robot, None
    robot = make_robot(cfg.robot, task, distractors=Perturbations.shapes_for(e))
    return robot, Perturbations(e, task, robot)


def phase_eval(cfg: Config, task, robot, run_dir: Path, demo: Demo, logger) -> dict:
    if not (run_dir / POLICY_FILE).exists():
        raise MissingInput(f"{run_dir / POLICY_FILE}: no trained networks; run phase=train first")
    policy = load_policy(cfg, run_dir)
    controller = make_controller(cfg, policy, demo)
    robot, perturbations = eval_robot(cfg, task, robot)
    with tqdm(total=cfg.eval.episodes, desc=f"eval {task.name}", unit="ep",
              dynamic_ncols=True) as bar:
        max_steps = min(cfg.task.max_episode_steps, cfg.budget.max_episode_steps or 10**9)
        try:
            records = evaluate(task, robot, controller, cfg.eval.episodes, cfg.eval.seed,
                               max_steps, run_dir / "videos", cfg.eval.videos, bar, perturbations)
        finally:
            if perturbations is not None:
                robot.close()
    summary = summarize(records)
    paper = paper_success(cfg.collector.name, task.name)
    if logger is not None:
        logger.log_metrics({"eval/success_rate": summary["success_rate"],
                            "eval/mean_stages_completed":
                                sum(r["stages_completed"] for r in records) / len(records)})
    print_table(task.name, cfg.collector.name, summary, paper)
    e = cfg.eval
    perturbed = {"distractors": e.distractors, "lighting_moved": e.lighting.moved,
                 "disturbance": e.disturbance}
    if e.disturbance:
        disturbed = [r for r in records if r.get("disturbance")]
        perturbed["disturbed_episodes"] = len(disturbed)
        perturbed["recovered"] = sum(r["success"] for r in disturbed)
    return {**summary, "per_episode": records, "paper_success_rate": paper,
            "perturbations": perturbed}


def print_table(task: str, method: str, summary: dict, paper: float | None) -> None:
    low, high = summary["wilson_95"]
    paper_text = "-" if paper is None else f"{paper:.2f}"
    print(f"\n| task | method | episodes | success | 95% CI | paper |\n|---|---|---:|---:|---|---:|\n"
          f"| {task} | {method} | {summary['episodes']} | {summary['success_rate']:.2f} | "
          f"[{low:.2f}, {high:.2f}] | {paper_text} |\n")


def phase_oracle(cfg: Config, task, robot, run_dir: Path) -> dict:
    demo = load_or_record_demo(cfg, task, robot, run_dir)
    records = run_oracle(task, robot, demo, cfg.eval.episodes, cfg.eval.seed)
    summary = summarize(records)
    log.info("oracle on %s: %d/%d = %.2f", task.name, summary["successes"], summary["episodes"],
             summary["success_rate"])
    return {"oracle": {**summary, "per_episode": records}, **summary}


def run(cfg: Config, run_dir: Path, overrides: list[str] | None = None) -> dict:
    """Run ``cfg.phase`` in ``run_dir``; returns what was added to ``results.json``.

    ``overrides``: the command line's config overrides, kept to group runs in summaries."""
    run_dir.mkdir(parents=True, exist_ok=True)
    seed_everything(cfg.seed)
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    method = "oracle" if cfg.phase == "oracle" else f"self_replay_{cfg.collector.name}"
    write_results(run_dir, {
        "task": task.name, "method": method, "collector": cfg.collector.name,
        "network": cfg.network.name, "head": cfg.head.name, "seed": cfg.seed, "eval_seed": cfg.eval.seed,
        "budget": cfg.budget.name, "overrides": list(overrides or []), "config": OmegaConf.to_container(OmegaConf.structured(cfg))})
    logger = make_logger(cfg, run_dir) if cfg.phase in ("all", "train", "eval") else None
    phases = ["demo", "collect", "train", "eval"] if cfg.phase == "all" else [cfg.phase]
    out: dict = {}
    try:
        for phase in phases:
            start = time.perf_counter()
            if phase == "demo":
                if cfg.phase == "demo" or not (run_dir / DEMO_FILE).exists():
                    record_demo(cfg, task, robot, run_dir)
                part = {}
            elif phase == "collect":
                demo = load_demo(task, run_dir)
                part = phase_collect(cfg, task, robot, run_dir, demo)
            elif phase == "train":
                if cfg.phase == "all" and (run_dir / POLICY_FILE).exists():
                    continue
                part = phase_train(cfg, task, run_dir, logger)
            elif phase == "eval":
                part = phase_eval(cfg, task, robot, run_dir, load_demo(task, run_dir), logger)
            else:
                part = phase_oracle(cfg, task, robot, run_dir)
            part["wall_time_s"] = {**_previous_wall(run_dir), phase: time.perf_counter() - start}
            write_results(run_dir, part)
            out.update(part)
    finally:
        robot.close()
        if logger is not None and hasattr(logger, "finalize"):
            logger.finalize("success")
        if logger is not None and cfg.logger.name == "wandb":
            import wandb

            wandb.finish()
    return out


def _previous_wall(run_dir: Path) -> dict:
    path = run_dir / "results.json"
    return json.loads(path.read_text()).get("wall_time_s", {}) if path.exists() else {}
