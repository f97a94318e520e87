"""DDPG from demonstrations (method=ddpgfd, srlab/methods/ddpgfd.py): its config, key and paper
numbers, n-step returns and the replay's frames, the Q-filtered BC loss, the demo buffer, the
same weights from the same seed and after a resumed exploration, and the main job end to end
through the unchanged evaluation with its effort record."""

import csv
import json

import lightning as L
import numpy as np
import pytest
import torch

from srlab.config import ConfigError
from srlab.evaluation.paper import paper_success
from srlab.evaluation.policy import Observation
from srlab.learning.train import POLICY_FILE, RESUME_FILE
from srlab.methods.ddpgfd import DEMO_BUFFER, DDPGfD, DDPGfDPolicy, demo_transitions, fit
from srlab.methods.ddpgfd_module import (
    Replay, Transitions, load_module, n_step_returns, q_filtered_bc_loss,
)
from srlab.methods.method import make_method
from srlab.sim.build import make_task

from conftest import run_srlab, sequence_frames, typed_config

LIMITS = np.array([0.1, 0.1, 0.1, 0.8])
# A fit of seconds: 40 control steps in epochs of 20, episodes of 15 (one runs across the
# epochs' boundary, so a resume must put the simulator back mid-episode), 8 updates.
TINY = ("method=ddpgfd", "method.exploration_s=2", "method.epoch_steps=20",
        "method.episode_steps=15", "method.update_every=5", "method.batch_size=4",
        "method.n_step=3", "network.hidden=[16]", "network.encoder.channels=[8]")


def test_ddpgfd_composes_with_its_phases_key_budget_and_the_papers_numbers():
    cfg = typed_config("method=ddpgfd")
    method = make_method(cfg)
    assert isinstance(method, DDPGfD) and method.phases == ("demo", "collect", "train")
    assert method.key(cfg) == "ddpgfd"
    assert cfg.method.exploration_s == 1800 and cfg.method.n_step == 10 and cfg.method.q_filter
    assert paper_success("ddpgfd", "cup") == 0.03 and paper_success("ddpgfd", "hammer") == 0.07
    assert paper_success("ddpgfd", "fork") == 0.0 and paper_success("ddpgfd", "stack") == 0.0


@pytest.mark.parametrize("override,key", [("method.exploration_s=0", "method.exploration_s"),
                                          ("method.update_every=0", "method.update_every"),
                                          ("method.epoch_steps=2", "method.epoch_steps"),
                                          ("method.demo_fraction=0", "method.demo_fraction"),
                                          ("method.n_step=0", "method.n_step"),
                                          ("method.gamma=1.5", "method.gamma"),
                                          ("method.tau=0", "method.tau"),
                                          ("method.episode_steps=0", "method.episode_steps")])
def test_a_bad_value_names_its_key(override, key):
    with pytest.raises(ConfigError, match=f"^{key}: "):
        typed_config("method=ddpgfd", override)


def test_n_step_returns_stop_at_episode_ends_and_bootstrap_only_where_not_terminal():
    # Episode 0: three steps, the task done on the third (terminal). Episode 1: five steps,
    # cut by its step limit (not terminal), a reward of 0.5 on its last.
    reward = np.array([0, 0, 1, 0, 0, 0, 0, 0.5], np.float32)
    terminal = np.array([0, 0, 1, 0, 0, 0, 0, 0], bool)
    episode = np.array([0, 0, 0, 1, 1, 1, 1, 1])
    index = np.array([0, 1, 2, 3, 5, 6, 7])
    returns, steps, discount = n_step_returns(reward, terminal, episode, index, n=3, gamma=0.5)
    np.testing.assert_allclose(returns, [0.25, 0.5, 1.0, 0.0, 0.125, 0.25, 0.5])
    np.testing.assert_array_equal(steps, [3, 2, 1, 3, 3, 2, 1])
    np.testing.assert_allclose(discount, [0, 0, 0, 0.125, 0.125, 0.25, 0.5])
    one, steps_1, discount_1 = n_step_returns(reward, terminal, episode, index, n=1, gamma=0.5)
    np.testing.assert_allclose(one, reward[index])
    np.testing.assert_array_equal(steps_1, 1)
    np.testing.assert_allclose(discount_1, np.where(terminal[index], 0, 0.5))


def _marked(k: int) -> np.ndarray:
    frame = np.zeros((64, 64, 3), np.uint8)
    frame[0, 0, 0] = k
    return frame


def _episodes() -> Transitions:
    """Frames 0..3 for episode 0 (3 steps, the last terminal), frames 4..9 for episode 1 (5);
    each step's action is the number of the frame after it, over 10."""
    store, k = Transitions(), 0
    for episode, steps in ((0, 3), (1, 5)):
        store.start_episode(_marked(k), episode)
        for t in range(steps):
            k += 1
            done = episode == 0 and t == steps - 1
            store.add(np.full(5, k / 10), float(done), done, _marked(k))
        k += 1
    return store


def test_transitions_give_each_step_its_frame_and_the_frames_after_1_and_n_steps():
    store = _episodes()
    assert len(store) == 8 and store.num_frames == 10
    batch = store.sample(np.array([0, 3, 7]), n=3, gamma=0.5)

    def read(key):  # which frames the batch holds (each marked with its number)
        return batch[key][:, 0, 0, 0].tolist()

    assert read("image") == [0, 4, 8] and read("next_1") == [1, 5, 9]
    assert read("next_n") == [3, 7, 9]  # three steps on, or the episode's last frame
    np.testing.assert_allclose(batch["return_n"], [0.25, 0, 0])
    np.testing.assert_allclose(batch["discount_n"], [0, 0.125, 0.5])
    np.testing.assert_allclose(batch["action"][:, 0], [0.1, 0.5, 0.9], rtol=1e-6)  # next / 10
    again = Transitions.from_arrays(store.arrays())
    np.testing.assert_array_equal(again.sample(np.arange(8), 3, 0.5)["next_n"],
                                  store.sample(np.arange(8), 3, 0.5)["next_n"])
    part = Transitions.from_arrays(store.arrays())
    part.extend({k: v[:0] for k, v in store.arrays().items()})  # (nothing new)
    assert len(part) == 8


def test_a_batch_takes_its_fixed_share_from_the_demo_and_all_of_it_before_any_exploration():
    demo = _episodes()
    replay = Replay(demo)
    rng = np.random.default_rng(0)
    only_demo = replay.batch(rng, 8, 0.25, 3, 0.99)
    assert only_demo["is_demo"].all() and len(only_demo["image"]) == 8
    replay.exploration.start_episode(_marked(200), 0)
    for k in range(201, 206):
        replay.exploration.add(np.zeros(5), 0.0, False, _marked(k))
    mixed = replay.batch(rng, 8, 0.25, 3, 0.99)
    assert mixed["is_demo"].tolist() == [True] * 2 + [False] * 6
    assert all(v < 10 for v in mixed["image"][:2, 0, 0, 0])
    assert all(200 <= v < 205 for v in mixed["image"][2:, 0, 0, 0])


def test_the_q_filter_keeps_the_bc_loss_only_on_demo_steps_whose_action_the_critic_prefers():
    policy_action = torch.zeros(5, 5, requires_grad=True)
    demo_action = torch.ones(5, 5)
    q_demo = torch.tensor([1.0, 0.0, 1.0, 1.0, 0.5])
    q_policy = torch.tensor([0.0, 1.0, 0.0, 0.0, 0.5])  # (row 4: equal, not preferred)
    is_demo = torch.tensor([True, True, True, False, True])
    loss, kept = q_filtered_bc_loss(policy_action, demo_action, q_demo, q_policy, is_demo)
    assert loss.item() == pytest.approx((5 + 5) / 4) and kept.item() == pytest.approx(0.5)
    loss.backward()
    moved = policy_action.grad.abs().sum(1) > 0
    assert moved.tolist() == [True, False, True, False, False]
    unfiltered, all_kept = q_filtered_bc_loss(policy_action, demo_action, q_demo, q_policy,
                                              is_demo, q_filter=False)
    assert unfiltered.item() == pytest.approx(5.0) and all_kept.item() == 1.0


def test_the_demo_buffer_is_the_demos_steps_in_bcs_units_rewarded_at_its_end():
    frames = sequence_frames(demos=1, steps=20)
    actions = np.column_stack([frames.velocity * LIMITS * 1.02, frames.grip])  # (a rounding over)
    buffer = demo_transitions(frames.images, actions, LIMITS)
    assert len(buffer) == 20 and buffer.num_frames == 21
    action = buffer.view("action")
    np.testing.assert_allclose(action[:, :4], np.clip(frames.velocity * 1.02, -1, 1), rtol=1e-6)
    np.testing.assert_array_equal(action[:, 4], np.where(frames.grip > 0.5, 1, -1))
    assert buffer.view("reward").tolist() == [0.0] * 19 + [1.0]
    assert np.flatnonzero(buffer.view("terminal")).tolist() == [19]
    returns, _, discount = n_step_returns(buffer.view("reward"), buffer.view("terminal"),
                                          buffer.view("episode"), np.array([0, 15]), 10, 0.9)
    np.testing.assert_allclose(returns, [0.0, 0.9 ** 4], rtol=1e-6)
    np.testing.assert_allclose(discount, [0.9 ** 10, 0.0], rtol=1e-6)


class Interrupted(Exception):
    pass


class InterruptAtEpoch(L.Callback):
    """Stops a fit as a crash would, at the first step of ``epoch`` (after the checkpoint
    of the epoch before)."""

    def __init__(self, epoch: int):
        self.epoch = epoch

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        if trainer.current_epoch == self.epoch:
            raise Interrupted


def _fit(run_dir, *overrides, callbacks=()):
    cfg = typed_config(*TINY, *overrides)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / DEMO_BUFFER).exists():
        frames = sequence_frames(demos=1, steps=20)
        actions = np.column_stack([frames.velocity * LIMITS, frames.grip])
        (run_dir / DEMO_BUFFER).parent.mkdir(parents=True, exist_ok=True)
        demo_transitions(frames.images, actions, LIMITS).save(run_dir / DEMO_BUFFER)
    return fit(cfg, make_task(cfg.task), run_dir, callbacks=callbacks)


def _weights(run_dir):
    return torch.load(run_dir / POLICY_FILE, map_location="cpu", weights_only=False)["state_dict"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("ddpgfd") / "uninterrupted"
    return run_dir, _fit(run_dir)


def test_the_same_seed_gives_the_same_weights_and_another_seed_others(uninterrupted,
                                                                        tmp_path):
    run_dir, facts = uninterrupted
    assert facts["updates"] == 8 and facts["epochs"] == 2 and facts["train_frames"] == 20 + 40
    assert facts["exploration"]["episodes"] == 3 and len(facts["exploration"]["per_episode"]) == 3
    again = _fit(tmp_path / "again")
    expected, got = _weights(run_dir), _weights(tmp_path / "again")
    assert expected.keys() == got.keys() and any("target" in k for k in expected)
    assert all(torch.equal(expected[k], got[k]) for k in expected)
    assert again["exploration"] == facts["exploration"]
    other = _fit(tmp_path / "other", "seed=1")
    assert not all(torch.equal(expected[k], _weights(tmp_path / "other")[k]) for k in expected)
    assert other["exploration"]["per_episode"] != [] and other["updates"] == 8


def test_an_interrupted_exploration_resumes_to_the_same_weights_and_transitions(uninterrupted,
                                                                                tmp_path):
    run_dir, facts = uninterrupted
    resumed = tmp_path / "resumed"
    with pytest.raises(Interrupted):
        _fit(resumed, callbacks=[InterruptAtEpoch(1)])
    assert (resumed / RESUME_FILE).exists() and not (resumed / POLICY_FILE).exists()
    assert sorted(p.name for p in (resumed / "replay").glob("explore_*")) == ["explore_000.npz"]
    again = _fit(resumed)
    expected, got = _weights(run_dir), _weights(resumed)
    assert all(torch.equal(expected[k], got[k]) for k in expected)
    assert again["exploration"] == facts["exploration"] and again["updates"] == facts["updates"]
    for name in ("explore_000.npz", "explore_001.npz"):
        assert (resumed / "replay" / name).read_bytes() == (run_dir / "replay" / name).read_bytes()
    assert not (resumed / RESUME_FILE).exists()


def test_the_policy_executes_the_actors_output_within_the_limits(uninterrupted):
    run_dir, _ = uninterrupted
    module = load_module(run_dir)
    policy = DDPGfDPolicy(module, np.asarray(module.hparams.limits))
    policy.reset()
    frame = sequence_frames(demos=1, steps=20).images[3]
    act = policy.act(Observation(wrist=frame, pose=np.zeros(4), step=0))
    assert act.stage is None and not act.replay and act.actions.shape == (1, 5)
    assert np.all(np.abs(act.actions[0, :4]) <= LIMITS) and act.actions[0, 4] in (0.0, 1.0)
    expected = module.act(frame)[0]
    np.testing.assert_allclose(act.actions[0, :4], expected[:4] * LIMITS, rtol=1e-6)
    assert act.actions[0, 4] == float(expected[4] > 0)


def test_the_main_job_runs_ddpgfd_end_to_end_with_its_effort_record(tmp_path):
    # The smoke budget's 10 robot seconds (200 control steps at 20 Hz) in epochs of 100,
    # episodes of its 150 steps: two episodes, the second cut by the budget; 40 updates.
    args = ("method=ddpgfd", "budget=smoke", "logger=csv", "eval.videos=0",
            "method.epoch_steps=100", "method.batch_size=8",
            f"hydra.run.dir={tmp_path}")
    result = run_srlab(*args)
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == "ddpgfd" and set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    explored, effort = r["training"]["exploration"], r["effort"]
    assert explored["control_steps"] == 200 and explored["episodes"] == 2
    assert [e["steps"] for e in explored["per_episode"]] == [150, 50]
    assert effort["demonstrations"] == 1 and effort["operator_demo_s"] == r["demo"]["steps"] / 20
    assert effort["resets"] == 1 + explored["episodes"]  # the demo's scene, and each episode's
    assert effort["supervised_exploration_s"] == explored["robot_s"] == 10.0
    assert effort["datapoints"] == r["training"]["train_frames"] \
        == r["collection"]["frames"] + explored["transitions"] == r["demo"]["steps"] + 200
    assert r["training"]["updates"] == 40 and r["paper_success_rate"] == 0.03
    assert len(r["per_episode"]) == 2
    for episode in r["per_episode"]:
        assert episode["success"] or episode["first_failure"] is not None
    assert sorted(p.name for p in (tmp_path / "replay").iterdir()) == [
        "demo.npz", "explore_000.npz", "explore_001.npz"]
    assert not (tmp_path / "checkpoints").exists()
    [metrics] = tmp_path.rglob("metrics.csv")
    with open(metrics) as f:
        columns = next(csv.reader(f))
    for name in ("train/critic_loss_step", "train/actor_loss_step", "train/bc_loss_step",
                 "train/q_filter_kept_step", "explore/episode_success"):
        assert name in columns, columns
    assert "| cup | ddpgfd |" in result.stdout
