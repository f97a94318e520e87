"""Active Self-Replay: the cross-entropy search and where it sends the robot, the delta_err
stop rule, equal frame budgets for both collectors, the pose head, and the multirun summary."""

import csv
import json

import numpy as np
import pytest
import torch

from srlab.collectors.active import ActiveCollector
from srlab.collectors.search import CrossEntropySearch, maximise, nearest_first
from srlab.collectors.collect import RandomCollector
from srlab.data.dataset import TrajectoryStore, active_networks
from srlab.data.npzio import read_npz
from srlab.demonstration.operator import ScriptedOperator
from srlab.learning.train import load_policy
from srlab.seeding import demo_rng
from srlab.sim.geometry import wrap_angle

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
    # One round: its 3 candidates, each returned from, all below delta_err; then done.
    assert len(rounds) == 1 and rounds[0]["candidates"] == rounds[0]["returns"] == 3
    assert rounds[0]["max_error"] <= 1000
    # Stopped early: well inside the 400-frame budget.
    assert summary["sizes"][0]["frames"] < 400
    # The stage's networks served its rounds only (network.warm_start keeps them).
    assert not active_networks(tmp_path / "a", 0).exists()


def test_warm_start_keeps_each_stages_last_round_networks(world, tmp_path):
    _active(world, tmp_path / "w", "collector.error_threshold=1000", "network.warm_start=true")
    assert active_networks(tmp_path / "w", 0).exists()


def _kinds(collector) -> list:
    return [read_npz(p)[1].get("kind") for _, _, p in collector.store.files()]


def test_active_keeps_searching_while_errors_exceed_delta_err(world, tmp_path):
    collector, summary = _active(world, tmp_path / "b", "collector.error_threshold=0")
    rounds = summary["rounds"]
    assert len(rounds) >= 2 or summary["sizes"][0]["frames"] >= 400
    assert all(r["returns"] == r["candidates"] > 0 for r in rounds)
    kinds = _kinds(collector)
    # Two random returns, then one return per candidate visited: no separate tour files.
    assert kinds[:2] == ["random", "random"] and set(kinds[2:]) == {"active_return"}
    assert len(kinds) == 2 + sum(r["candidates"] for r in rounds)


def test_a_tour_records_one_drive_through_the_candidates_then_the_worst_returns(world, tmp_path):
    collector, summary = _active(world, tmp_path / "c", "collector.error_threshold=0",
                                 "collector.visits=tour")
    rounds = summary["rounds"]
    assert all(0 < r["returns"] <= 2 for r in rounds)
    kinds = _kinds(collector)
    assert kinds.count("active_visit") == len(rounds)
    assert kinds.count("active_return") == sum(r["returns"] for r in rounds)


def test_pose_head_trains_and_runs_end_to_end_on_the_smoke_budget(tmp_path):
    result = run_srlab("budget=smoke", "head=pose", "logger=none", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["episodes"] == 2 and len(r["per_episode"]) == 2
    # The trained networks are a pose head: no reached classifiers, a relative pose out.
    policy = load_policy(typed_config("budget=smoke", "head=pose"), tmp_path)
    assert policy.reach_head.kind == "pose"
    assert set(policy.heads) == {"stage", "reach_0", "reach_1"}
    assert not any(name.startswith("reached_") for name in policy.encoders)
    with torch.no_grad():
        out = policy(torch.zeros(3, 3, 64, 64))
    assert out["relative_pose"].shape == (3, 2, 4)
    # Its action and reached test are derived from that pose, not learnt apart.
    torch.testing.assert_close(out["action"], policy.reach_head.action(out["relative_pose"]))
    torch.testing.assert_close(out["reached_logits"],
                               policy.reach_head.reached_logit(out["relative_pose"]))


def test_multirun_writes_one_summary_table(tmp_path):
    result = run_srlab("-m", "budget=smoke", "logger=none", "collector=random,active", "seed=0,1",
                       "eval.videos=0", f"hydra.sweep.dir={tmp_path}", timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    table = (tmp_path / "summary.md").read_text()
    assert "| cup | active |" in table and "| cup | random |" in table
    with open(tmp_path / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and [row["seeds"] for row in rows] == ["0 1", "0 1"]


class _Constant:
    """Stands in for a round's networks: the same output for every image."""

    def __init__(self, action, reached_prob):
        self.action, self.reached_prob = np.asarray(action, float), reached_prob

    def predict(self, images):
        n = len(images)
        return {"action": np.tile(self.action, (n, 1, 1)), "reached_prob": np.full((n, 1), self.reached_prob)}


def test_relative_error_weighs_a_miss_by_how_close_the_bottleneck_is(world, tmp_path):
    cfg = typed_config("task=cup", "collector=active")
    _, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = ActiveCollector.from_config(cfg, task, robot, demo, TrajectoryStore(tmp_path))
    bottleneck = demo.bottleneck_poses[0]
    # Straight above the bottleneck, 3 cm and 15 cm: the label is "down" (saturated at both).
    poses = np.array([bottleneck + [0, 0, 0.03, 0], bottleneck + [0, 0, 0.15, 0]])
    images = np.zeros((2, 64, 64, 3), np.uint8)
    collector.model = _Constant([[0.0, 0.0, 0.0, 0.0]], 0.0)  # stands still, says "not there"
    relative = collector.errors(images, poses, 0)
    assert relative[0] > 4 * relative[1] > 0
    collector.cfg.error_metric = "absolute"
    absolute = collector.errors(images, poses, 0)
    np.testing.assert_allclose(absolute[0], absolute[1])
    # At the bottleneck a classifier that says "not there" is as wrong as it can be.
    collector.cfg.error_metric = "relative"
    at = collector.errors(images[:1], bottleneck[None], 0)
    assert at[0] >= 1.0


class _LeansOnOthers:
    """Says "down, not there" (right straight above the bottleneck) only while the other
    object's red patch is where the demo scene had it: a network that reaches relative to
    the other object."""

    def predict(self, images):
        there = images[:, 10:20, 10:20, 0].mean(axis=(1, 2)) > 200
        action = np.where(there[:, None], [0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0])
        return {"action": action[:, None, :], "reached_prob": np.zeros((len(images), 1))}


def test_shuffled_views_expose_a_network_that_leans_on_the_other_objects(world, tmp_path):
    cfg = typed_config("task=cup", "collector=active")
    _, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = ActiveCollector.from_config(cfg, task, robot, demo, TrajectoryStore(tmp_path))
    poses = np.array([demo.bottleneck_poses[0] + [0, 0, 0.03, 0]] * 4)
    images = np.full((4, 64, 64, 3), 90, np.uint8)
    images[:, 10:20, 10:20] = [230, 20, 20]
    segments = np.zeros((4, 64, 64), np.uint8)
    segments[:, 10:20, 10:20] = 1  # the other object; the rest is table
    collector.model = _LeansOnOthers()
    collector.cfg.shuffled_views = 0
    plain = collector.errors(images, poses, 0, segments, np.random.default_rng(0))
    collector.cfg.shuffled_views = 3
    shuffled = collector.errors(images, poses, 0, segments, np.random.default_rng(0))
    np.testing.assert_allclose(plain, 0.0, atol=1e-12)
    assert np.all(shuffled > 0.3)
    # A network that ignores the other objects errs the same on every view.
    collector.model = _Constant([[0.0, 0.0, -1.0, 0.0]], 0.0)
    np.testing.assert_allclose(collector.errors(images, poses, 0, segments,
                                                np.random.default_rng(0)), plain)


class _StandInCollector(ActiveCollector):
    """The active collector with stand-in networks that err most around one start pose,
    ``PEAK`` (an offset from the bottleneck), and less the further a pose is from it: nothing
    is trained, and the error of a visited candidate is this function of the pose the robot
    reached there. Keeps every set of candidates it visited: their poses and errors."""

    PEAK = np.array([0.15, -0.10, 0.08, 0.6])  # where random starts seldom are

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.visited = []  # per visit: (poses (n, 4), errors (n,))

    def train_round(self, stage, round_):
        return {}

    def offsets(self, poses, stage):
        offsets = poses - self.demo.bottleneck_poses[stage]
        offsets[:, 3] = wrap_angle(offsets[:, 3])
        return offsets

    def errors(self, images, poses, stage, segments=None, rng=None):
        low, high = self.box(stage)
        scaled = (self.offsets(poses, stage) - self.PEAK) / (0.3 * (high - low))
        return np.exp(-0.5 * (scaled ** 2).sum(axis=1))

    def _visit_by_returns(self, j, state, offsets, others):
        visited, errors = super()._visit_by_returns(j, state, offsets, others)
        self.visited.append((np.array([self.to_pose(j, o) for o in offsets[visited]]), errors))
        return visited, errors

    def _visit(self, j, state, poses, others, max_frames, rng):
        visited, errors = super()._visit(j, state, poses, others, max_frames, rng)
        self.visited.append((np.array([poses[k] for k in visited]), errors))
        return visited, errors


def _stand_in(world, root, *overrides):
    cfg = typed_config("task=stack", "task.stages=1", "budget=smoke", "collector=active",
                       "collector.random_cycles=2", "collector.max_rounds=1",
                       "collector.error_threshold=0", "collector.frames_per_stage=100000",
                       *overrides)
    _, task, robot = world("task=stack", "task.stages=1")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    collector = _StandInCollector.from_config(cfg, task, robot, demo, TrajectoryStore(root))
    return collector, collector.run()


def test_the_search_visits_starts_where_the_networks_err_more_than_at_random_ones(world, tmp_path):
    collector, _ = _stand_in(world, tmp_path, "collector.population=6", "collector.elites=2",
                             "collector.iterations=3")
    assert [len(errors) for _, errors in collector.visited] == [6, 6, 6]
    (_, first), _, (_, last) = collector.visited
    # The first population is drawn as random starts are (near and far); the search's last
    # one, drawn around the worst so far, errs more.
    assert last.mean() > 1.5 * first.mean()
    assert np.sort(np.concatenate([e for _, e in collector.visited[1:]]))[-1] > first.max()
    # Each candidate was visited: one recorded return from each, after the 2 random ones.
    assert len(collector.store.files()) == 2 + 18


def test_a_tour_returns_from_its_worst_candidates(world, tmp_path):
    collector, summary = _stand_in(world, tmp_path, "collector.visits=tour",
                                   "collector.population=6", "collector.elites=2",
                                   "collector.iterations=1", "collector.returns_per_round=2")
    [(poses, errors)] = collector.visited
    assert len(poses) == 6
    worst = set(np.argsort(errors)[-2:])
    starts = [collector.store.read(path)["poses"][0] for _, _, path in collector.store.files()
              if read_npz(path)[1].get("kind") == "active_return"]
    assert len(starts) == 2 and summary["rounds"][0]["returns"] == 2
    returned_from = set()
    for start in starts:
        gap = np.linalg.norm(poses[:, :3] - start[:3], axis=1)
        k = int(np.argmin(gap))
        assert gap[k] < 0.002 and abs(wrap_angle(poses[k, 3] - start[3])) < 0.01
        returned_from.add(k)
    assert returned_from == worst


def _frames_per_file(store, stage):
    return [read_npz(path)[1]["frames"] for j, _, path in store.files() if j == stage]


@pytest.mark.parametrize("collector_name", ["random", "active"])
def test_both_collectors_spend_the_same_frame_budget_per_stage(world, tmp_path, collector_name):
    """collector.frames_per_stage=N: at least N frames per stage, and the last trajectory is
    the one that reached N (the active collector's delta_err stop is off here: it may stop
    earlier by design)."""
    budget = 300
    overrides = ["task=cup", "budget=smoke", f"collector={collector_name}",
                 f"collector.frames_per_stage={budget}"]
    if collector_name == "active":
        overrides += ["collector.population=3", "collector.elites=2", "collector.iterations=1",
                      "collector.error_threshold=0", "collector.epochs_per_round=1"]
    cfg = typed_config(*overrides)
    _, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    store = TrajectoryStore(tmp_path)
    cls = ActiveCollector if collector_name == "active" else RandomCollector
    summary = cls.from_config(cfg, task, robot, demo, store).run()
    for stage in range(task.num_stages):
        frames = _frames_per_file(store, stage)
        assert sum(frames) == summary["sizes"][stage]["frames"] >= budget, stage
        assert sum(frames) - frames[-1] < budget, stage
