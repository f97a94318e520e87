"""The main job's phases from the command line, as a user runs them."""

import json
from pathlib import Path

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
    # The oracle solves every test configuration (tests/demonstration/test_oracle.py: >= 0.95 on each task).
    assert results["episodes"] == results["successes"] == 3 and results["method"] == "oracle"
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


def test_a_run_in_the_default_directory_resumes_from_the_directory_it_printed(tmp_path):
    first = run_srlab("phase=demo", "budget=smoke", "logger=none", "eval.videos=0", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    line = next(l for l in first.stdout.splitlines() if l.startswith("run directory: "))
    run_dir = str(Path(line.split()[2]).relative_to(tmp_path))
    assert run_dir.startswith("outputs/cup/") and (tmp_path / run_dir / "demo.npz").is_file()
    # The command the run was made with is repeated on it, and finishes it (phase=all).
    rest = run_srlab(f"resume={run_dir}", cwd=tmp_path)
    assert rest.returncode == 0, rest.stderr[-2000:]
    results = json.loads((tmp_path / run_dir / "results.json").read_text())
    assert results["budget"] == "smoke" and results["episodes"] == 2
    assert set(results["wall_time_s"]) == {"demo", "collect", "train", "eval"}
    assert [p.name for p in (tmp_path / "outputs" / "cup").iterdir()] == [run_dir.split("/")[-1]]
