"""network.warm_start: the final fit's reach and reached nets start from the active
collector's last-round networks of their stage; the stage net from its own initialisation."""

import pytest
import torch

from srlab.config.base import ConfigError
from srlab.data.dataset import DatasetError, active_networks
from srlab.learning.train import build_module, warm_start

from conftest import typed_config


def _rounds_networks(cfg, dataset, stages):
    """One-stage modules as the active collector saves them, one per stage, each its own draw."""
    dataset.mkdir(parents=True, exist_ok=True)
    saved = []
    for j in range(stages):
        torch.manual_seed(100 + j)
        state = build_module(cfg, num_stages=1).state_dict()
        torch.save(state, active_networks(dataset, j))
        saved.append(state)
    return saved


def test_each_stage_starts_from_its_own_rounds_networks(tmp_path):
    cfg = typed_config("budget=smoke")
    saved = _rounds_networks(cfg, tmp_path / "dataset", 2)
    torch.manual_seed(0)
    module = build_module(cfg, num_stages=2)
    stage_before = {k: v.clone() for k, v in module.state_dict().items() if ".stage." in k}
    warm_start(module, tmp_path / "dataset")
    state = module.state_dict()
    for j in range(2):
        for key, value in saved[j].items():
            target = key.replace(".reach_0.", f".reach_{j}.").replace(".reached_0.", f".reached_{j}.")
            torch.testing.assert_close(state[target], value, rtol=0, atol=0)
    # The two stages got different weights, and the stage net kept its own.
    assert not torch.equal(state["heads.reach_0.net.0.weight"], state["heads.reach_1.net.0.weight"])
    for key, value in stage_before.items():
        assert torch.equal(state[key], value)


def test_a_missing_or_different_network_is_named(tmp_path):
    cfg = typed_config("budget=smoke")
    _rounds_networks(cfg, tmp_path / "dataset", 1)
    with pytest.raises(DatasetError, match="active_stage_1.pt: missing"):
        warm_start(build_module(cfg, num_stages=2), tmp_path / "dataset")
    other = typed_config("budget=smoke", "task.keypoints=4")
    _rounds_networks(other, tmp_path / "other", 2)
    with pytest.raises(DatasetError, match="does not fit this run's networks"):
        warm_start(build_module(cfg, num_stages=2), tmp_path / "other")


def test_warm_start_needs_the_active_collector_and_per_net_encoders():
    with pytest.raises(ConfigError, match="network.warm_start"):
        typed_config("budget=smoke", "collector=random", "network.warm_start=true")
    with pytest.raises(ConfigError, match="network.warm_start: needs per-net encoders"):
        typed_config("budget=smoke", "network=dsae_shared", "network.warm_start=true")
