"""Relay Imitation Learning (method=ril, srlab/methods/ril.py): its config, key and paper
numbers, relay relabelling (windows, demo ends, determinism), training on a synthetic set, the
policy's replanning, and the main job end to end through the unchanged evaluation."""

import json

import lightning as L
import numpy as np
import pytest
import torch

from srlab.config import ConfigError
from srlab.evaluation.paper import paper_success
from srlab.evaluation.policy import Observation
from srlab.methods.bc_module import build_module, last_frames
from srlab.methods.method import make_method
from srlab.methods.ril import RelayImitation, RILPolicy
from srlab.methods.ril_module import RelayFrameSet, RILModule, fit, load_module

from conftest import run_srlab, sequence_frames, typed_config


def test_ril_composes_with_bcs_phases_a_key_per_number_of_demos_and_the_papers_numbers():
    cfg = typed_config("method=ril")
    method = make_method(cfg)
    assert isinstance(method, RelayImitation) and method.phases == ("demo", "collect", "train")
    assert method.key(cfg) == "ril_20" and cfg.method.replan_every == cfg.method.low_window == 30
    assert cfg.method.high_window is None
    ten = typed_config("method=ril", "method.demos=10", "task=stack")
    assert make_method(ten).key(ten) == "ril_10"
    assert paper_success("ril_20", "cup") == 0.60 and paper_success("ril_1", "push") == 0.03
    assert paper_success("ril_10", "stack") == 0.15 and paper_success("ril_30", "stack", 2) == 0.75
    assert paper_success("ril_20", "stack") == 0.38  # Table 1 stands for the full task


@pytest.mark.parametrize("override,key", [("method.replan_every=0", "method.replan_every"),
                                          ("method.low_window=0", "method.low_window"),
                                          ("method.high_window=0", "method.high_window"),
                                          ("method.demos=0", "method.demos")])
def test_a_bad_value_names_its_key(override, key):
    with pytest.raises(ConfigError, match=f"^{key}: "):
        typed_config("method=ril", override)


def test_last_frames_are_each_frames_demo_end():
    demo = np.array([0, 0, 0, 1, 2, 2])
    np.testing.assert_array_equal(last_frames(demo), [2, 2, 2, 3, 5, 5])


def test_relay_relabelling_stays_in_the_demo_and_windows_and_is_keyed_by_seed_and_epoch():
    frames = sequence_frames()
    data = RelayFrameSet(frames, np.arange(len(frames)), low_window=4, high_window=None, seed=0)
    seen_high = set()
    for i in range(len(frames)):
        sample = data[i]
        t, end = i, (i // 20) * 20 + 19
        low, high = (int(sample[k][0, 0, 0]) for k in ("low_goal", "high_goal"))
        subgoal = int(sample["subgoal"][0, 0, 0])
        assert t < low <= min(t + 4, end) or t == low == end
        assert t < high <= end or t == high == end
        assert subgoal == min(high, t + 4)
        seen_high.add(high - t)
    assert max(seen_high) > 4  # the high level's goals reach past the low level's window
    again = RelayFrameSet(frames, np.arange(len(frames)), 4, None, seed=0)
    assert [again.offsets(i) for i in range(10)] == [data.offsets(i) for i in range(10)]
    again.epoch = 1
    assert [again.offsets(i) for i in range(10)] != [data.offsets(i) for i in range(10)]
    capped = RelayFrameSet(frames, np.arange(len(frames)), 4, high_window=6, seed=0)
    assert all(1 <= capped.offsets(i)[1] <= 6 for i in range(len(frames)))


def test_ril_lowers_its_losses_on_a_synthetic_set_and_replans_every_n_steps(tmp_path):
    cfg = typed_config("method=ril", "budget=smoke", "budget.epochs=10", "budget.batch_size=16",
                       "network.hidden=[64]", "network.lr=0.003", "method.val_fraction=0.34",
                       "method.low_window=4")
    frames = sequence_frames()
    data = RelayFrameSet(frames, np.arange(len(frames)), 4, None, cfg.seed)
    batch = {k: torch.stack([data[i][k] for i in range(len(frames))]) for k in data[0]}
    L.seed_everything(cfg.seed, verbose=False)
    with torch.no_grad():
        before = build_module(cfg, RILModule).losses(batch)  # (fit's initial weights)
    facts = fit(cfg, tmp_path, frames)
    assert (tmp_path / "policy.ckpt").exists() and not (tmp_path / "checkpoints").exists()
    assert facts["epochs"] == 10 and len(facts["val_demos"]) == 1 and facts["train_frames"] == 40
    module = load_module(tmp_path)
    with torch.no_grad():
        after = module.losses(batch)
    assert after["loss"] < 0.6 * before["loss"], (before, after)
    assert after["velocity_loss"] < 0.2 * before["velocity_loss"], (before, after)
    policy = RILPolicy(module, np.asarray(module.hparams.limits), frames.images[19],
                       replan_every=3)
    proposed = []
    module.subgoal = (lambda original: lambda *a: proposed.append(1) or original(*a))(
        module.subgoal)
    policy.reset()
    for step in range(7):
        act = policy.act(Observation(wrist=frames.images[step], pose=np.zeros(4), step=step))
        assert act.stage is None and not act.replay and act.actions.shape == (1, 5)
        assert np.all(np.abs(act.actions[0, :4]) <= module.hparams.limits)
    assert len(proposed) == 3  # steps 0, 3 and 6
    policy.reset()
    policy.act(Observation(wrist=frames.images[0], pose=np.zeros(4), step=0))
    assert len(proposed) == 4


def test_the_main_job_runs_ril_end_to_end(tmp_path):
    args = ("method=ril", "method.demos=2", "budget=smoke", "logger=none", "eval.videos=0",
            f"hydra.run.dir={tmp_path}")
    result = run_srlab(*args)
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == "ril_2" and set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    assert r["training"]["train_frames"] == r["collection"]["frames"]
    assert r["effort"]["demonstrations"] == r["effort"]["resets"] == 2
    assert len(r["per_episode"]) == 2
    for episode in r["per_episode"]:
        assert episode["success"] or episode["first_failure"] is not None
    assert "| cup | ril_2 |" in result.stdout
