"""Where the networks run: ``trainer.accelerator`` (auto: a CUDA GPU where one is present),
``trainer.precision``, and the same numbers on a GPU as on the CPU (the GPU tests are skipped
on a machine without one)."""

import lightning as L
import numpy as np
import pytest
import torch
from test_networks import FrameDataset, random_batch, square_frames

from srlab.config import ConfigError, TrainerConfig, compose_config, validate
from srlab.learning.datamodule import SplitDataModule
from srlab.learning.learner import SelfReplayModule
from srlab.learning.train import eval_device, resumable_fit

pytestmark = pytest.mark.filterwarnings("ignore:.*does not have many workers:UserWarning")
needs_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA GPU here")


class Squares(SplitDataModule):
    """srlab's loaders over bright squares (:func:`square_frames`)."""

    def __init__(self):
        super().__init__()
        rng = np.random.default_rng(0)
        self.train_set = FrameDataset(square_frames(32, rng, size=64))
        self.val_set = FrameDataset(square_frames(8, rng, size=64))
        self.batch_size, self.seed = 16, 0


def test_precision_is_checked_and_reaches_the_config():
    assert validate(compose_config([])).trainer.precision == "32-true"
    assert validate(compose_config(["trainer.precision=bf16-mixed"])).trainer.precision == "bf16-mixed"
    with pytest.raises(ConfigError, match="trainer.precision"):
        validate(compose_config(["trainer.precision=8-true"]))


def test_eval_device_follows_the_accelerator():
    assert eval_device("cpu") == torch.device("cpu")
    assert eval_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="trainer.accelerator=gpu"):
            eval_device("gpu")


def _fit(tmp_path, accelerator: str, precision: str = "32-true") -> tuple[SelfReplayModule, L.Trainer]:
    torch.manual_seed(0)
    module = SelfReplayModule(num_stages=2, keypoints=8)
    trainer, _ = resumable_fit(1, tmp_path, module, Squares(),
                               trainer_cfg=TrainerConfig(accelerator, precision=precision))
    return module, trainer


def test_a_bf16_mixed_fit_runs_on_the_cpu(tmp_path):
    module, trainer = _fit(tmp_path, "cpu", "bf16-mixed")
    assert trainer.precision == "bf16-mixed"
    assert all(torch.isfinite(p).all() for p in module.parameters())


@needs_cuda
def test_a_step_on_the_gpu_matches_the_cpu():
    torch.manual_seed(0)
    cpu = SelfReplayModule(num_stages=2, keypoints=8)
    gpu = SelfReplayModule(num_stages=2, keypoints=8)
    gpu.load_state_dict(cpu.state_dict())
    gpu = gpu.to("cuda")
    batch = random_batch(2, [0, 1, 1, 0, 1, 0])
    on_cpu = cpu.losses(batch)
    on_gpu = gpu.losses({k: v.to("cuda") for k, v in batch.items()})
    for name, value in on_cpu.items():
        assert float(on_gpu[name]) == pytest.approx(float(value), rel=1e-3, abs=1e-5), name
    images = batch["image"].numpy()
    for name, value in cpu.predict(images).items():
        np.testing.assert_allclose(gpu.predict(images)[name], value, rtol=1e-3, atol=1e-4)


@needs_cuda
def test_a_fit_on_auto_trains_on_the_gpu_from_pinned_batches(tmp_path):
    module, trainer = _fit(tmp_path, "auto")
    assert trainer.strategy.root_device.type == "cuda"
    assert trainer.train_dataloader.pin_memory
    assert all(torch.isfinite(p).all() for p in module.parameters())
