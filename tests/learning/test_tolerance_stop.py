"""Ending a fit once the networks are precise for the task's tolerance
(``budget.stop_within_tolerance``, callbacks/tolerance_stop.py), with a real Lightning Trainer
on a module whose validation metrics are scripted per epoch."""

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, TensorDataset

from callbacks import tolerance_stop
from callbacks.tolerance_stop import StopWithinTolerance
from conftest import SMOKE_RUN, copy_run, typed_config
from srlab.learning.train import train


class Scripted(L.LightningModule):
    """Logs ``errors[epoch]`` = (mm, degrees, stage accuracy) as its validation metrics."""

    def __init__(self, errors):
        super().__init__()
        self.errors = errors
        self.layer = torch.nn.Linear(1, 1)

    def training_step(self, batch, batch_idx):
        return self.layer(batch[0]).pow(2).mean()

    def validation_step(self, batch, batch_idx):
        mm, deg, acc = self.errors[self.current_epoch]
        self.log("val/near_error_mm", mm)
        self.log("val/near_yaw_error_deg", deg)
        self.log("val/stage_acc", acc)

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.01)

    def train_dataloader(self):
        return DataLoader(TensorDataset(torch.ones(4, 1)), batch_size=2)

    val_dataloader = train_dataloader


def _fit(errors, tmp_path, max_epochs=8, ckpt_path=None):
    # Tolerance 4 mm and 10 degrees, share 0.5: within means <= 2 mm, <= 5 degrees.
    stop = StopWithinTolerance(4.0, 10.0, share=0.5, patience=2)
    trainer = L.Trainer(max_epochs=max_epochs, callbacks=[stop], logger=False,
                        default_root_dir=str(tmp_path), enable_progress_bar=False,
                        enable_model_summary=False, num_sanity_val_steps=0,
                        enable_checkpointing=False)
    trainer.fit(Scripted(errors), ckpt_path=ckpt_path)
    return trainer, stop


GOOD, FAR, TURNED, MISNAMED = (1.5, 4.0, 1.0), (3.0, 4.0, 1.0), (1.5, 6.0, 1.0), (1.5, 4.0, 0.9)


def test_the_fit_stops_after_patience_epochs_within_the_tolerance(tmp_path):
    # Each bad epoch breaks the run: millimetres, degrees, stage accuracy in turn.
    errors = [GOOD, FAR, GOOD, TURNED, GOOD, MISNAMED, GOOD, GOOD] + [GOOD] * 4
    trainer, stop = _fit(errors, tmp_path, max_epochs=12)
    assert stop.stopped_epoch == 7 and trainer.current_epoch == 8


def test_a_fit_never_within_runs_every_epoch(tmp_path):
    trainer, stop = _fit([GOOD, FAR] * 3, tmp_path, max_epochs=6)
    assert stop.stopped_epoch is None and trainer.current_epoch == 6


def test_a_fit_resumed_after_the_stop_trains_no_further(tmp_path):
    errors = [FAR, GOOD, GOOD] + [GOOD] * 5
    trainer, stop = _fit(errors, tmp_path)
    assert stop.stopped_epoch == 2
    path = tmp_path / "stopped.ckpt"
    trainer.save_checkpoint(path)
    resumed, stop = _fit(errors, tmp_path, ckpt_path=str(path))
    assert stop.stopped_epoch == 2 and resumed.current_epoch == 3


@pytest.mark.parametrize("share, patience", [(0.0, 2), (0.5, 0)])
def test_a_share_or_patience_out_of_range_is_refused(share, patience):
    with pytest.raises(ValueError, match="share must be"):
        StopWithinTolerance(4.0, 10.0, share, patience)


def test_results_record_the_epochs_run_and_where_the_fit_stopped(finished_run, tmp_path,
                                                                 monkeypatch):
    # A task forgiving a metre and 180 degrees, and any stage accuracy: the first validation
    # epoch is within, and the fit of 4 epochs ends after it.
    monkeypatch.setattr(tolerance_stop, "STAGE_ACC", 0.0)
    run_dir = copy_run(finished_run, tmp_path / "run")
    cfg = typed_config(*SMOKE_RUN, "budget.epochs=4", "budget.stop_within_tolerance=1",
                       "budget.stop_patience=1", "task.reached_position=1.0",
                       "task.reached_yaw_deg=180")
    facts = train(cfg, run_dir, num_stages=2)
    assert facts["stopped_within_tolerance"] == 0 and facts["epochs"] == 1
    assert facts["kept"] == {"epoch": 0, "rule": "last"}
    assert (run_dir / "policy.ckpt").is_file() and not (run_dir / "checkpoints").exists()


def test_a_fit_stopped_early_still_gets_the_keypoint_picture_of_its_last_epoch(tmp_path):
    from callbacks.keypoints import KeypointFigure

    class Recording(KeypointFigure):
        def _draw(self, trainer, pl_module, epoch):
            self._drawn = epoch
            self.drawn.append(epoch)

    pictures = Recording(tmp_path, every_n_epochs=5)
    pictures.drawn = []
    stop = StopWithinTolerance(4.0, 10.0, share=0.5, patience=2)
    trainer = L.Trainer(max_epochs=12, callbacks=[stop, pictures], logger=False,
                        default_root_dir=str(tmp_path), enable_progress_bar=False,
                        enable_model_summary=False, num_sanity_val_steps=0,
                        enable_checkpointing=False)
    trainer.fit(Scripted([FAR, GOOD, GOOD, GOOD] + [GOOD] * 8))
    assert stop.stopped_epoch == 2 and pictures.drawn == [0, 2]
