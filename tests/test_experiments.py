"""The ``experiment`` group: every file composes, every job of its sweep composes, and one job
of each runs on the smoke budget through the multirun path a user takes."""

import json
import re

import pytest
from matplotlib.image import imread
from omegaconf import OmegaConf

from srlab.config import CONF_DIR, compose_config, group_options, validate
from srlab.tools.report import SMOKE_NOTE

from conftest import SMOKE_RUN, run_srlab

EXPERIMENTS = group_options("experiment")
# One job of each sweep: the command line names it, and Hydra's sweeper lets a key given there
# replace the experiment's own list.
ONE_JOB = {
    "self_replay_table": ("task=cup", "collector=random", "seed=0"),
    "stack_stages": ("task.stages=1", "seed=0"),
    "oracle_check": ("task=cup",),
    "perturbations": ("task=cup", "eval.distractors=4", "eval.lighting.moved=false", "seed=0"),
    "servo_table": ("task=cup", "method=sift", "seed=0"),
    "bc_table": ("task=cup", "method=ril", "method.demos=1", "seed=0"),
    "ril_stack_stages": ("task.stages=1", "method.demos=1", "seed=0"),
    "ddpgfd_table": ("task=cup", "seed=0"),
    "interaction_table": ("task=cup", "eval.interaction=learned", "seed=0"),
    "disturbance": ("task=cup", "seed=0"),
    "frames_curve": ("task=cup", "collector=random", "budget.trajectories_per_stage=2", "seed=0"),
    "efficiency": ("task=cup", "method=lmp", "method.demos=1", "seed=0"),
}
# What each experiment itself sets, beyond the defaults (checked in its smoke job's record).
SETS = {"self_replay_table": {}, "stack_stages": {"task.name": "stack"},
        "oracle_check": {"phase": "oracle", "method": "oracle"}, "perturbations": {},
        "servo_table": {}, "bc_table": {}, "ril_stack_stages": {"task.name": "stack"},
        "ddpgfd_table": {"method": "ddpgfd"}, "interaction_table": {},
        "disturbance": {"eval.disturbance": True}, "frames_curve": {}, "efficiency": {}}


def _sweep(name: str) -> dict[str, list[str]]:
    params = OmegaConf.load(CONF_DIR / "experiment" / f"{name}.yaml").hydra.sweeper.params
    return {str(k): str(v).split(",") for k, v in params.items()}


def test_every_experiment_has_a_smoke_job():
    assert EXPERIMENTS and sorted(ONE_JOB) == sorted(SETS) == EXPERIMENTS


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_job_of_every_experiment_composes(name):
    base = validate(compose_config([f"experiment={name}"]))
    assert base.eval.seed == 1000  # the report set, never the development one
    for key, values in _sweep(name).items():
        for value in values:
            validate(compose_config([f"experiment={name}", f"{key}={value}"]))


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_one_job_of_each_experiment_runs_on_the_smoke_budget(name, tmp_path):
    result = run_srlab("-m", f"experiment={name}", *SMOKE_RUN, "eval.episodes=2",
                       f"hydra.sweep.dir={tmp_path}", *ONE_JOB[name])
    assert result.returncode == 0, result.stderr[-2000:]
    jobs = [p for p in tmp_path.iterdir() if p.is_dir() and (p / "results.json").exists()]
    assert len(jobs) == 1
    record = json.loads((jobs[0] / "results.json").read_text())
    assert f"experiment={name}" in record["overrides"]
    assert record["config"]["eval"]["seed"] == 1000
    for override in ONE_JOB[name]:
        key, value = override.split("=")
        node = record["config"]
        for part in key.split("."):
            node = node[part]
        shown = str(node["name"] if isinstance(node, dict) else node)  # a group: its name
        assert shown.lower() == value.lower()  # (booleans: False for false)
    for key, value in SETS[name].items():
        node = record if key == "method" else record["config"]
        for part in key.split("."):
            node = node[part]
        assert node == value, key
    assert (tmp_path / "summary.md").exists()
    # the report builds from the sweep: the job's measurement on its experiment's page, every
    # plot the page names a PNG that opens
    out = tmp_path.parent / f"{tmp_path.name}_report"
    report = run_srlab(str(tmp_path), "--out", str(out), module="srlab.report")
    assert report.returncode == 0, report.stderr[-2000:]
    page = (out / f"{name}.md").read_text()
    assert f"- {jobs[0]}: evals/000 (" in page and SMOKE_NOTE in page
    plots = re.findall(r"!\[[^]]*\]\(([^)]+)\)", page)
    assert len(plots) == 5 and all(imread(out / p).ndim == 3 for p in plots)
