"""Sweeps on other engines: Hydra's submitit launcher (its local executor, as SLURM's but on
this machine) and Ray's give the same runs and summary as the default joblib one; no two jobs
of a sweep write the same file; every wandb run of a sweep joins one group with its config."""

import importlib.util
import json
from pathlib import Path

import pytest

from conftest import run_srlab

SWEEP = ("-m", "budget=smoke", "eval.videos=1", "seed=0,1")
JOBS = ("0", "1")
# Beside the job directories, the launching command's files (submitit's launcher adds each
# job's .submitit/<job id>/: checked above).
SWEEP_FILES = {"multirun.yaml", "summary.md", "summary.csv"}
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
    # (beside them submitit leaves its folder template, "%j", empty)
    job_folders = [f for f in (sweep_dir / ".submitit").iterdir() if any(f.iterdir())]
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


@pytest.fixture(scope="module")
def wandb_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("wandb")
    return root, _sweep(root, "logger=wandb")


def test_every_file_of_a_sweep_is_written_by_one_job(wandb_sweep):
    root, sweep_dir = wandb_sweep
    files = [p for p in sweep_dir.rglob("*") if not p.is_dir()]
    jobs = {job: [p for p in files if p.relative_to(sweep_dir).parts[0] == job] for job in JOBS}
    shared = {p.name for p in files if len(p.relative_to(sweep_dir).parts) == 1}
    # Each job's files under its own directory; beside them only the launcher's, once.
    assert shared == SWEEP_FILES and sum(map(len, jobs.values())) + len(shared) == len(files)
    for job, own in jobs.items():
        assert any(p.match("wandb/offline-run-*/run-*.wandb") for p in own), job
        for path in own:
            # No file shared through a link: a symbolic one points into its own job.
            assert path.is_symlink() or path.stat().st_nlink == 1, path
            if path.is_symlink():
                assert path.resolve().is_relative_to((sweep_dir / job).resolve()), path
        # Job k's records are job k's: the seed its own overrides gave it.
        overrides = next((sweep_dir / job / ".hydra").glob("*/overrides.yaml")).read_text()
        seed = json.loads((sweep_dir / job / "results.json").read_text())["seed"]
        assert f"seed={seed}" in overrides
    # The sweep's own files: its config before any job starts, its summary once all are done.
    writes = [p.lstat().st_mtime for own in jobs.values() for p in own]
    assert (sweep_dir / "multirun.yaml").stat().st_mtime <= min(writes)
    assert min((sweep_dir / name).stat().st_mtime for name in ("summary.md", "summary.csv")) \
        >= max(writes)
    # Nothing in the directory the command ran from (a MUJOCO_LOG.TXT, ./wandb, lightning_logs);
    # at home only tools' caches (matplotlib's fonts, wandb-core's debug logs: README).
    assert [p.name for p in (root / "cwd").iterdir()] == ["sweep"]
    assert {p.name for p in (root / "home").iterdir()} <= {".cache", ".config"}


def _wandb_records(path: Path):
    """The records of a wandb transaction log (``run-<id>.wandb``): a header, then LevelDB log
    records in 32 KiB blocks, each a protobuf ``Record`` or pieces of one."""
    from wandb.proto import wandb_internal_pb2

    data = path.read_bytes()
    assert data[:4] == b":W&B"
    pos, block, pending = 7, 32768, b""
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # (a block's tail too short for a header is padding)
            pos += block - pos % block
            continue
        length, kind = int.from_bytes(data[pos + 4:pos + 6], "little"), data[pos + 6]
        pending += data[pos + 7:pos + 7 + length]
        pos += 7 + length
        if kind in (1, 4):  # a full record, or the last piece of one
            yield wandb_internal_pb2.Record.FromString(pending)
            pending = b""


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # (wandb's opentelemetry import)
def test_every_run_of_a_sweep_goes_to_one_wandb_group_with_its_config(wandb_sweep):
    _, sweep_dir = wandb_sweep
    runs = {}
    for job in JOBS:
        (log,) = (sweep_dir / job / "wandb").glob("offline-run-*/run-*.wandb")
        config, run = {}, None
        for record in _wandb_records(log):
            kind = record.WhichOneof("record_type")
            if kind == "run":
                run = record.run
            if kind in ("run", "config"):
                items = (record.run if kind == "run" else record).config.update
                config.update({item.key: json.loads(item.value_json) for item in items})
        runs[job] = run, config
    groups = {run.run_group for run, _ in runs.values()}
    assert groups == {sweep_dir.name}  # (no experiment: the sweep directory's name alone)
    for job, (run, config) in runs.items():
        assert run.job_type == "self_replay"
        assert set(run.tags) == {"task=cup", "method=self_replay", "collector=active",
                                 "budget=smoke"}
        # The whole config, flattened: the keys a dashboard groups by, and the rest.
        assert config["task.name"] == "cup" and config["method.name"] == "self_replay"
        assert config["seed"] == int(job) and config["collector.name"] == "active"
        assert config["budget.batch_size"] == 32 and "eval.lighting.moved" in config


def test_a_run_of_its_own_has_no_group(tmp_path):
    from srlab.learning.train import sweep_group

    (tmp_path / "run").mkdir()
    assert sweep_group(tmp_path / "run") is None
    (tmp_path / "multirun.yaml").write_text(
        "hydra:\n  runtime:\n    choices:\n      experiment: self_replay_table\n")
    assert sweep_group(tmp_path / "run") == f"self_replay_table-{tmp_path.name}"
