"""What every method gives the main job (:mod:`srlab.app`), and how a config names one.

A method says which of the phases ``demo``, ``collect`` and ``train`` it needs, runs the ones
it has (each returns its part of ``results.json``), and builds the policy that is evaluated.
The operator's demo is recorded for every method: the evaluation measures each stage's
alignment against it. A new method is a subclass and one YAML file under ``conf/method/``
whose ``_target_`` names it; the evaluation does not change.
"""

from __future__ import annotations

from pathlib import Path

from hydra.utils import get_class

from srlab.evaluation.policy import Policy


class Method:
    """The base of every method: a demo and nothing learnt (override what applies)."""

    phases: tuple[str, ...] = ("demo",)  # of demo, collect, train (in that order); eval follows

    def __init__(self, cfg) -> None:
        """``cfg``: the method's node of the config (a :class:`srlab.config.MethodConfig`)."""
        self.cfg = cfg

    def key(self, cfg) -> str:
        """The method's name in results.json, summaries and the paper lookup."""
        return self.cfg.name

    def collect(self, cfg, task, robot, run_dir: Path, demo) -> dict:
        raise NotImplementedError(f"{self.key(cfg)} collects nothing")

    def train(self, cfg, task, run_dir: Path, logger) -> dict:
        raise NotImplementedError(f"{self.key(cfg)} trains nothing")

    def policy(self, cfg, task, robot, run_dir: Path, demo) -> Policy:
        """The policy evaluated on ``robot`` (the evaluation's, which may hold distractors)."""
        raise NotImplementedError


def make_method(cfg) -> Method:
    """The run's method, from ``cfg.method._target_``."""
    return get_class(cfg.method._target_)(cfg.method)
