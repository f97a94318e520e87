"""Sweeps on other engines: Hydra's submitit launcher (its local executor, as SLURM's but on
this machine) and Ray's give the same runs and summary as the default joblib one."""

import importlib.util
import json
from pathlib import Path

import pytest

from conftest import run_srlab

SWEEP = ("-m", "budget=smoke", "eval.videos=1", "seed=0,1")
JOBS = ("0", "1")
HAS_RAY = importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is not None


def _sweep(root: Path, *args: str) -> Path:
    """A two-job smoke sweep run from ``root/cwd`` with ``root/home`` as its home, one torch
    thread a job whatever the launcher (CPU kernels' sums depend on the thread count)."""
    (root / "cwd").mkdir(parents=True)
    (root / "home").mkdir()
    sweep_dir = root / "cwd" / "sweep"
    result = run_srlab(*SWEEP, *args, f"hydra.sweep.dir={sweep_dir}", cwd=root / "cwd",
                       timeout=600, env={"OMP_NUM_THREADS": "1", "HOME": str(root / "home")})
    assert result.returncode == 0, result.stderr[-3000:]
    return sweep_dir


def _same_runs(sweep_dir: Path, baseline: Path) -> None:
    """The same summary table (its CSV has no paths and no wall times; the markdown names the
    records behind the numbers by path) and, job by job, the same data and evaluation."""
    assert (sweep_dir / "summary.csv").read_text() == (baseline / "summary.csv").read_text()
    assert (sweep_dir / "summary.md").read_text().replace(str(sweep_dir), "<sweep>") == \
        (baseline / "summary.md").read_text().replace(str(baseline), "<sweep>")
    for job in JOBS:
        ours, theirs = (json.loads((d / job / "results.json").read_text())
                        for d in (sweep_dir, baseline))
        for key in ("seed", "dataset_fingerprint", "successes", "per_episode"):
            assert ours[key] == theirs[key], (job, key)
        assert ours["training"]["final_metrics"] == theirs["training"]["final_metrics"], job


@pytest.fixture(scope="module")
def joblib_sweep(tmp_path_factory):
    return _sweep(tmp_path_factory.mktemp("joblib"), "logger=none")


def test_a_submitit_sweep_gives_the_joblib_runs_and_summary(joblib_sweep, tmp_path):
    sweep_dir = _sweep(tmp_path, "logger=none", "hydra/launcher=submitit_local")
    _same_runs(sweep_dir, joblib_sweep)
    job_folders = sorted((sweep_dir / ".submitit").iterdir())
    assert len(job_folders) == len(JOBS)
    for folder in job_folders:  # (each job's submitit files named by its own id)
        assert all(f.name.startswith(folder.name) for f in folder.iterdir()), folder


@pytest.mark.skipif(not HAS_RAY, reason="hydra-ray-launcher not installed (pip install -e '.[cluster]')")
def test_a_ray_sweep_gives_the_joblib_runs_and_summary(joblib_sweep, tmp_path):
    # (hydra/launcher=ray_local: a Ray instance started and stopped by the sweep itself)
    _same_runs(_sweep(tmp_path, "logger=none", "hydra/launcher=ray_local"), joblib_sweep)


@pytest.mark.parametrize("launcher,message", [
    ("nope", "hydra/launcher=nope: unknown launcher; valid: "),
    *([] if HAS_RAY else [("ray_local", "hydra/launcher=ray_local: Hydra's 'ray' launcher is not "
                           "installed")]),
])
def test_a_launcher_that_cannot_run_is_one_line(tmp_path, launcher, message):
    result = run_srlab(*SWEEP, f"hydra/launcher={launcher}", f"hydra.sweep.dir={tmp_path / 's'}")
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert result.stderr.startswith(f"srlab: error: {message}")
    assert not (tmp_path / "s").exists()
