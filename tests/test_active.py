"""Active Self-Replay: the cross-entropy search, the delta_err stop rule, the pose head, and
the multirun summary."""

import json

import numpy as np
import pytest

from srlab.active import ActiveCollector, CrossEntropySearch, maximise, nearest_first
from srlab.dataset import TrajectoryStore
from srlab.operator import ScriptedOperator
from srlab.seeding import demo_rng

from conftest import run_srlab, typed_config


def test_cem_raises_the_sampled_value_on_a_toy_objective():
    peak = np.array([0.3, -0.2, 0.05, 0.4])
    low, high = np.array([-0.5, -0.5, 0.0, -1.0]), np.array([0.5, 0.5, 0.2, 1.0])

    def objective(points):
        return -np.linalg.norm((points - peak) / (high - low), axis=1)

    search = CrossEntropySearch(low, high, population=30, elites=6, min_std=0.01)
    points, values = maximise(objective, search, iterations=6, rng=np.random.default_rng(0))
    first, last = values[:30], values[-30:]
    assert last.mean() > first.mean() + 0.2
    assert np.abs(points[np.argmax(values)] - peak).max() < 0.05
    assert ((points >= low) & (points <= high)).all()


def test_cem_state_round_trips_so_a_search_can_resume():
    low, high = np.zeros(2), np.ones(2)
    a = CrossEntropySearch(low, high, 8, 2)
    a.tell(np.random.default_rng(1).uniform(size=(8, 2)), np.arange(8.0))
    b = CrossEntropySearch(low, high, 8, 2)
    b.restore(json.loads(json.dumps(a.state())))
    np.testing.assert_array_equal(a.ask(np.random.default_rng(2)), b.ask(np.random.default_rng(2)))


def test_visits_go_nearest_first():
    poses = [np.array([0.3, 0, 0, 0]), np.array([0.1, 0, 0, 0]), np.array([0.2, 0, 0, 0])]
    assert nearest_first(np.zeros(4), poses) == [1, 2, 0]


SMALL = ("budget=smoke", "collector=active", "collector.random_cycles=2", "collector.population=3",
         "collector.elites=2", "collector.iterations=1", "collector.returns_per_round=2",
         "collector.frames_per_stage=400", "collector.max_rounds=3")


def _active(world, root, *overrides):
    cfg = typed_config("task=stack", "task.stages=1", *SMALL, *overrides)
    _, task, robot = world("task=stack", "task.stages=1")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = ActiveCollector.from_config(cfg, task, robot, demo, TrajectoryStore(root))
    return collector, collector.run()


def test_active_stops_when_no_candidate_error_exceeds_delta_err(world, tmp_path):
    _, summary = _active(world, tmp_path / "a", "collector.error_threshold=1000")
    rounds = summary["rounds"]
    assert len(rounds) == 1 and rounds[0]["returns"] == 0
    assert rounds[0]["max_error"] <= 1000
    # Stopped early: well inside the 400-frame budget.
    assert summary["sizes"][0]["frames"] < 400


def test_active_keeps_searching_while_errors_exceed_delta_err(world, tmp_path):
    collector, summary = _active(world, tmp_path / "b", "collector.error_threshold=0")
    rounds = summary["rounds"]
    assert len(rounds) >= 2 or summary["sizes"][0]["frames"] >= 400
    assert all(r["returns"] > 0 for r in rounds)
    kinds = {json.loads(__import__("zipfile").ZipFile(p).read("meta.json")).get("kind")
             for _, _, p in collector.store.files()}
    assert {"random", "active_visit", "active_return"} <= kinds


def test_pose_head_trains_and_runs_end_to_end_on_the_smoke_budget(tmp_path):
    result = run_srlab("budget=smoke", "head=pose", "logger=none", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["head"] == "pose" and r["episodes"] == 2
    assert "reach_loss" in " ".join(r["training"]["final_metrics"])


def test_multirun_writes_one_summary_table(tmp_path):
    result = run_srlab("-m", "budget=smoke", "logger=none", "collector=random,active", "seed=0,1",
                       "eval.videos=0", f"hydra.sweep.dir={tmp_path}", timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    table = (tmp_path / "summary.md").read_text()
    assert "| cup | active |" in table and "| cup | random |" in table
    rows = (tmp_path / "summary.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[1].split(",")[6] in ("0 1", '"0 1"')


def test_search_space_reaches_from_millimetres_to_the_far_range(world, tmp_path):
    cfg = typed_config("task=cup", "collector=active")
    _, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = ActiveCollector.from_config(cfg, task, robot, demo, TrajectoryStore(tmp_path))
    low, high = collector.box(0)
    u = np.random.default_rng(0).uniform(low, high, size=(2000, 4))
    offsets = np.array([collector.offset(0, x) for x in u])
    distance = np.linalg.norm(offsets[:, :3], axis=1)
    # Log-uniform distance: a fair share within a centimetre, and the far range reached.
    assert 0.15 < (distance < 0.01).mean() < 0.5
    assert (distance > 0.1).mean() > 0.15
    assert (offsets[:, 2] >= 0).all() and (np.abs(offsets[:, :2]) <= np.array(cfg.collector.xy_range) + 1e-9).all()
    # Yaw offsets uniform at every distance: turned poses next to the bottleneck are searched.
    yaw = np.degrees(np.abs(offsets[:, 3]))
    assert yaw.max() <= cfg.collector.yaw_range_deg / 2 + 1e-9
    assert (yaw[distance < 0.01] > 30).mean() > 0.4
    np.testing.assert_allclose(collector.offset(0, np.array([0.0, 0.3, np.pi / 2, 0.0]))[:3],
                               [0, 0, cfg.collector.search_min_distance], atol=1e-4)


class _Drifting:
    """Stands in for a round's networks: always drive +x at half speed, never report reached."""

    def predict(self, images):
        return {"action": np.array([[[0.5, 0.0, 0.0, 0.0]]]), "reached_prob": np.zeros((1, 1))}


def test_active_returns_let_the_networks_drive_first(world, tmp_path):
    cfg = typed_config("task=cup", "collector=active", "collector.on_policy_steps=12")
    _, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    store = TrajectoryStore(tmp_path)
    collector = ActiveCollector.from_config(cfg, task, robot, demo, store)
    collector.model = _Drifting()
    robot.reset(demo.placement)
    start = demo.bottleneck_poses[0] + np.array([0.03, 0.02, 0.04, 0.2])
    collector.record_active_return(0, 0, start, [], {"kind": "active_return"})
    (_, _, path), = store.files()
    from srlab.npzio import read_npz
    arrays, meta = read_npz(path)
    assert meta["on_policy_frames"] == 12
    poses = arrays["poses"]
    np.testing.assert_allclose(poses[0], start, atol=2e-3)
    # The networks' drift shows in the data: the gripper went the way they said (+x in its
    # frame), not toward the bottleneck, before the reaching controller brought it back.
    yaw = start[3]
    along = (poses[12, :2] - poses[0, :2]) @ np.array([np.cos(yaw), np.sin(yaw)])
    assert along > 0.01
    assert np.linalg.norm(poses[-1, :3] - demo.bottleneck_poses[0][:3]) < 2 * cfg.collector.stop_position
