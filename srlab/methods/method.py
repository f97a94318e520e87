"""What every method gives the main job (:mod:`srlab.app`), and how a config names one.

Every method gets the operator's demo (the evaluation measures each stage's alignment against
it) and builds the policy that is evaluated. A method that collects or trains defines
``collect(cfg, task, robot, run_dir, demo)`` or ``train(cfg, task, run_dir, logger)`` (each
returns its part of ``results.json``); its phases follow from which of the two it defines. A
new method is a subclass and one YAML file under ``conf/method/`` whose ``_target_`` names it;
the evaluation does not change.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

from hydra.utils import get_class

from srlab.evaluation.policy import Policy


class Method(ABC):
    """The base of every method: a demo, and a policy."""

    # True where the collect phase is the robot's own Self-Replay collection, which another
    # run can lend (``data_from``); a method that collects something else (BC's demos) or
    # nothing says False, and ``data_from`` is refused for it.
    lends_collection: bool = False
    # True where ``eval.interaction=learned`` can put a learnt policy in place of the replayed
    # interactions (srlab/methods/learned_interaction.py); False: refused for it.
    learns_interaction: bool = False

    def __init__(self, cfg) -> None:
        """``cfg``: the method's node of the config (a :class:`srlab.config.MethodConfig`)."""
        self.cfg = cfg

    @property
    def phases(self) -> tuple[str, ...]:
        """Of demo, collect, train (in that order) the ones this method runs; eval follows."""
        return ("demo", *(p for p in ("collect", "train") if callable(getattr(self, p, None))))

    def key(self, cfg) -> str:
        """The method's name in results.json, summaries and the paper lookup."""
        return self.cfg.name

    def effort(self, cfg, record: dict) -> dict:
        """What the run cost a person and the robot, for the paper's time- and sample-efficiency
        plots, from ``record`` (the run's results.json so far): the operator's demonstrations
        and their seconds at the control rate, the scenes a person set up (``resets``),
        seconds a person watched over exploration, the robot's own seconds collecting, and
        the datapoints trained on. A method with more demos or its own data overrides it."""
        steps = record.get("demo", {}).get("steps", 0)
        return {"demonstrations": 1, "operator_demo_s": steps / cfg.robot.control_hz,
                "resets": 1, "supervised_exploration_s": 0.0,
                "robot_collection_s": float(record.get("robot_time_collecting_s", 0.0)),
                "datapoints": int(record.get("training", {}).get("train_frames", 0))}

    @abstractmethod
    def policy(self, cfg, task, robot, run_dir: Path, demo) -> Policy:
        """The policy evaluated on ``robot`` (the evaluation's, which may hold distractors)."""


def make_method(cfg) -> Method:
    """The run's method, from ``cfg.method._target_``."""
    return get_class(cfg.method._target_)(cfg.method)
