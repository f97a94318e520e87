"""The main job: phases run on one Hydra run directory, each on what earlier phases left there.

    demo     the operator's single demonstration             -> demo.npz
    collect  Self-Replay: the robot collects its own data     -> dataset/
    train    the networks on that data                        -> policy.ckpt, figures/
    eval     the controller on unseen test configurations    -> evals/<NNN>/
    all      demo, collect, train, eval; each skipped when its output is already complete
    oracle   true bottlenecks + replay on test configurations (the premise check) -> evals/<NNN>/

Before anything is written the command is checked against the run directory: the inputs the
phases need must be there and intact, and the command must describe the run the directory
holds (:func:`check_fits_run`). So a rejected command leaves every file as it was.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
import subprocess
import time
from pathlib import Path

from hydra.utils import get_class
from omegaconf import OmegaConf
from tqdm.auto import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from srlab.config import Config, NetworkConfig, compose_config, validate
from srlab.data.dataset import TrajectoryStore
from srlab.demonstration.demo import Demo
from srlab.demonstration.operator import DemoFailed, ScriptedOperator
from srlab.demonstration.oracle import run_oracle
from srlab.evaluation.attribution import OracleParts, failure_counts
from srlab.evaluation.controller import SelfReplayController
from srlab.evaluation.evaluate import evaluate
from srlab.evaluation.paper import paper_success
from srlab.evaluation.results import (
    PendingEvaluation, RecordError, disturbance_summary, now, read_results, summarize,
    write_results,
)
from srlab.learning.labels import velocity_limits
from srlab.learning.train import POLICY_FILE, check_checkpoint, load_policy, make_logger, train
from srlab.seeding import demo_rng, seed_everything
from srlab.sim.build import make_robot, make_task
from srlab.sim.perturb import Perturbations

log = logging.getLogger("srlab")
DEMO_FILE = "demo.npz"
PHASE_ORDER = ("demo", "collect", "train", "eval")

# Config keys that only change how a trained run is evaluated: a later evaluation may set them
# differently from the run's own config (and its record says so). Every other key describes
# the run itself and must match what the run directory was made with.
TEST_TIME_KEYS = ("phase", "logger", "eval", "budget.eval_episodes", "budget.max_episode_steps",
                  "network.reached_threshold", "network.reached_agreement", "network.stage_gate",
                  "network.stage_back_steps", "network.reached_frames", "network.height",
                  "head.reached_threshold")


# Config keys that shape the collected data: a run may train on another run's data
# (``data_from``) only where all of them are the same. The networks' size may differ (like
# network.*, it shaped only which starts the active collector chose).
DATA_KEYS = ("seed", "task", "robot", "collector", "labels", "budget.trajectories_per_stage")
NOT_DATA_KEYS = ("task.keypoints",)
# What results.json says about the demo and the collection, carried over with the data.
DATA_FACTS = ("demo", "collection", "dataset_fingerprint", "dataset_size_per_stage",
              "robot_time_collecting_s")


class MissingInput(RuntimeError):
    """A phase was asked to run on a run directory that lacks an earlier phase's output."""


def method_name(cfg: Config) -> str:
    return "oracle" if cfg.phase == "oracle" else f"self_replay_{cfg.collector.name}"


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


# -- checks before anything is written -------------------------------------------------------------
def _flat(value, prefix: str = "") -> dict:
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: value}


# Classes whose modules moved into srlab's subpackages (after 6f62f1f): a run made before names
# them by their old paths, which mean the same classes.
MOVED_TARGETS = {
    "srlab.robot.MujocoGripper": "srlab.sim.robot.MujocoGripper",
    "srlab.collect.RandomCollector": "srlab.collectors.collect.RandomCollector",
    "srlab.active.ActiveCollector": "srlab.collectors.active.ActiveCollector",
    "srlab.learner.SelfReplayModule": "srlab.learning.learner.SelfReplayModule",
}


def _recorded(record: dict) -> dict:
    """A results record's config, flat, with moved classes under their present paths."""
    old = _flat(record.get("config") or {})
    return {k: MOVED_TARGETS.get(v, v) if k.endswith("_target_") else v for k, v in old.items()}


def _under(key: str, prefixes) -> bool:
    """``key`` is one of ``prefixes`` or inside one of them (``eval`` holds ``eval.seed``)."""
    return any(key == k or key.startswith(k + ".") for k in prefixes)


def _is_test_time(key: str) -> bool:
    return _under(key, TEST_TIME_KEYS)


def config_dict(cfg: Config) -> dict:
    return OmegaConf.to_container(OmegaConf.structured(cfg))


def check_fits_run(cfg: Config, record: dict, run_dir: Path) -> None:
    """Refuse a command that describes another run than the one ``run_dir`` holds: every key
    but the test-time ones (:data:`TEST_TIME_KEYS`) must have the value the run was made with.
    Keys the record lacks (added to srlab since) are not compared."""
    if not record:
        return
    if record.get("method") == "oracle" and cfg.phase != "oracle":
        raise RecordError(f"phase={cfg.phase}: {run_dir} holds an oracle check, not a "
                          "Self-Replay run; use a new hydra.run.dir")
    old = _recorded(record)
    new = _flat(config_dict(cfg))
    for group in ("task", "robot", "collector", "network", "head", "budget"):
        key = f"{group}.name"
        if key in old and key in new and old[key] != new[key]:
            raise RecordError(f"{group}={new[key]}: {run_dir} is a run of {group}={old[key]}; "
                              f"give the run's own value (run={run_dir} gives them all) or a "
                              "new hydra.run.dir")
    for key, value in new.items():
        if _is_test_time(key) or key not in old or old[key] == value:
            continue
        raise RecordError(f"{key}={value}: {run_dir} was made with {key}={old[key]}; give the "
                          f"run's own value (run={run_dir} gives them all) or a new "
                          "hydra.run.dir")


def check_inputs(cfg: Config, task, run_dir: Path, record: dict) -> None:
    """Every input the command's phases need is on disk and readable (else one line)."""
    first = "demo" if cfg.phase in ("all", "oracle") else cfg.phase
    if first in ("collect", "eval"):
        load_demo(task, run_dir)
    elif (run_dir / DEMO_FILE).exists():
        Demo.load(run_dir / DEMO_FILE, task=task.name, num_stages=task.num_stages)
    if first == "train" and "collection" not in record and cfg.data_from is None:
        raise MissingInput(f"{run_dir / 'dataset'}: no complete collection; run phase=collect "
                           "first")
    if first == "eval":
        if not (run_dir / POLICY_FILE).exists():
            raise MissingInput(f"{run_dir / POLICY_FILE}: no trained networks; run phase=train "
                               "first")
        check_checkpoint(run_dir / POLICY_FILE)
    if cfg.phase == "all" and (run_dir / POLICY_FILE).exists():
        check_checkpoint(run_dir / POLICY_FILE)


def data_source(cfg: Config, record: dict, run_dir: Path) -> tuple[Path, dict] | None:
    """The run directory ``data_from`` names and its record, if this command must bring its
    data in (a fresh run directory); one line if that run cannot lend its data to this one."""
    if cfg.data_from is None or record:
        return None  # (a run's own data_from is checked with the rest of its config)
    source = Path(cfg.data_from)
    if source == run_dir.resolve():
        raise RecordError(f"data_from={source}: that is this run's own directory")
    lent = read_results(source)
    if "collection" not in lent or not (source / DEMO_FILE).is_file():
        raise MissingInput(f"data_from={source}: no finished collection there (results.json "
                           "with a collection, and demo.npz)")
    old, new = _recorded(lent), _flat(config_dict(cfg))
    # (a group's name first: "collector=random" says more than the first key it changes)
    for key, value in sorted(new.items(), key=lambda item: not item[0].endswith(".name")):
        if _under(key, DATA_KEYS) and key not in NOT_DATA_KEYS and key in old \
                and old[key] != value:
            shown = key[:-len(".name")] if key.endswith(".name") else key
            raise RecordError(f"{shown}={value}: data_from={source} was collected with "
                              f"{shown}={old[key]}")
    return source, lent


def bring_data(cfg: Config, run_dir: Path, overrides: list[str], source: Path,
               lent: dict) -> dict:
    """Link ``source``'s demo and dataset into ``run_dir`` (hard links, copies where the file
    system has none: the files are only read) and start its results.json with them; returns
    that record."""
    for path in [source / DEMO_FILE, *sorted((source / "dataset").rglob("*"))]:
        target = run_dir / path.relative_to(source)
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
    # (disable=None: bars only on a terminal, where log lines go above the bar; a log file
    # gets the log lines alone)
    with logging_redirect_tqdm(), tqdm(desc=f"collect {task.name} ({cfg.collector.name})",
                                       unit="traj", dynamic_ncols=True, disable=None) as bar:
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
    return {"training": train(cfg, run_dir, task.num_stages, logger)}


def reached_threshold(cfg: Config) -> float:
    """r_j's firing threshold: ``network.reached_threshold``, or the head's default."""
    if cfg.network.reached_threshold is not None:
        return cfg.network.reached_threshold
    return cfg.head.reached_threshold


def make_controller(cfg: Config, policy, demo: Demo) -> SelfReplayController:
    agreement = cfg.network.reached_agreement * cfg.task.reached_position
    return SelfReplayController(
        policy, demo, velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate),
        reached_threshold(cfg), agreement or None, cfg.labels.gain_linear,
        cfg.network.stage_gate, cfg.network.reached_frames, cfg.network.height,
        cfg.network.stage_back_steps)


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
    old = _recorded(record)
    # (a key the run's record lacks was added since: the run had its default)
    defaults = {f"network.{f.name}": f.default for f in dataclasses.fields(NetworkConfig)}
    controller = {key: value for key, value in _flat(config_dict(cfg)).items()
                  if key.startswith("network.") and _is_test_time(key)
                  and old.get(key, defaults.get(key)) != value}
    return {"perturbations": perturbations, "controller": controller,
            "oracle_parts": list(cfg.eval.oracle)}


def is_clean(settings: dict) -> bool:
    p = settings["perturbations"]
    return not (p["distractors"] or p["lighting_moved"] or p["disturbance"]
                or settings["controller"] or settings["oracle_parts"])


def phase_eval(cfg: Config, task, robot, run_dir: Path, demo: Demo, logger, record: dict,
               pending: PendingEvaluation) -> dict:
    """Evaluate the trained networks; returns the evaluation's record (videos are written to
    ``pending``)."""
    policy = load_policy(cfg, run_dir)
    controller = make_controller(cfg, policy, demo)
    robot, perturbations = eval_robot(cfg, task, robot)
    if cfg.eval.oracle:
        controller = OracleParts(controller, cfg.eval.oracle, task, robot, cfg.labels,
                                 velocity_limits(cfg.robot.max_linear_speed,
                                                 cfg.robot.max_yaw_rate))
    max_steps = min(cfg.task.max_episode_steps, cfg.budget.max_episode_steps or 10**9)
    with tqdm(total=cfg.eval.episodes, desc=f"eval {task.name}", unit="episode",
              dynamic_ncols=True, disable=None) as bar:
        try:
            records = evaluate(task, robot, controller, cfg.eval.episodes, cfg.eval.seed,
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
    """What the run is, written to results.json with the first phase that completes."""
    return {"task": cfg.task.name, "method": method_name(cfg), "collector": cfg.collector.name,
            "network": cfg.network.name, "head": cfg.head.name, "seed": cfg.seed,
            "budget": cfg.budget.name, "overrides": list(overrides), "config": config_dict(cfg),
            "created": now(), "code_version": code_version()}


def phases_to_run(cfg: Config, run_dir: Path, record: dict) -> list[str]:
    """The phases the command still has to run. What is complete is never redone: the demo
    file, a finished collection, the trained networks, and (for ``phase=all``) the main
    evaluation. ``phase=eval`` and ``phase=oracle`` always make a new evaluation record."""
    if cfg.phase in ("eval", "oracle"):
        return [cfg.phase]
    done = {"demo": (run_dir / DEMO_FILE).exists(), "collect": "collection" in record,
            "train": (run_dir / POLICY_FILE).exists(), "eval": "success_rate" in record}
    wanted = PHASE_ORDER if cfg.phase == "all" else (cfg.phase,)
    return [p for p in wanted if not done[p]]


def run(cfg: Config, run_dir: Path, overrides: list[str] | None = None) -> dict:
    """Run ``cfg.phase`` in ``run_dir``; returns what was added to ``results.json`` (and the
    evaluation record, under ``"evaluation"``, if one was made).

    ``overrides``: the command line's config overrides, kept to group runs in summaries."""
    overrides = list(overrides or [])
    record = read_results(run_dir)
    task = make_task(cfg.task)
    check_fits_run(cfg, record, run_dir)
    check_inputs(cfg, task, run_dir, record)
    source = data_source(cfg, record, run_dir)
    if source is not None:
        record = bring_data(cfg, run_dir, overrides, *source)
    phases = phases_to_run(cfg, run_dir, record)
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
                part = phase_collect(cfg, task, robot, run_dir, demo)
            elif phase == "train":
                part = phase_train(cfg, task, run_dir, logger)
            else:
                demo = demo or (load_demo(task, run_dir) if phase == "eval" else
                                _oracle_demo(cfg, task, robot, run_dir, header))
                part = _evaluate(cfg, task, robot, run_dir, demo, logger,
                                 {**read_results(run_dir), **header}, phase, start, overrides)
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
              phase: str, start: float, overrides: list[str]) -> dict:
    """Run an evaluation (``eval`` or ``oracle``) and commit its record; returns the part of
    results.json it adds (empty unless it is the run's main evaluation) and, under
    ``"evaluation"``, the record's id."""
    pending = PendingEvaluation(run_dir)
    try:
        if phase == "eval":
            result = phase_eval(cfg, task, robot, run_dir, demo, logger, record, pending)
        else:
            result = phase_oracle(cfg, task, robot, demo)
        method = record.get("method", method_name(cfg))
        paper = paper_success(record.get("collector", cfg.collector.name), task.name,
                              demo.num_stages) if result["kind"] == "eval" else None
        main = (result["clean"] and "success_rate" not in record
                and (result["kind"] == "oracle") == (method == "oracle"))
        evaluation = {
            **result, "task": task.name, "method": method if result["kind"] == "eval" else "oracle",
            "run": {k: record.get(k) for k in ("task", "method", "collector", "network", "head",
                                                "seed", "budget", "overrides")},
            "eval_seed": cfg.eval.seed, "command_overrides": overrides, "main": main,
            "test_time_config": {k: v for k, v in _flat(config_dict(cfg)).items()
                                 if _is_test_time(k) and not k.startswith(("phase", "logger"))},
            "paper_success_rate": paper, "created": now(), "code_version": code_version(),
            "wall_time_s": time.perf_counter() - start}
        eval_id = pending.commit(evaluation)
    except BaseException:
        pending.discard()
        raise
    log.info("evaluation record: %s", run_dir / "evals" / eval_id)
    shown = "oracle" if result["kind"] == "oracle" else record.get("collector", cfg.collector.name)
    print_table(task.name, shown, result, paper, cfg.budget.name)
    if not main:
        return {"evaluation": eval_id}
    keep = ("episodes", "successes", "success_rate", "wilson_95", "per_episode",
            "perturbations", "eval_seed", "paper_success_rate")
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
