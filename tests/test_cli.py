"""The main job's phases from the command line, as a user runs them."""

import json

from conftest import run_srlab


def test_demo_phase_writes_the_demo_and_results(tmp_path):
    result = run_srlab("phase=demo", "task=cup", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["task"] == "cup" and results["demo"]["file"] == "demo.npz"
    assert len(results["demo"]["bottleneck_poses"]) == 2
    assert (tmp_path / "demo.npz").is_file()


def test_oracle_phase_reports_a_success_rate(tmp_path):
    result = run_srlab("phase=oracle", "task=cup", "eval.episodes=3", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 0, result.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["episodes"] == 3 and results["success_rate"] >= 2 / 3
    low, high = results["wilson_95"]
    assert 0 <= low <= results["success_rate"] <= high <= 1
    assert len(results["oracle"]["per_episode"]) == 3


def test_a_corrupt_demo_file_is_refused_in_one_line(tmp_path):
    (tmp_path / "demo.npz").write_bytes(b"not a zip")
    result = run_srlab("phase=oracle", "task=cup", "eval.episodes=1", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("srlab: error:") and "demo.npz" in last and "corrupt" in last
    assert "Traceback" not in result.stderr
