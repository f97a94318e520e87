"""The main job: phases run on one Hydra run directory, each on what earlier phases left there.

    demo     the operator's single demonstration             -> demo.npz
    collect  Self-Replay: the robot collects its own data     -> dataset/
    train    the networks on that data                        -> policy.ckpt, figures/
    eval     the controller on unseen test configurations    -> evals/<NNN>/
    all      demo, collect, train, eval; each skipped when its output is already complete
    oracle   true bottlenecks + replay on test configurations (the premise check) -> evals/<NNN>/

Before anything is written the command is checked against the run directory
(:mod:`srlab.run_dir`), so a rejected command leaves every file as it was.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
import subprocess
import time
from pathlib import Path

from tqdm.auto import tqdm

from srlab.config import (
    Config, ConfigError, NetworkConfig, compose_config, config_dict, validate,
)
from srlab.config.test_time import TEST_TIME_BEFORE, flat, is_test_time
from srlab.data.dataset import MAPPED_DIR
from srlab.demonstration.demo import Demo
from srlab.demonstration.operator import DemoFailed, ScriptedOperator
from srlab.demonstration.oracle import run_oracle
from srlab.evaluation.attribution import failure_counts
from srlab.evaluation.evaluate import evaluate
from srlab.evaluation.paper import paper_success
from srlab.evaluation.summary import method_label
from srlab.evaluation.results import (
    PendingEvaluation, disturbance_summary, now, read_results, summarize, write_results,
)
from srlab.learning.train import POLICY_FILE, load_policy, make_logger
from srlab.methods.method import Method, make_method
from srlab.run_dir import (
    DATA_FACTS, DEMO_FILE, check_fits_run, check_inputs, data_source, load_demo,
    recorded_config,
)
from srlab.seeding import demo_rng, seed_everything
from srlab.sim.build import make_robot, make_task
from srlab.sim.perturb import Perturbations
from srlab.sim.world import world_fingerprint

log = logging.getLogger("srlab")
PHASE_ORDER = ("demo", "collect", "train", "eval")

def method_name(cfg: Config) -> str:
    return "oracle" if cfg.phase == "oracle" else make_method(cfg).key(cfg)


def code_version() -> str:
    """The srlab checkout's commit (with ``-dirty`` for local changes), else the version."""
    from srlab import __version__
    from srlab.config import REPO_ROOT

    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), "describe", "--always", "--dirty"],
                             capture_output=True, text=True, timeout=5)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return __version__


def bring_data(cfg: Config, run_dir: Path, overrides: list[str], source: Path,
               lent: dict) -> dict:
    """Link ``source``'s demo and dataset into ``run_dir`` (hard links, copies where the file
    system has none: the files are only read) and start its results.json with them; returns
    that record."""
    for path in [source / DEMO_FILE, *sorted((source / "dataset").rglob("*"))]:
        target = run_dir / path.relative_to(source)
        if MAPPED_DIR in target.parts:  # (a copy of the trajectories, remade when used)
            continue
        if path.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(path, target)
        except OSError:
            shutil.copy2(path, target)
    log.info("data from %s: demo and %d collected frames", source,
             lent["collection"].get("frames", 0))
    write_results(run_dir, {**run_header(cfg, overrides), "data_from": str(source),
                            **{k: lent[k] for k in DATA_FACTS if k in lent}})
    return read_results(run_dir)


# -- phases -------------------------------------------------------------------------------------------
def record_demo(cfg: Config, task, robot, run_dir: Path) -> tuple[Demo, dict]:
    """The operator's demo in the demo configuration, saved to ``run_dir/demo.npz``; returns
    it and its part of results.json."""
    placement = task.sample_placement(demo_rng(cfg.seed))
    demo = ScriptedOperator(task, robot).demonstrate(placement, seed=cfg.seed)
    if not demo.success:
        raise DemoFailed(f"the operator's demo of '{task.name}' (seed {cfg.seed}) did not succeed")
    digest = demo.save(run_dir / DEMO_FILE)
    log.info("demo: %d stages, %d steps, sha256 %s", demo.num_stages,
             len(demo.trajectory["actions"]), digest[:12])
    return demo, {"demo": {
        "file": DEMO_FILE, "sha256": digest, "steps": int(len(demo.trajectory["actions"])),
        "bottleneck_poses": demo.bottleneck_poses, "placement": demo.placement,
        "interaction_steps": [len(a) for a in demo.interaction_actions]}}


def load_trained_run(run_dir: Path, overrides: list[str]):
    """(cfg, task, robot, demo, policy) of a trained run directory, its config composed from
    the run's ``overrides``: what the analysis scripts under ``bench/`` start from."""
    cfg = validate(compose_config(list(overrides)))
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = load_demo(task, Path(run_dir))
    return cfg, task, robot, demo, load_policy(cfg, Path(run_dir))


def eval_robot(cfg: Config, task, robot):
    """The evaluation's robot and perturbations: ``robot`` itself when the eval config has
    none, else a separate one whose scene holds the distractors (closed by the caller)."""
    e = cfg.eval
    if not (e.distractors or e.lighting.moved or e.disturbance):
        return robot, None
    robot = make_robot(cfg.robot, task, distractors=Perturbations.shapes_for(e))
    return robot, Perturbations(e, task, robot)


def eval_settings(cfg: Config, record: dict) -> dict:
    """What this evaluation varies: its perturbations, and the controller settings where they
    differ from the run's own config (an ablation at test time)."""
    e = cfg.eval
    perturbations = {"distractors": e.distractors, "lighting_moved": e.lighting.moved,
                     "disturbance": e.disturbance}
    old = recorded_config(record)
    # (a key the run's record lacks was added since: the run had its default)
    defaults = {**{f"network.{f.name}": f.default for f in dataclasses.fields(NetworkConfig)},
                **TEST_TIME_BEFORE}
    controller = {key: value for key, value in flat(config_dict(cfg)).items()
                  if key.startswith("network.") and is_test_time(key)
                  and old.get(key, defaults.get(key)) != value}
    return {"perturbations": perturbations, "controller": controller,
            "oracle_parts": list(cfg.eval.oracle), "interaction": cfg.eval.interaction}


def is_clean(settings: dict) -> bool:
    p = settings["perturbations"]
    return not (p["distractors"] or p["lighting_moved"] or p["disturbance"]
                or settings["controller"] or settings["oracle_parts"]
                or settings["interaction"] != "replay")


def phase_eval(cfg: Config, task, robot, run_dir: Path, demo: Demo, logger, record: dict,
               pending: PendingEvaluation, method: Method) -> dict:
    """Evaluate ``method``'s policy; returns the evaluation's record (videos are written to
    ``pending``)."""
    robot, perturbations = eval_robot(cfg, task, robot)
    policy = method.policy(cfg, task, robot, run_dir, demo)
    max_steps = min(cfg.task.max_episode_steps, cfg.budget.max_episode_steps or 10**9)
    with tqdm(total=cfg.eval.episodes, desc=f"eval {task.name}", unit="episode",
              dynamic_ncols=True, disable=None) as bar:
        try:
            records = evaluate(task, robot, policy, demo, cfg.eval.episodes, cfg.eval.seed,
                               max_steps, pending.video_dir, cfg.eval.videos, bar, perturbations)
        finally:
            if perturbations is not None:
                robot.close()
    summary = summarize(records)
    if logger is not None:
        logger.log_metrics({"eval/success_rate": summary["success_rate"],
                            "eval/mean_stages_completed":
                                sum(r["stages_completed"] for r in records) / len(records)})
    settings = eval_settings(cfg, record)
    perturbed = dict(settings["perturbations"])
    if cfg.eval.disturbance:
        perturbed.update(disturbance_summary(records))
    return {**summary, "kind": "eval", "per_episode": records, "perturbations": perturbed,
            "controller": settings["controller"], "oracle_parts": settings["oracle_parts"],
            "interaction": getattr(policy, "facts", {"kind": settings["interaction"]}),
            "clean": is_clean(settings), "max_episode_steps": max_steps,
            "first_failures": failure_counts(records)}


def phase_oracle(cfg: Config, task, robot, demo: Demo) -> dict:
    records = run_oracle(task, robot, demo, cfg.eval.episodes, cfg.eval.seed)
    summary = summarize(records)
    log.info("oracle on %s: %d/%d = %.2f", task.name, summary["successes"], summary["episodes"],
             summary["success_rate"])
    return {**summary, "kind": "oracle", "per_episode": records, "clean": True,
            "perturbations": {"distractors": 0, "lighting_moved": False, "disturbance": False},
            "controller": {}}


def print_table(task: str, method: str, summary: dict, paper: float | None, budget: str) -> None:
    low, high = summary["wilson_95"]
    smoke = budget == "smoke"
    paper_text = "-" if paper is None or smoke else f"{paper:.2f}"
    print(f"\n| task | method | episodes | success | 95% CI | paper |\n|---|---|---:|---:|---|---:|\n"
          f"| {task} | {method} | {summary['episodes']} | {summary['success_rate']:.2f} | "
          f"[{low:.2f}, {high:.2f}] | {paper_text} |\n")
    if smoke:
        print("budget=smoke: a test that the pipeline runs, not a measurement; use the default "
              "or paper budget for numbers.\n")


# -- the command ------------------------------------------------------------------------------------
def run_header(cfg: Config, overrides: list[str]) -> dict:
    """What the run is, written to results.json with the first phase that completes; ``world``
    is the fingerprint of the task's scene files (:mod:`srlab.sim.world`)."""
    return {"task": cfg.task.name, "method": method_name(cfg), "collector": cfg.collector.name,
            "network": cfg.network.name, "head": cfg.head.name, "seed": cfg.seed,
            "budget": cfg.budget.name, "overrides": list(overrides), "config": config_dict(cfg),
            "created": now(), "code_version": code_version(), "versions": library_versions(),
            "world": world_fingerprint(cfg.task.name)}


def library_versions() -> dict:
    """The versions of what shapes the numbers (MuJoCo's physics and rendering above all), so
    that runs made under different installs can be told apart."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("mujoco", "torch", "lightning", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def method_phases(cfg: Config, method: Method) -> tuple[str, ...]:
    """The phases of the run's method, eval last; refuses a ``phase`` the method lacks."""
    has = (*method.phases, "eval")
    if cfg.phase not in ("all", "oracle", *has):
        raise ConfigError(f"phase: method {method.key(cfg)} has no {cfg.phase} phase "
                          f"(it has {', '.join(has)})")
    return has


def phases_to_run(cfg: Config, run_dir: Path, record: dict, has: tuple[str, ...]) -> list[str]:
    """The phases the command still has to run. What is complete is never redone: the demo
    file, a finished collection, the trained networks, and (for ``phase=all``) the main
    evaluation. ``phase=eval`` and ``phase=oracle`` always make a new evaluation record.
    ``has``: the method's phases (:func:`method_phases`)."""
    if cfg.phase in ("eval", "oracle"):
        return [cfg.phase]
    done = {"demo": (run_dir / DEMO_FILE).exists(), "collect": "collection" in record,
            "train": (run_dir / POLICY_FILE).exists(), "eval": "success_rate" in record}
    wanted = [p for p in PHASE_ORDER if p in has] if cfg.phase == "all" else (cfg.phase,)
    return [p for p in wanted if not done[p]]


def run(cfg: Config, run_dir: Path, overrides: list[str] | None = None) -> dict:
    """Run ``cfg.phase`` in ``run_dir``; returns what was added to ``results.json`` (and the
    evaluation record, under ``"evaluation"``, if one was made).

    ``overrides``: the command line's config overrides, kept to group runs in summaries."""
    overrides = list(overrides or [])
    record = read_results(run_dir)
    task = make_task(cfg.task)
    method = make_method(cfg)
    has = method_phases(cfg, method)
    if cfg.data_from is not None and not method.lends_collection:
        raise ConfigError(f"data_from: method {method.key(cfg)} does not train on a Self-Replay "
                          "collection; data_from lends one to method=self_replay only")
    if cfg.eval.interaction != "replay" and not method.learns_interaction:
        raise ConfigError(f"eval.interaction: method {method.key(cfg)} has no interaction "
                          "to learn; eval.interaction=learned is for method=self_replay")
    check_fits_run(cfg, record, run_dir)
    check_inputs(cfg, task, run_dir, record, trains="train" in has)
    source = data_source(cfg, record, run_dir)
    if source is not None:
        record = bring_data(cfg, run_dir, overrides, *source)
    phases = phases_to_run(cfg, run_dir, record, has)
    if not phases:
        print(f"{run_dir}: phase {cfg.phase} is complete, nothing to do; a new evaluation: "
              f"python -m srlab run={run_dir} phase=eval [eval.<key>=<value> ...]")
        return {}
    seed_everything(cfg.seed)
    robot = make_robot(cfg.robot, task)
    header = {} if record else run_header(cfg, overrides)
    logger = make_logger(cfg, run_dir) if {"train", "eval"} & set(phases) else None
    out: dict = {}
    try:
        demo = None
        for phase in phases:
            start = time.perf_counter()
            part: dict = {}
            if phase == "demo":
                demo, part = record_demo(cfg, task, robot, run_dir)
            elif phase == "collect":
                demo = demo or load_demo(task, run_dir)
                part = method.collect(cfg, task, robot, run_dir, demo)
            elif phase == "train":
                part = method.train(cfg, task, run_dir, logger)
            else:
                demo = demo or (load_demo(task, run_dir) if phase == "eval" else
                                _oracle_demo(cfg, task, robot, run_dir, header))
                part = _evaluate(cfg, task, robot, run_dir, demo, logger,
                                 {**read_results(run_dir), **header}, phase, start, overrides,
                                 method)
                out["evaluation"] = part.pop("evaluation")
            if part:
                part["wall_time_s"] = {**read_results(run_dir).get("wall_time_s", {}),
                                       phase: time.perf_counter() - start}
                write_results(run_dir, {**header, **part})
                header = {}
                out.update(part)
    finally:
        robot.close()
        if logger is not None:
            finish_logger(cfg, logger)
    return out


def _oracle_demo(cfg: Config, task, robot, run_dir: Path, header: dict) -> Demo:
    if (run_dir / DEMO_FILE).exists():
        return load_demo(task, run_dir)
    demo, part = record_demo(cfg, task, robot, run_dir)
    header.update(part)
    return demo


def _evaluate(cfg: Config, task, robot, run_dir: Path, demo: Demo, logger, record: dict,
              phase: str, start: float, overrides: list[str], method: Method) -> dict:
    """Run an evaluation (``eval`` or ``oracle``) and commit its record; returns the part of
    results.json it adds (empty unless it is the run's main evaluation) and, under
    ``"evaluation"``, the record's id."""
    pending = PendingEvaluation(run_dir)
    try:
        if phase == "eval":
            result = phase_eval(cfg, task, robot, run_dir, demo, logger, record, pending, method)
        else:
            result = phase_oracle(cfg, task, robot, demo)
        key = record.get("method", method_name(cfg))
        paper = paper_success(key, task.name, demo.num_stages) \
            if result["kind"] == "eval" else None
        main = (result["clean"] and "success_rate" not in record
                and (result["kind"] == "oracle") == (key == "oracle"))
        evaluation = {
            **result, "task": task.name, "method": key if result["kind"] == "eval" else "oracle",
            "run": {k: record.get(k) for k in ("task", "method", "collector", "network", "head",
                                                "seed", "budget", "overrides")},
            "eval_seed": cfg.eval.seed, "command_overrides": overrides, "main": main,
            "test_time_config": {k: v for k, v in flat(config_dict(cfg)).items()
                                 if is_test_time(k) and not k.startswith(("phase", "logger"))},
            "paper_success_rate": paper, "created": now(), "code_version": code_version(),
            "world": world_fingerprint(task.name),
            "effort": method.effort(cfg, record) if result["kind"] == "eval" else None,
            "wall_time_s": time.perf_counter() - start}
        eval_id = pending.commit(evaluation)
    except BaseException:
        pending.discard()
        raise
    log.info("evaluation record: %s", run_dir / "evals" / eval_id)
    shown = "oracle" if result["kind"] == "oracle" else method_label(key)
    print_table(task.name, shown, result, paper, cfg.budget.name)
    if not main:
        return {"evaluation": eval_id}
    keep = ("episodes", "successes", "success_rate", "wilson_95", "per_episode",
            "perturbations", "eval_seed", "paper_success_rate", "effort")
    part = {k: evaluation[k] for k in keep}
    if phase == "oracle":
        part["oracle"] = {k: evaluation[k] for k in ("episodes", "successes", "success_rate",
                                                      "wilson_95", "per_episode")}
    return {**part, "main_evaluation": eval_id, "evaluation": eval_id}


def finish_logger(cfg: Config, logger) -> None:
    if hasattr(logger, "finalize"):
        logger.finalize("success")
    if cfg.logger.name == "wandb":
        import wandb

        if wandb.run is not None:
            print(f"metrics: offline wandb run {wandb.run.dir.rsplit('/files', 1)[0]} "
                  "(upload with wandb sync <that folder>)")
            wandb.finish()
        wandb.teardown()  # (the run's own wandb service ends with it: make_logger)
