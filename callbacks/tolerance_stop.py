"""A Lightning callback: end Self-Replay's fit once its networks are precise for the task.

A task's reached tolerance (``task.reached_position``, ``task.reached_yaw_deg``) says how exactly
the gripper must arrive before the replay. Once the reaching error on validation frames near a
bottleneck is a small share of that tolerance, in millimetres and in degrees, and the stage net
names every validation frame's stage, further epochs buy a loose task like cup nothing; a tight
one (insert, 2 mm and 3 degrees) never gets there and trains for all of ``budget.epochs``.
Built from ``budget.stop_within_tolerance`` and ``budget.stop_patience`` (srlab/learning/train.py).
"""

from __future__ import annotations

import lightning as L

# Every stage named right on the validation frames (a 2-stage task may miss 1 in 100).
STAGE_ACC = 0.99


class StopWithinTolerance(L.Callback):
    """Stops the fit after ``patience`` validation epochs running on which
    ``val/near_error_mm`` <= ``share`` x ``tolerance_mm``, ``val/near_yaw_error_deg`` <=
    ``share`` x ``tolerance_deg`` and ``val/stage_acc`` >= :data:`STAGE_ACC`. An epoch without
    those metrics (no validation frame near a bottleneck) breaks the run. Its count is part of
    the resume checkpoint, so a resumed fit stops where an uninterrupted one does."""

    def __init__(self, tolerance_mm: float, tolerance_deg: float, share: float, patience: int):
        if share <= 0 or patience < 1:
            raise ValueError(f"share must be > 0 and patience >= 1, got {share}, {patience}")
        self.limits = {"val/near_error_mm": share * tolerance_mm,
                       "val/near_yaw_error_deg": share * tolerance_deg}
        self.patience = patience
        self.running = 0
        self.stopped_epoch: int | None = None

    def _within(self, metrics) -> bool:
        if any(name not in metrics for name in (*self.limits, "val/stage_acc")):
            return False
        return (all(float(metrics[name]) <= limit for name, limit in self.limits.items())
                and float(metrics["val/stage_acc"]) >= STAGE_ACC)

    def on_train_start(self, trainer, pl_module) -> None:
        # A fit resumed from the epoch that stopped it stops again before training on.
        if self.stopped_epoch is not None:
            trainer.should_stop = True

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking or self.stopped_epoch is not None:
            return
        self.running = self.running + 1 if self._within(trainer.callback_metrics) else 0
        if self.running >= self.patience:
            self.stopped_epoch = trainer.current_epoch
            trainer.should_stop = True

    def state_dict(self) -> dict:
        return {"running": self.running, "stopped_epoch": self.stopped_epoch}

    def load_state_dict(self, state_dict: dict) -> None:
        self.running = state_dict["running"]
        self.stopped_epoch = state_dict["stopped_epoch"]
