"""Behavioural cloning (method=bc, srlab/methods/bc.py): its config and key, the operator's
demos (their scene configurations, determinism, crash-safe reruns), training on a synthetic
set, and the main job end to end through the unchanged evaluation."""

import json
import shutil

import lightning as L
import numpy as np
import pytest
import torch

from srlab.config import ConfigError
from srlab.demonstration.demo import DemoFileError
from srlab.evaluation.paper import paper_success
from srlab.evaluation.policy import Observation
from srlab.learning.labels import velocity_limits
from srlab.methods.bc import BCPolicy, BehaviouralCloning, demo_frames, demo_path, demo_placement
from srlab.methods.bc_module import DemoFrames, build_module, fit, load_module
from srlab.methods.method import make_method
from srlab.seeding import demo_rng, eval_rng
from srlab.sim.build import make_task

from conftest import run_srlab, typed_config


def test_bc_composes_with_its_phases_and_a_key_per_number_of_demos():
    cfg = typed_config("method=bc")
    method = make_method(cfg)
    assert isinstance(method, BehaviouralCloning) and cfg.method.demos == 20
    assert method.phases == ("demo", "collect", "train")
    assert method.key(cfg) == "bc_20"
    one = typed_config("method=bc", "method.demos=1")
    assert make_method(one).key(one) == "bc_1"
    assert paper_success("bc_20", "cup") == 0.30 and paper_success("bc_20", "hammer") == 0.42
    assert paper_success("bc_1", "cup") is None


@pytest.mark.parametrize("override,key", [("method.demos=0", "method.demos"),
                                          ("method.val_fraction=1.0", "method.val_fraction"),
                                          ("method.max_attempts=0", "method.max_attempts")])
def test_a_bad_value_names_its_key(override, key):
    with pytest.raises(ConfigError, match=f"^{key}: "):
        typed_config("method=bc", override)


def test_a_bad_value_is_one_line_on_the_command_line(tmp_path):
    result = run_srlab("method=bc", "method.demos=-3", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "srlab: error: method.demos: must be >= 1, got -3"]
    assert not (tmp_path / "results.json").exists()


def placement_key(placement: dict) -> bytes:
    return b"".join(np.round(np.asarray(placement[k], float), 9).tobytes()
                    for k in sorted(placement))


def test_the_demos_scenes_differ_from_each_other_from_the_runs_demo_and_from_the_test_sets():
    task = make_task(typed_config("task=cup").task)
    for seed in (0, 1):
        demos = [placement_key(demo_placement(task, seed, k, attempt))
                 for k in range(20) for attempt in range(3)]
        assert len(set(demos)) == len(demos)
        others = {placement_key(task.sample_placement(demo_rng(seed)))}
        others |= {placement_key(task.sample_placement(eval_rng(eval_seed, i)))
                   for eval_seed in (seed, 1000, 2000) for i in range(20)}
        assert not others & set(demos)
    assert (placement_key(demo_placement(task, 0, 0, 0))
            != placement_key(demo_placement(task, 1, 0, 0)))


def test_same_seed_same_demos_and_a_rerun_keeps_what_was_saved(world, tmp_path):
    cfg, task, robot = world("task=cup", "method=bc", "method.demos=2")
    method = make_method(cfg)
    first = method.collect(cfg, task, robot, tmp_path / "a", None)
    second = method.collect(cfg, task, robot, tmp_path / "b", None)
    assert first == second
    c = first["collection"]
    assert c["demos"] == 2 and c["frames"] == sum(c["demo_steps"]) and c["failed_attempts"] == 0
    limits = velocity_limits(cfg.robot.max_linear_speed, cfg.robot.max_yaw_rate)
    frames = demo_frames(task, tmp_path / "a", 2, limits)
    again = demo_frames(task, tmp_path / "b", 2, limits)
    for name in ("images", "velocity", "grip", "demo"):
        np.testing.assert_array_equal(getattr(frames, name), getattr(again, name))
    assert len(frames) == c["frames"] and np.abs(frames.velocity).max() <= 1
    assert set(np.unique(frames.grip)) == {0.0, 1.0} and list(np.unique(frames.demo)) == [0, 1]
    # A crash after the first demo: the rerun gives only the second, the first untouched.
    kept = demo_path(tmp_path / "a", 0).stat().st_mtime_ns
    demo_path(tmp_path / "a", 1).unlink()
    assert method.collect(cfg, task, robot, tmp_path / "a", None) == first
    assert demo_path(tmp_path / "a", 0).stat().st_mtime_ns == kept
    # Another seed, another scene; and its file is refused as this seed's demo.
    other = typed_config("task=cup", "method=bc", "method.demos=1", "seed=1")
    make_method(other).collect(other, task, robot, tmp_path / "s1", None)
    assert (demo_path(tmp_path / "s1", 0).read_bytes() != demo_path(tmp_path / "a", 0).read_bytes())
    shutil.copy(demo_path(tmp_path / "s1", 0), demo_path(tmp_path / "b", 0))
    with pytest.raises(DemoFileError, match="not demo 0 of seed 0"):
        method.collect(cfg, task, robot, tmp_path / "b", None)


def synthetic_frames(n: int = 64, demos: int = 4) -> DemoFrames:
    """A bright square on a grey table: its place says the velocity (towards it) and the
    grip (closed in the left half)."""
    rng = np.random.default_rng(0)
    images = np.full((n, 64, 64, 3), 90, np.uint8)
    centres = rng.integers(8, 56, size=(n, 2))
    for image, (x, y) in zip(images, centres):
        image[y - 6:y + 6, x - 6:x + 6] = (240, 200, 40)
    offset = (centres - 32) / 24.0
    velocity = np.column_stack([offset, np.zeros((n, 1)), -offset[:, :1]]).astype(np.float32)
    return DemoFrames(images=images, velocity=velocity,
                      grip=(centres[:, 0] < 32).astype(np.float32),
                      demo=np.arange(n) % demos)


def test_bc_lowers_its_loss_on_a_tiny_synthetic_set_and_acts_from_its_checkpoint(tmp_path):
    cfg = typed_config("method=bc", "budget=smoke", "budget.epochs=12", "budget.batch_size=16",
                       "network.hidden=[64]", "network.lr=0.003", "method.val_fraction=0.25")
    frames = synthetic_frames()
    batch = {name: torch.from_numpy(getattr(frames, name))
             for name in ("images", "velocity", "grip")}
    batch["image"] = batch.pop("images")
    L.seed_everything(cfg.seed, verbose=False)
    with torch.no_grad():
        before = build_module(cfg).losses(batch)  # (the same initial weights as fit's)
    facts = fit(cfg, tmp_path, frames)
    assert (tmp_path / "policy.ckpt").exists() and not (tmp_path / "checkpoints").exists()
    assert facts["epochs"] == 12 and len(facts["val_demos"]) == 1
    assert facts["val_frames"] == 16 and facts["train_frames"] == 48
    module = load_module(tmp_path)
    with torch.no_grad():
        after = module.losses(batch)
    # (seen: 0.97 -> 0.39 in all, velocity 0.25 -> 0.007)
    assert after["loss"] < 0.6 * before["loss"], (before, after)
    assert after["velocity_loss"] < 0.2 * before["velocity_loss"], (before, after)
    policy = BCPolicy(module, np.asarray(module.hparams.limits))
    policy.reset()
    act = policy.act(Observation(wrist=frames.images[0], pose=np.zeros(4), step=0))
    assert act.stage is None and not act.replay and not act.done and act.actions.shape == (1, 5)
    assert np.all(np.abs(act.actions[0, :4]) <= module.hparams.limits)
    assert act.actions[0, 4] in (0.0, 1.0) and 0 <= act.info["grip_prob"] <= 1


def test_the_main_job_runs_bc_end_to_end(tmp_path):
    args = ("method=bc", "method.demos=2", "budget=smoke", "logger=none", "eval.videos=0",
            f"hydra.run.dir={tmp_path}")
    result = run_srlab(*args)
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["method"] == "bc_2" and set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    assert sorted(p.name for p in (tmp_path / "demos").iterdir()) == ["demo_000.npz",
                                                                       "demo_001.npz"]
    assert (tmp_path / "policy.ckpt").exists() and not (tmp_path / "checkpoints").exists()
    steps = r["collection"]["demo_steps"]
    assert r["training"]["train_frames"] == r["collection"]["frames"] == sum(steps)
    assert r["training"]["epochs"] == 1 and r["training"]["seconds"] > 0
    effort = r["effort"]
    assert effort["demonstrations"] == effort["resets"] == 2
    assert effort["operator_demo_s"] == pytest.approx(sum(steps) / 20)
    assert effort["datapoints"] == sum(steps) and effort["robot_collection_s"] == 0
    assert len(r["per_episode"]) == 2
    for episode in r["per_episode"]:
        assert episode["alignments"] == [] and episode["steps"] <= 150
        assert episode["success"] or episode["first_failure"] is not None
    assert "| cup | bc_2 |" in result.stdout
    again = run_srlab(*args)
    assert again.returncode == 0 and "nothing to do" in again.stdout
