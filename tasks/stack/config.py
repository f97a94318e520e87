"""The stack task's own config schema, ``base_stack`` (conf/task/stack.yaml starts from it):
how many of its stages a run uses. Every ``tasks/<name>/config.py`` with a ``SCHEMA`` is
registered as ``base_<name>`` (srlab.config.compose)."""

from __future__ import annotations

from dataclasses import dataclass

from srlab.config.base import require
from srlab.config.task import TaskConfig


@dataclass
class StackTaskConfig(TaskConfig):
    """Stacking: 1 stage grasps cube A, 2 also place it on the pad, 4 also stack B on A."""

    stages: int = 4

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.stages in (1, 2, 4), "task.stages", f"must be 1, 2 or 4, got {self.stages}")


SCHEMA = StackTaskConfig
