"""Build a run's task and robot backend from its validated config (``_target_`` selects)."""

from __future__ import annotations

from hydra.utils import get_class

from srlab.config import RobotConfig, TaskConfig


def make_task(cfg: TaskConfig):
    return get_class(cfg._target_)(cfg)


def make_robot(cfg: RobotConfig, task, distractors=()):
    """``distractors``: :class:`srlab.sim.perturb.DistractorShape` bodies to add (test time)."""
    if distractors:
        return get_class(cfg._target_)(cfg, task.scene_xml, distractors=distractors)
    return get_class(cfg._target_)(cfg, task.scene_xml)
