"""``trainer.devices=2 trainer.strategy=ddp_spawn``: two CPU processes (gloo) each take half of
every step's batch and average their gradients, so the fit follows the one-process fit."""

import csv

import lightning as L
import pytest
import torch
from lightning.pytorch.loggers import CSVLogger
from torch.utils.data import TensorDataset

from srlab.config import ConfigError, TrainerConfig, compose_config, validate
from srlab.learning.datamodule import SplitDataModule
from srlab.learning.train import RESUME_FILE, resumable_fit

FRAMES, FEATURES, BATCH, EPOCHS = 64, 8, 16, 3  # 4 steps an epoch, 12 in all


class Regression(L.LightningModule):
    """A linear fit by plain SGD: nothing random in a step, a loss that is a plain mean, so
    that half-batch means averaged over two processes are the whole batch's. A second layer
    serves only the frames flagged rare, as a stage's nets serve only its frames: a process
    whose share has none of them leaves it without a gradient (DDP then fails unless it looks
    for unused parameters, as resumable_fit has it do)."""

    def __init__(self):
        super().__init__()
        self.net, self.rare = torch.nn.Linear(FEATURES, 1), torch.nn.Linear(FEATURES, 1)

    def forward(self, x, rare):
        out = self.net(x)
        index = torch.nonzero(rare).flatten()
        return out.index_add(0, index, self.rare(x[index])) if len(index) else out

    def training_step(self, batch, batch_idx):
        x, y, rare = batch
        loss = torch.nn.functional.mse_loss(self(x, rare), y)
        # (sync_dist: the mean over the processes, that is over the whole batch)
        self.log("train/loss", loss, on_step=True, on_epoch=False, sync_dist=True,
                 batch_size=len(x))
        return loss

    def validation_step(self, batch, batch_idx):
        # (every process validates on all the validation frames: the same number on each)
        x, y, rare = batch
        self.log("val/loss", torch.nn.functional.mse_loss(self(x, rare), y), batch_size=len(x))

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.05)


class Epoched(TensorDataset):
    epoch = 0  # (srlab's sampler tells its dataset the epoch, for augmentation)


class Frames(SplitDataModule):
    """srlab's loaders (:class:`srlab.learning.datamodule.EpochShuffle`: a permutation keyed
    by the seed and the epoch, each process its share) over random linear data."""

    def __init__(self, batch_size: int):
        super().__init__()
        self.batch_size, self.seed = batch_size, 0
        g = torch.Generator().manual_seed(0)
        n = FRAMES + 2
        x = torch.randn(n, FEATURES, generator=g)
        y = x @ torch.randn(FEATURES, 1, generator=g) + 0.1 * torch.randn(n, 1, generator=g)
        rare = torch.arange(n) % 16 == 0  # (about one batch in two has one)
        self.train_set = Epoched(x[:FRAMES], y[:FRAMES], rare[:FRAMES])
        self.val_set = Epoched(x[FRAMES:], y[FRAMES:], rare[FRAMES:])


def _fit(run_dir, devices: int, per_device_batch: int):
    trainer_cfg = TrainerConfig(accelerator="cpu", devices=devices,
                                strategy="ddp_spawn" if devices > 1 else "auto")
    torch.manual_seed(0)
    module = Regression()
    trainer, _ = resumable_fit(EPOCHS, run_dir, module, Frames(per_device_batch),
                               CSVLogger(run_dir, name="csv"), trainer_cfg=trainer_cfg,
                               log_every_n_steps=1)
    with open(run_dir / "csv" / "version_0" / "metrics.csv") as f:
        losses = [float(row["train/loss"]) for row in csv.DictReader(f) if row["train/loss"]]
    return trainer, module, losses


def test_two_processes_follow_one_process(tmp_path):
    one, one_module, one_losses = _fit(tmp_path / "one", 1, BATCH)
    two, two_module, two_losses = _fit(tmp_path / "two", 2, BATCH // 2)
    assert len(one_losses) == len(two_losses) == EPOCHS * FRAMES // BATCH
    # Only the order of float32 sums differs (two half-batch means averaged against one mean,
    # the gradients likewise): 1.3e-7 relative at most over the 12 steps when measured. Lightning's
    # own sampler (another share of the frames each step) was off by 13% on the first step; a
    # whole batch on each process takes half the steps.
    assert two_losses == pytest.approx(one_losses, rel=1e-5)
    assert float(two.callback_metrics["val/loss"]) == \
        pytest.approx(float(one.callback_metrics["val/loss"]), rel=1e-5)
    assert one_losses[-1] < 0.5 * one_losses[0]  # (it learns: a real fit, not a constant)
    # This process gets the spawned fit's weights and its trainer's state (the epochs run).
    for a, b in zip(one_module.parameters(), two_module.parameters()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    assert one.current_epoch == two.current_epoch == EPOCHS
    assert (tmp_path / "two" / RESUME_FILE).is_file()
    assert not (tmp_path / "two" / RESUME_FILE).with_name("spawned_fit.ckpt").exists()


@pytest.mark.parametrize("overrides,message", [
    (["trainer.devices=2"], "^trainer.strategy: trainer.devices=2 needs"),
    (["trainer.strategy=ddp"], "^trainer.strategy: one of auto, ddp_spawn"),
    (["trainer.devices=0"], "^trainer.devices: must be >= 1"),
    (["trainer.accelerator=tpu"], "^trainer.accelerator:"),
    (["trainer.devices=3", "trainer.strategy=ddp_spawn"], "^trainer.devices: must divide"),
    (["trainer.devices=2", "trainer.strategy=ddp_spawn", "method=bc"],
     "^trainer.devices: method=bc trains on one device"),
])
def test_trainer_keys_are_checked_at_compose_time(overrides, message):
    with pytest.raises(ConfigError, match=message):
        validate(compose_config(overrides))


def test_one_device_is_the_default():
    assert validate(compose_config([])).trainer == TrainerConfig("auto", 1, "auto")
