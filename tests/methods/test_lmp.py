"""Latent Motor Plans (method=lmp, srlab/methods/lmp.py): its config, key and paper numbers,
the training windows (demo ends, stride, determinism), training on a synthetic set, the
policy's replanning, and the main job end to end through the unchanged evaluation."""

import json

import lightning as L
import numpy as np
import pytest
import torch

from srlab.config import ConfigError
from srlab.evaluation.paper import paper_success
from srlab.evaluation.policy import Observation
from srlab.methods.bc_module import build_module
from srlab.methods.lmp import LatentMotorPlans, LMPPolicy
from srlab.methods.lmp_module import LMPModule, WindowDataModule, WindowSet, fit, load_module
from srlab.methods.method import make_method

from conftest import run_srlab, sequence_frames, typed_config


def test_lmp_composes_with_bcs_phases_a_key_per_number_of_demos_and_the_papers_numbers():
    cfg = typed_config("method=lmp")
    method = make_method(cfg)
    assert isinstance(method, LatentMotorPlans) and method.phases == ("demo", "collect", "train")
    assert method.key(cfg) == "lmp_20" and cfg.method.window == 32 and cfg.method.stride == 4
    one = typed_config("method=lmp", "method.demos=1")
    assert make_method(one).key(one) == "lmp_1"
    assert paper_success("lmp_20", "cup") == 0.62 and paper_success("lmp_1", "cup") == 0.03
    assert paper_success("lmp_20", "hammer") == 0.53


@pytest.mark.parametrize("override,key", [("method.window=30", "method.window"),
                                          ("method.stride=0", "method.stride"),
                                          ("method.latent=0", "method.latent"),
                                          ("method.beta=-1", "method.beta")])
def test_a_bad_value_names_its_key(override, key):
    with pytest.raises(ConfigError, match=f"^{key}: "):
        typed_config("method=lmp", override)


def test_windows_stay_in_their_demo_read_every_stride_steps_and_are_keyed_by_seed_and_epoch():
    frames = sequence_frames()
    windows = WindowSet(frames, np.array([0, 2]), window=8, stride=2, seed=0)
    assert len(windows) == 20  # every second frame of demos 0 and 2
    for i in range(len(windows)):
        item = windows[i]
        read = item["images"][:, 0, 0, 0].numpy().astype(int)
        goal = int(item["goal"][0, 0, 0])
        demo_end = (read[0] // 20) * 20 + 19
        assert read[0] // 20 in (0, 2) and len(read) == 4
        assert np.all(read <= demo_end) and np.all(np.diff(read) >= 0)
        assert np.all(np.diff(read)[read[1:] < demo_end] == 2)
        assert goal == min(read[0] + 8, demo_end)
    again = WindowSet(frames, np.array([0, 2]), 8, 2, seed=0)
    assert [again.steps(i)[1] for i in range(20)] == [windows.steps(i)[1] for i in range(20)]
    again.epoch = 3
    assert [again.steps(i)[1] for i in range(20)] != [windows.steps(i)[1] for i in range(20)]
    data = WindowDataModule(frames, batch_size=16, seed=0, val_fraction=0.34, window=8, stride=2)
    assert data.batch_size == 4 and len(data.val_demos) == 1  # 4 windows of 4 read frames


def test_lmp_lowers_its_losses_on_a_synthetic_set_and_replans_every_window(tmp_path):
    cfg = typed_config("method=lmp", "budget=smoke", "budget.epochs=12", "budget.batch_size=16",
                       "network.hidden=[64]", "network.lr=0.003", "method.val_fraction=0.34",
                       "method.window=8", "method.stride=2")
    frames = sequence_frames()
    windows = WindowSet(frames, np.arange(3), 8, 2, cfg.seed)
    batch = {k: torch.stack([windows[i][k] for i in range(len(windows))]) for k in windows[0]}
    L.seed_everything(cfg.seed, verbose=False)
    initial = build_module(cfg, LMPModule, latent=16, beta=0.01)  # (fit's initial weights)
    torch.manual_seed(0)
    with torch.no_grad():
        before = initial.losses(batch)
    facts = fit(cfg, tmp_path, frames)
    assert (tmp_path / "policy.ckpt").exists() and not (tmp_path / "checkpoints").exists()
    assert facts["epochs"] == 12 and len(facts["val_demos"]) == 1
    assert facts["train_frames"] == 40 and facts["train_windows"] == 20 and facts["val_frames"] == 20
    module = load_module(tmp_path)
    assert module.hparams.latent == 16 and module.hparams.beta == 0.01
    torch.manual_seed(0)
    with torch.no_grad():
        after = module.losses(batch)
    assert after["loss"] < 0.6 * before["loss"], (before, after)
    assert after["velocity_loss"] < 0.2 * before["velocity_loss"], (before, after)
    policy = LMPPolicy(module, np.asarray(module.hparams.limits), frames.images[19],
                       replan_every=3)
    plans = []
    module.prior = (lambda original: lambda *a: plans.append(1) or original(*a))(module.prior)
    policy.reset()
    outputs = []
    for step in range(7):
        act = policy.act(Observation(wrist=frames.images[step], pose=np.zeros(4), step=step))
        assert act.stage is None and not act.replay and act.actions.shape == (1, 5)
        assert np.all(np.abs(act.actions[0, :4]) <= module.hparams.limits)
        outputs.append(act.actions)
    assert len(plans) == 3  # steps 0, 3 and 6
    policy.reset()
    again = [policy.act(Observation(wrist=frames.images[s], pose=np.zeros(4), step=s)).actions
             for s in range(7)]
    np.testing.assert_array_equal(np.concatenate(again), np.concatenate(outputs))


def test_the_main_job_runs_lmp_end_to_end(tmp_path):
    args = ("method=lmp", "method.demos=2", "budget=smoke", "logger=none", "eval.videos=0",
            f"hydra.run.dir={tmp_path}")
    result = run_srlab(*args)
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == "lmp_2" and set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    assert r["effort"]["demonstrations"] == r["effort"]["resets"] == 2
    assert r["training"]["train_frames"] == r["effort"]["datapoints"] == r["collection"]["frames"]
    assert len(r["per_episode"]) == 2
    for episode in r["per_episode"]:
        assert episode["success"] or episode["first_failure"] is not None
    assert "| cup | lmp_2 |" in result.stdout
