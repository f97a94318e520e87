"""An interrupted training, resumed, ends with the same networks and the same evaluation as an
uninterrupted one (Ctrl-C and SIGKILL alike)."""

import json
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch

from conftest import run_srlab

# 4 epochs of 11 batches: long enough to interrupt after the first epoch's checkpoint.
TRAIN = ("budget=smoke", "logger=none", "budget.epochs=4", "eval.videos=0")
ONE_CORE = {"OMP_NUM_THREADS": "1"}  # the same arithmetic in every process


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """A run directory with its demo and dataset, not yet trained."""
    run_dir = tmp_path_factory.mktemp("resume") / "collected"
    for phase in ("demo", "collect"):
        result = run_srlab(f"phase={phase}", *TRAIN, f"hydra.run.dir={run_dir}", env=ONE_CORE)
        assert result.returncode == 0, result.stderr[-2000:]
    return run_dir


@pytest.fixture(scope="module")
def uninterrupted(collected, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("resume") / "uninterrupted"
    shutil.copytree(collected, run_dir)
    result = run_srlab(*TRAIN, f"hydra.run.dir={run_dir}", env=ONE_CORE)
    assert result.returncode == 0, result.stderr[-2000:]
    return run_dir


def _weights(run_dir):
    return torch.load(run_dir / "policy.ckpt", map_location="cpu", weights_only=False)["state_dict"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "sigkill"])
def test_resumed_training_ends_with_the_same_weights_and_evaluation(collected, uninterrupted,
                                                                      tmp_path, sig):
    run_dir = tmp_path / "run"
    shutil.copytree(collected, run_dir)
    proc = subprocess.Popen([sys.executable, "-m", "srlab", *TRAIN, f"hydra.run.dir={run_dir}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**__import__("os").environ, **ONE_CORE})
    resume = run_dir / "checkpoints" / "last.ckpt"
    deadline = time.time() + 120
    while not resume.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.01)
    assert resume.exists() and proc.poll() is None, "the signal must land during training"
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert not (run_dir / "policy.ckpt").exists() and resume.exists(), stderr[-2000:]
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert f"python -m srlab resume={run_dir}" in stderr and "Traceback" not in stderr

    result = run_srlab(f"resume={run_dir}", env=ONE_CORE)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "training resumes from" in result.stdout
    expected, got = _weights(uninterrupted), _weights(run_dir)
    assert expected.keys() == got.keys()
    for name in expected:
        assert torch.equal(expected[name], got[name]), name
    a = json.loads((uninterrupted / "results.json").read_text())
    b = json.loads((run_dir / "results.json").read_text())
    assert a["per_episode"] == b["per_episode"]
    assert a["training"]["final_metrics"] == b["training"]["final_metrics"]
    assert not (run_dir / "checkpoints").exists()
