"""The cross-run summary groups seeds and computes their statistics."""

import json

import pytest

from srlab.summary import load_runs, markdown, summary_rows


def _run(path, task, seed, successes, episodes=20):
    path.mkdir()
    (path / "results.json").write_text(json.dumps({
        "task": task, "collector": "random", "network": "dsae", "budget": "default",
        "seed": seed, "method": "self_replay_random", "successes": successes,
        "episodes": episodes, "success_rate": successes / episodes}))
    return path


def test_summary_over_seeds(tmp_path):
    dirs = [_run(tmp_path / f"cup{s}", "cup", s, k) for s, k in [(0, 20), (1, 16), (2, 18)]]
    dirs.append(_run(tmp_path / "stack0", "stack", 0, 10))
    rows = summary_rows(load_runs(dirs))
    cup = next(r for r in rows if r["task"] == "cup")
    assert cup["seeds"] == [0, 1, 2] and cup["episodes"] == 60
    assert cup["mean"] == pytest.approx(0.9) and cup["std"] == pytest.approx(0.0816, abs=1e-3)
    assert cup["wilson_95"][0] < 0.9 < cup["wilson_95"][1]
    assert cup["paper"] == pytest.approx(0.83)
    table = markdown(rows)
    assert ("| cup | random | dsae | velocity | default | - | 0, 1, 2 | 1.00, 0.80, 0.90 | 0.90 |"
            in table)


def test_summary_groups_by_the_other_overrides(tmp_path):
    dirs = []
    for value, k in (("0", 10), ("0.8", 18)):
        for seed in (0, 1):
            path = _run(tmp_path / f"s{value}_{seed}", "cup", seed, k)
            r = json.loads((path / "results.json").read_text())
            r["overrides"] = [f"network.shuffle_others={value}", f"seed={seed}", "task=cup"]
            (path / "results.json").write_text(json.dumps(r))
            dirs.append(path)
    rows = summary_rows(load_runs(dirs))
    assert [r["overrides"] for r in rows] == ["network.shuffle_others=0", "network.shuffle_others=0.8"]
    assert [r["seeds"] for r in rows] == [[0, 1], [0, 1]]
    assert [r["mean"] for r in rows] == [0.5, 0.9]
