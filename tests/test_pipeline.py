"""Self-Replay end to end on the smoke budget (with the default collector, active),
crash-safe collection, same seeds."""

import json
import signal
import subprocess
import sys
import time

import mujoco
import numpy as np
import pytest

from srlab.collectors.collect import RandomCollector
from srlab.config import ConfigError
from srlab.data.dataset import TrajectoryStore
from srlab.data.npzio import read_npz
from srlab.demonstration.operator import ScriptedOperator
from srlab.seeding import demo_rng
from srlab.sim.geometry import relative, wrap_angle

from conftest import run_srlab, typed_config

PER_EPISODE_KEYS = {"test_config", "eval_seed", "success", "stages_completed", "steps",
                    "alignments", "end"}


def test_smoke_main_job_writes_complete_results(tmp_path):
    result = run_srlab("budget=smoke", "logger=csv", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    for key in ("task", "method", "collector", "seed", "eval_seed", "episodes", "successes",
                "success_rate", "wilson_95", "per_episode", "dataset_size_per_stage",
                "dataset_fingerprint", "robot_time_collecting_s", "wall_time_s"):
        assert key in r, key
    # The default collector is Active Self-Replay.
    assert r["task"] == "cup" and r["collector"] == "active" and r["episodes"] == 2
    assert r["versions"]["mujoco"] == mujoco.__version__ and r["versions"]["torch"]
    assert set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    assert set(r["dataset_size_per_stage"]) == {"0", "1"}
    assert all(n > 0 for n in r["dataset_size_per_stage"].values())
    assert r["robot_time_collecting_s"] > 0
    # What the run cost: one demo of its steps at 20 Hz, one scene set up, the robot's own time
    # and the frames it trained on.
    assert r["effort"] == {"demonstrations": 1, "operator_demo_s": r["demo"]["steps"] / 20,
                           "resets": 1, "supervised_exploration_s": 0.0,
                           "robot_collection_s": r["robot_time_collecting_s"],
                           "datapoints": r["training"]["train_frames"]}
    for episode in r["per_episode"]:
        assert PER_EPISODE_KEYS <= set(episode)
        for a in episode["alignments"]:
            assert a["position_error_mm"] >= 0 and a["yaw_error_deg"] >= 0
    assert (tmp_path / "policy.ckpt").is_file()
    assert r["main_evaluation"] == "000"
    assert list((tmp_path / "evals" / "000" / "videos").glob("*.gif"))
    assert list((tmp_path / "figures").glob("keypoints_*.png"))
    assert "| cup | active |" in result.stdout


def test_each_phase_runs_alone_on_the_run_directory(tmp_path):
    common = ("budget=smoke", "logger=none", f"hydra.run.dir={tmp_path}")
    missing = run_srlab("phase=train", *common)
    assert missing.returncode == 2 and "run phase=collect first" in missing.stderr
    for phase in ("demo", "collect", "train", "eval"):
        result = run_srlab(f"phase={phase}", *common)
        assert result.returncode == 0, (phase, result.stderr[-2000:])
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["episodes"] == 2 and set(r["wall_time_s"]) == {"demo", "collect", "train", "eval"}


def _collect(world, root, seed, per_stage=3, task="cup"):
    cfg, task_obj, robot = world(f"task={task}", f"seed={seed}", "collector=random")
    demo = ScriptedOperator(task_obj, robot).demonstrate(
        task_obj.sample_placement(demo_rng(seed)), seed)
    store = TrajectoryStore(root)
    RandomCollector(cfg.collector, cfg.labels, task_obj, robot, demo, store, per_stage, seed).run()
    return store


def test_same_seed_same_dataset_fingerprint(world, tmp_path):
    a = _collect(world, tmp_path / "a", seed=5)
    b = _collect(world, tmp_path / "b", seed=5)
    c = _collect(world, tmp_path / "c", seed=6)
    assert a.fingerprint() == b.fingerprint()
    assert a.fingerprint() != c.fingerprint()
    np.testing.assert_array_equal(a.load().images, b.load().images)


def test_collection_really_changes_the_scene_and_records_every_stage(world, tmp_path):
    store = _collect(world, tmp_path / "d", seed=0, per_stage=2, task="stack")
    sizes = store.sizes()
    assert sorted(sizes) == [0, 1, 2, 3]
    progress, _ = store.load_state()
    assert [r["progress_after"] for r in progress["replays"]] == [1, 2, 3, 4]
    frames = store.load()
    # Returns end at their bottleneck.
    last = np.flatnonzero(np.diff(frames.trajectories, append=-1))
    gap = np.linalg.norm(frames.poses[last, :3] - frames.bottlenecks[last, :3], axis=1)
    assert gap.max() < 0.002


ACTIVE = ("collector=active", "collector.random_cycles=3", "collector.population=4",
          "collector.elites=2", "collector.iterations=2", "collector.returns_per_round=2")


@pytest.mark.parametrize("collector",
                         [("collector=random",), ACTIVE, (*ACTIVE, "collector.visits=tour"),
                          ("collector=random", "collector.regrasps=2")],
                         ids=["random", "active", "active-tour", "random-regrasps"])
def test_sigkill_mid_collection_then_rerun_gives_the_same_dataset(tmp_path, collector):
    per_stage = 10
    args = ("budget=smoke", "logger=none", f"budget.trajectories_per_stage={per_stage}", *collector)
    ref_dir, killed_dir = tmp_path / "ref", tmp_path / "killed"
    for d in (ref_dir, killed_dir):
        assert run_srlab("phase=demo", *args, f"hydra.run.dir={d}").returncode == 0
    assert run_srlab("phase=collect", *args, f"hydra.run.dir={ref_dir}").returncode == 0

    cmd = [sys.executable, "-m", "srlab", "phase=collect", *args, f"hydra.run.dir={killed_dir}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store = TrajectoryStore(killed_dir / "dataset")
    deadline = time.time() + 120
    while len(store.files()) < 6 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    interrupted = len(store.files())
    assert 0 < interrupted < 2 * per_stage, "the kill must land mid-collection"

    assert run_srlab("phase=collect", *args, f"hydra.run.dir={killed_dir}").returncode == 0
    reference = TrajectoryStore(ref_dir / "dataset")
    assert store.sizes() == reference.sizes()
    assert store.fingerprint() == reference.fingerprint()


def test_frame_count_survives_a_rewritten_trajectory(tmp_path):
    # A collector killed between writing trajectory k and saving its state writes k again.
    store = TrajectoryStore(tmp_path)
    image, segment = np.zeros((1, 8, 8, 3), np.uint8), np.zeros((1, 8, 8), np.uint8)

    def write(index, n):
        store.write(0, index, np.repeat(image, n, 0), np.zeros((n, 4)), np.zeros(4),
                    np.repeat(segment, n, 0))

    write(0, 5)
    assert store.frames(0) == 5
    write(1, 3)
    write(1, 4)
    assert store.frames(0) == 9 == store.sizes()[0]["frames"]


@pytest.mark.parametrize("overrides, half_range_deg", [
    ((), 75.0),  # insert's own task.near_yaw_deg: 150
    (("collector.near_yaw_deg=40",), 20.0),  # the collector's key wins when it is set
    (("task=cup",), 20.0),  # the base default: 40
])
def test_near_starts_turn_as_far_as_the_task_asks(world, overrides, half_range_deg):
    cfg, task, robot = world("task=insert", "collector=random", *overrides)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, None, 1, 0)
    bottleneck = demo.bottleneck_poses[0]
    starts = np.array([collector.sample_start(0, k) for k in range(400)])
    near = np.abs(starts[:, :2] - bottleneck[:2]).max(axis=1) <= cfg.collector.near_xy
    near &= starts[:, 2] <= bottleneck[2] + cfg.collector.near_z
    turn = np.degrees(np.abs(wrap_angle(starts[near, 3] - bottleneck[3])))
    # (the odd far start that lands in the near box may be turned further: a quantile)
    assert near.sum() > 100
    assert half_range_deg * 0.85 < np.percentile(turn, 95) <= half_range_deg


@pytest.mark.parametrize("distribution, share_inside_half", [("uniform", 0.5), ("triangular", 0.75)])
def test_far_starts_turn_as_the_yaw_distribution_says(world, distribution, share_inside_half):
    cfg, task, robot = world("task=cup", "collector=random", "collector.near_fraction=0",
                             "collector.yaw_range_deg=240",
                             f"collector.yaw_distribution={distribution}")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, None, 1, 0)
    bottleneck = demo.bottleneck_poses[0]
    turn = np.degrees(np.abs(wrap_angle(
        np.array([collector.sample_start(0, k)[3] for k in range(2000)]) - bottleneck[3])))
    assert turn.max() <= 120 and np.percentile(turn, 99) > 100
    # a quarter of the range either way: half of the uniform starts, 3/4 of the triangular
    assert abs(np.mean(turn < 60) - share_inside_half) < 0.04


def test_a_share_of_near_starts_turns_in_place(world):
    cfg, task, robot = world("task=fork", "collector=random", "collector.near_fraction=1",
                             "collector.near_turn_share=0.5")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, None, 1, 0)
    bottleneck = demo.bottleneck_poses[0]
    starts = np.array([collector.sample_start(0, k) for k in range(1000)])
    at_place = (np.abs(starts[:, :2] - bottleneck[:2]) <= cfg.collector.near_turn_xy + 1e-9).all(1) \
        & (starts[:, 2] - bottleneck[2] <= 0.01 + 1e-9)
    # half of the starts in place, and a few of the others fall there by chance
    assert 0.48 < at_place.mean() < 0.56
    turn = np.degrees(np.abs(wrap_angle(starts[at_place, 3] - bottleneck[3])))
    assert turn.max() <= 20 and np.mean(turn > 10) > 0.4  # as far as fork's near range


@pytest.mark.parametrize("share", [0.0, 0.25])
def test_a_share_of_near_starts_is_turned_round(world, share):
    cfg, task, robot = world("task=fork", "collector=random", "collector.near_fraction=1",
                             f"collector.near_flip_share={share}")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, None, 1, 0)
    bottleneck = demo.bottleneck_poses[0]
    starts = np.array([collector.sample_start(0, k) for k in range(1000)])
    turn = np.degrees(np.abs(wrap_angle(starts[:, 3] - bottleneck[3])))
    # fork's near starts turn by up to 20 degrees, the turned-round ones by 160 or more
    assert np.all((turn <= 20) | (turn >= 160))
    assert abs(np.mean(turn >= 160) - share) < 0.04
    np.testing.assert_array_less(np.abs(starts[:, :2] - bottleneck[:2]), cfg.collector.near_xy + 1e-9)


def test_the_first_returns_of_a_stage_start_where_the_last_interaction_left_the_gripper(world, tmp_path):
    cfg, task, robot = world("task=cup", "collector=random", "collector.interaction_end_starts=2")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
    store = TrajectoryStore(tmp_path)
    collector = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, store, 3, 0)
    collector.run()
    end = np.asarray(store.load_state()[0]["replays"][0]["end_pose"])
    first, second, third = (read_npz(store.path(1, k))[0]["poses"][0] for k in range(3))
    np.testing.assert_allclose(first, end, atol=1e-3)
    assert 0 < np.abs(second[:2] - end[:2]).max() <= cfg.collector.near_xy / 2 + 1e-3
    # ...and no more than asked: the third is an ordinary start around the bottleneck.
    assert np.abs(third[:2] - end[:2]).max() > 1e-3
    # A collector resumed on this store knows where the interaction ended.
    again = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, store, 3, 0)
    again.run()
    np.testing.assert_allclose(again.interaction_ends[1], end)


def test_regrasps_hold_the_object_another_way_and_label_where_it_must_go(world, tmp_path):
    cfg, task, robot = world("task=cup", "collector=random", "collector.regrasps=1")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)

    class Watched(RandomCollector):
        """Notes where the held cup is, relative to the plate, at the end of each return."""

        placed = []

        def return_to_bottleneck(self, bottleneck, grip, others=None, rng=None):
            out = super().return_to_bottleneck(bottleneck, grip, others, rng)
            self.placed.append(relative(robot.body_pose("plate"), robot.body_pose("cup")))
            return out

    store = TrajectoryStore(tmp_path)
    summary = Watched(cfg.collector, cfg.labels, task, robot, demo, store, 4, 0).run()
    assert [r["progress_after"] for r in summary["replays"]] == [1, 2]
    files = [read_npz(store.path(1, k)) for k in range(4)]
    assert [meta["grasp"] for _, meta in files] == [0, 0, 1, 1]
    for arrays, meta in files[:2]:  # the demo's grasp: the demo's bottleneck
        np.testing.assert_array_equal(arrays["bottleneck"], demo.bottleneck_poses[1])
    # The other grasp: a bottleneck of its own, at which the cup is where the demo's was.
    moved = files[2][0]["bottleneck"]
    assert np.linalg.norm(moved[:3] - demo.bottleneck_poses[1][:3]) > 5e-4
    at_stage_1 = np.array(Watched.placed[4:])  # (the first 4 returns were stage 0's)
    np.testing.assert_allclose(at_stage_1[2:, :3], [demo.held_offsets[1][:3]] * 2, atol=1.5e-3)
    # Stage 0 returns are never re-grasped; a resumed collector knows what was done.
    assert all(read_npz(store.path(0, k))[1]["grasp"] == 0 for k in range(4))
    again = RandomCollector(cfg.collector, cfg.labels, task, robot, demo, store, 4, 0)
    again.run()
    assert again.regrasped == {1: 1}


def test_noisy_returns_wander_but_still_end_at_the_bottleneck(world, tmp_path):
    runs = {}
    for name, noise in (("straight", 0.0), ("noisy", 0.5), ("noisy again", 0.5)):
        # (no starts turning in place: the first return must travel for a heading to turn)
        cfg, task, robot = world("task=cup", "collector=random", f"collector.return_noise={noise}",
                                 "collector.near_turn_share=0")
        demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
        store = TrajectoryStore(tmp_path / name)
        RandomCollector(cfg.collector, cfg.labels, task, robot, demo, store, 3, 0).run()
        runs[name] = store
    assert runs["noisy"].fingerprint() == runs["noisy again"].fingerprint()
    straight, noisy = runs["straight"].load(), runs["noisy"].load()
    # Same starts, longer and no longer straight paths: the heading to the bottleneck turns.
    assert len(noisy) > len(straight)

    def heading_spread(frames):
        rel = relative(frames.poses, frames.bottlenecks)
        unit = rel[:, :3] / np.linalg.norm(rel[:, :3], axis=1, keepdims=True).clip(1e-9)
        first = frames.trajectories == frames.trajectories[0]
        far = np.linalg.norm(rel[:, :3], axis=1) > 0.01
        return np.degrees(np.arccos(np.clip(unit[first & far] @ unit[first & far][0], -1, 1))).max()

    assert heading_spread(straight) < 5 < heading_spread(noisy)
    last = np.flatnonzero(np.diff(noisy.trajectories, append=-1))
    gap = np.linalg.norm(noisy.poses[last, :3] - noisy.bottlenecks[last, :3], axis=1)
    assert gap.max() < 0.002


@pytest.mark.parametrize("overrides, share", [
    (("task=fork",), 0.5),  # fork's own task.light_share
    (("task=fork", "collector.light_share=0"), 0.0),  # the collector's key wins when it is set
    (("task=cup",), 0.0),  # the base default: the scene's light
])
def test_returns_are_lit_as_the_task_asks(world, overrides, share):
    cfg, task, robot = world("collector=random", *overrides)
    assert RandomCollector(cfg.collector, cfg.labels, task, robot, None, None, 1, 0).light_share == share


def test_lit_returns_are_recorded_under_lights_of_their_own_and_leave_the_scene_as_it_was(
        world, tmp_path):
    stores = {}
    for name, share in (("scene", 0.0), ("lit", 1.0), ("lit again", 1.0)):
        cfg, task, robot = world("task=cup", "collector=random", f"collector.light_share={share}")
        demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)), 0)
        before = [np.array(a) for a in (robot.model.light_dir, robot.model.light_diffuse,
                                        robot.model.vis.headlight.diffuse)]
        stores[name] = TrajectoryStore(tmp_path / name)
        RandomCollector(cfg.collector, cfg.labels, task, robot, demo, stores[name], 3, 0).run()
        after = (robot.model.light_dir, robot.model.light_diffuse, robot.model.vis.headlight.diffuse)
        for b, a in zip(before, after):
            np.testing.assert_array_equal(a, b)  # the scene's own light after every return
    assert stores["lit"].fingerprint() == stores["lit again"].fingerprint()
    scene, lit = stores["scene"].load(), stores["lit"].load()
    np.testing.assert_array_equal(lit.poses, scene.poses)  # the same returns, other pictures
    per_trajectory = [np.abs(lit.images[t].astype(int) - scene.images[t]).mean()
                      for t in (lit.trajectories == k for k in np.unique(lit.trajectories))]
    assert min(per_trajectory) > 2  # every return under a light of its own (of 255)
    with pytest.raises(ConfigError, match="collector.light_brightness"):
        typed_config("collector.light_brightness=[1.5,0.5]")


def test_the_training_and_test_time_options_run_end_to_end_on_the_smoke_budget(tmp_path):
    """Reaching and training options away from their defaults, all at once: the run trains,
    evaluates and records them."""
    options = ("head=pose_log", "network.lr_schedule=cosine", "network.colour_jitter=0.3",
               "network.distractors=0.25", "network.reached_frames=2", "network.height=demo",
               "collector=random", "collector.return_noise=0.5", "network.stage_downsample=1",
               "collector.light_share=0.5", "network.replay_agree=back")
    result = run_srlab("budget=smoke", "logger=none", "eval.videos=0", *options,
                       f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["episodes"] == 2 and len(r["per_episode"]) == 2
    assert r["training"]["epochs"] > 0 and (tmp_path / "policy.ckpt").is_file()
    composed = "".join(p.read_text() for p in (tmp_path / ".hydra").glob("*/config.yaml"))
    for key, value in (("colour_jitter", "0.3"), ("distractors", "0.25"), ("return_noise", "0.5"),
                       ("pose_transform", "log"), ("lr_schedule", "cosine"), ("height", "demo"),
                       ("stage_downsample", "1"), ("light_share", "0.5"), ("replay_agree", "back")):
        assert f"{key}: {value}" in composed, key
