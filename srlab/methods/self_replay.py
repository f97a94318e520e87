"""Self-Replay (the paper): the robot's own data from the ``collector`` group, the DSAE
networks of the ``network`` and ``head`` groups, and at test time the controller of
:mod:`srlab.methods.controller` (with ``eval.oracle``, parts of it replaced by ground truth)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from hydra.utils import get_class
from tqdm.auto import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from srlab.data.dataset import TrajectoryStore
from srlab.learning.labels import velocity_limits
from srlab.learning.train import load_policy, train
from srlab.methods.controller import SelfReplayController, expected_yaws
from srlab.methods.learned_interaction import learned_interaction
from srlab.methods.method import Method
from srlab.methods.oracle_parts import OracleParts

log = logging.getLogger("srlab")


def reached_threshold(cfg) -> float:
    """r_j's firing threshold: ``network.reached_threshold``, or the head's default."""
    if cfg.network.reached_threshold is not None:
        return cfg.network.reached_threshold
    return cfg.head.reached_threshold


def trained_scalings(cfg, networks) -> tuple[np.ndarray, float]:
    """(limits, linear gain): the action limits that scale the networks' [-1, 1] output and the
    proportional gain of their labels, as the networks were trained (their checkpoint's
    hyperparameters); the config's for networks that do not record them."""
    hparams = getattr(networks, "hparams", None) or {}
    if "limits" in hparams and "gains" in hparams:
        return np.asarray(hparams["limits"], float), float(hparams["gains"][0])
    return (velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate),
            float(cfg.labels.gain_linear))


def make_controller(cfg, networks, demo, yaw_centres=None) -> SelfReplayController:
    """The test-time controller of trained ``networks`` (a loaded policy module);
    ``yaw_centres``: the yaw prior's (:func:`expected_yaws`), None: no prior."""
    agreement = cfg.network.reached_agreement * cfg.task.reached_position
    limits, gain_linear = trained_scalings(cfg, networks)
    prior = cfg.network.yaw_prior.split("+")
    return SelfReplayController(
        networks, demo, limits, reached_threshold(cfg), agreement or None, gain_linear,
        cfg.network.stage_gate, cfg.network.reached_frames, cfg.network.height,
        cfg.network.stage_back_steps, yaw_centres,
        "turn_first" in prior, np.radians(cfg.network.yaw_prior_within_deg), "half_turn" in prior,
        cfg.network.replay_agree, cfg.network.grasp_check_mm / 1000)


class SelfReplay(Method):
    lends_collection = True
    learns_interaction = True

    def key(self, cfg) -> str:
        return f"{self.cfg.name}_{cfg.collector.name}"

    def collect(self, cfg, task, robot, run_dir: Path, demo) -> dict:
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

    def train(self, cfg, task, run_dir: Path, logger) -> dict:
        return {"training": train(cfg, run_dir, task.num_stages, logger)}

    def policy(self, cfg, task, robot, run_dir: Path, demo):
        centres = expected_yaws(task, demo) if cfg.network.yaw_prior != "none" else None
        controller = make_controller(cfg, load_policy(cfg, run_dir), demo, centres)
        if cfg.eval.oracle:
            limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
            controller = OracleParts(controller, cfg.eval.oracle, task, robot, cfg.labels, limits)
        if cfg.eval.interaction == "learned":
            controller = learned_interaction(cfg, task, robot, demo, run_dir, controller)
        return controller
