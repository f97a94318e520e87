"""The report (``python -m srlab.report``): a page per experiment from its sweep's runs, every
cell of the sweep present (measured or saying it is not), the paper beside ours, runs of
another world and incomplete runs listed but not mixed in, and every plot a PNG that opens.

The runs are synthetic: results.json and evals/<NNN>/record.json as the app writes them."""

import json
import re

import pytest
from matplotlib.image import imread

from srlab.evaluation.results import wilson_interval
from srlab.sim.world import world_fingerprint
from srlab.tools.report import main

from conftest import run_srlab

EPISODES = 20


def _run(path, experiment, task, seed, successes, *, overrides=(), config=None, world="here",
         evaluated=True, collector="active"):
    """A finished run of ``task`` with ``successes`` of EPISODES; ``world``: "here" (this
    checkout's), None (made before runs recorded one) or a fingerprint."""
    path.mkdir(parents=True)
    frames = {"0": 400 + 10 * seed, "1": 380}
    results = {
        "task": task, "method": f"self_replay_{collector}", "collector": collector,
        "network": "dsae", "head": "pose_log", "seed": seed, "budget": "default",
        "overrides": ([f"experiment={experiment}"] if experiment else [])
                     + [*overrides, f"seed={seed}", "logger=csv"],
        "config": {"task": {"name": task, **(config or {})}, "collector": {"name": collector},
                   "method": {"name": "self_replay"}, "eval": {"seed": 1000}},
        "demo": {"steps": 200, "bottleneck_poses": [[0.0] * 4] * (config or {}).get("stages", 2)},
        "dataset_size_per_stage": frames, "collection": {"frames": sum(frames.values())}}
    if world is not None:
        results["world"] = world_fingerprint(task) if world == "here" else world
    effort = {"demonstrations": 1, "operator_demo_s": 10.0, "resets": 1,
              "supervised_exploration_s": 0.0, "robot_collection_s": 800.0,
              "datapoints": 700 + 10 * seed}
    if evaluated:
        kinds = ["fired_outside_tolerance", "reach_timeout"]
        per_episode = [{"success": i < successes, "first_failure": None if i < successes else
                        {"kind": kinds[i % 2], "stage": 1}} for i in range(EPISODES)]
        record = {"kind": "eval", "episodes": EPISODES, "successes": successes,
                  "success_rate": successes / EPISODES, "eval_seed": 1000, "controller": {},
                  "perturbations": {"distractors": 0, "lighting_moved": False,
                                    "disturbance": False},
                  "per_episode": per_episode, "effort": effort, "world": results.get("world"),
                  "test_time_config": {"eval.distractors": 0, "eval.seed": 1000,
                                       "network.yaw_prior": "turn_first",
                                       "network.replay_agree": "held",
                                       "network.grasp_check_mm": 2.0}}
        (path / "evals" / "000").mkdir(parents=True)
        (path / "evals" / "000" / "record.json").write_text(json.dumps(record))
        results.update({k: record[k] for k in ("episodes", "successes", "success_rate",
                                               "per_episode", "eval_seed", "effort")})
    (path / "results.json").write_text(json.dumps(results))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two experiments' sweeps and a run of none; returns (root, paths to give the report)."""
    root = tmp_path_factory.mktemp("report")
    # (job folders numbered from 0 in each sweep, as Hydra's)
    stages = root / "sweeps" / "stack_stages" / "2026-12-18_10-00-00"
    job = iter(range(100))
    for seed, k in ((0, 20), (1, 19), (2, 18)):
        _run(stages / str(next(job)), "stack_stages", "stack", seed, k,
             overrides=["task.stages=1"], config={"stages": 1})
    for seed, k in ((0, 16), (1, 18)):
        _run(stages / str(next(job)), "stack_stages", "stack", seed, k,
             overrides=["task.stages=2"], config={"stages": 2})
    failed = stages / str(next(job))
    failed.mkdir()
    (failed / "error.json").write_text(json.dumps({
        "job": 5, "overrides": ["experiment=stack_stages", "task.stages=2", "seed=2"],
        "error": "the operator's demo of 'stack' (seed 2) did not succeed"}))
    # 4 stages: only a run made in another version of the stack scene
    _run(stages / str(next(job)), "stack_stages", "stack", 0, 3, overrides=["task.stages=4"],
         config={"stages": 4}, world="0123456789ab")

    table = root / "sweeps" / "self_replay_table" / "2026-12-18_11-00-00"
    job = iter(range(100))
    for seed, k in ((0, 18), (1, 17), (2, 19)):
        _run(table / str(next(job)), "self_replay_table", "cup", seed, k,
             overrides=["task=cup", "collector=active"])
    _run(table / str(next(job)), "self_replay_table", "cup", 0, 12,
         overrides=["task=cup", "collector=random"], collector="random")
    _run(table / str(next(job)), "self_replay_table", "cup", 1, 0,
         overrides=["task=cup", "collector=random"], collector="random", evaluated=False)
    _run(table / str(next(job)), "self_replay_table", "fork", 0, 11,
         overrides=["task=fork", "collector=active"], world=None)  # from before worlds
    killed = table / str(next(job))  # a job that left only Hydra's record
    (killed / ".hydra" / "2026-12-18_11-30-00-000000").mkdir(parents=True)
    (killed / ".hydra" / "2026-12-18_11-30-00-000000" / "overrides.yaml").write_text(
        "- experiment=self_replay_table\n- task=fork\n- collector=random\n- seed=2\n")

    other = _run(root / "outputs" / "cup" / "2026-12-18_12-00-00", None, "cup", 0, 15,
                 overrides=["collector=random"], collector="random")
    (root / "empty").mkdir()
    return root, [root / "sweeps", other, root / "empty"]


@pytest.fixture(scope="module")
def report(runs):
    root, paths = runs
    out = root / "report"
    result = run_srlab(*map(str, paths), "--out", str(out), module="srlab.report")
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def _table_line(text, start):
    """The one line of the page's first table (or the index's) that starts with ``start``."""
    text = text.split("## First failures")[0]
    lines = [line for line in text.splitlines() if line.startswith(start)]
    assert len(lines) == 1, (start, lines)
    return lines[0]


def _ci(successes, n):
    low, high = wilson_interval(successes, n)
    return f"[{low:.2f}, {high:.2f}]"


def test_a_cell_measured_on_every_seed_has_its_statistics_and_the_papers_number(report):
    text = (report / "stack_stages.md").read_text()
    assert "Cells measured: 2 of 3." in text
    # task.stages | method | evaluation | budget | overrides | test set | seeds | per seed |
    # mean | std | CI | paper | notes
    assert _table_line(text, "| 1 | active |") == (
        f"| 1 | active | - | default | - | 1000 x 20 | 0, 1, 2 | 1.00, 0.95, 0.90 | 0.95 | "
        f"0.04 | {_ci(57, 60)} | 1.00 | - |")


def test_a_cell_short_of_a_seed_names_it_and_why(report):
    line = _table_line((report / "stack_stages.md").read_text(), "| 2 | active |")
    assert "| 0, 1 | 0.80, 0.90 | 0.85 | 0.05 |" in line and "| 0.90 |" in line
    assert "seed 2: failed: the operator's demo of 'stack' (seed 2) did not succeed" in line


def test_a_cell_without_a_measurement_says_so_and_keeps_the_paper(report):
    text = (report / "stack_stages.md").read_text()
    line = _table_line(text, "| 4 | active |")
    assert "| not yet measured | not yet measured |" in line and "| 0.73 |" in line
    assert "seeds 1, 2: no run; seed 0: another world: world 0123456789ab; this checkout's " \
        "stack is" in line
    assert "| 0.15 |" not in text  # the other world's 3 of 20: not mixed in


def test_runs_of_another_world_and_incomplete_runs_are_listed_with_their_dirs(runs, report):
    root, _ = runs
    stages = (report / "stack_stages.md").read_text()
    sweep = root / "sweeps" / "stack_stages" / "2026-12-18_10-00-00"
    assert (f"- {sweep / '6'}: world 0123456789ab; this checkout's stack is "
            f"{world_fingerprint('stack')}") in stages
    assert f"- {sweep / '5'}: failed: the operator's demo of 'stack'" in stages
    table = (report / "self_replay_table.md").read_text()
    sweep = root / "sweeps" / "self_replay_table" / "2026-12-18_11-00-00"
    assert f"- {sweep / '5'}: no world recorded (made before runs recorded one)" in table
    assert f"- {sweep / '4'}: not evaluated yet (has: demo, collection)" in table
    assert f"- {sweep / '6'}: no results.json yet" in table
    fork_active = _table_line(table, "| fork | active |")
    assert "not yet measured" in fork_active and "seed 0: another world: no world recorded" \
        in fork_active
    fork_random = _table_line(table, "| fork | random |")
    assert "seed 2: no results.json" in fork_random and "seeds 0, 1: no run" in fork_random
    cup_random = _table_line(table, "| cup | random |")
    assert "| 0 | 0.60 |" in cup_random and "seed 1: not evaluated yet" in cup_random


def test_every_cell_of_the_sweep_is_in_the_table_and_the_table_one_form(report):
    table = (report / "self_replay_table.md").read_text()
    tasks = ("cup", "fork", "stack", "cut", "insert", "push", "pan", "hammer")
    for task in tasks:
        for collector in ("active", "random"):
            _table_line(table, f"| {task} | {collector} |")
    assert "Cells measured: 2 of 16." in table
    active = _table_line(table, "| active | 0.90 (0.88) |")
    assert active.count("not yet measured") == 7 and "not yet measured (0.73)" in active
    index = (report / "README.md").read_text()
    assert active in index and "| [stack_stages](stack_stages.md) | 2 of 3 | 5 | 1 | 1 |" in index
    assert "empty: no run directory in it" in index


def test_runs_of_no_experiment_are_on_a_page_of_their_own(report):
    text = (report / "other_runs.md").read_text()
    assert "| cup | random | dsae | pose_log | default | - | - | 1000 x 20 | 0 | 0.75 | 0.75 |" \
        in text


def test_every_plot_the_pages_name_is_a_png_that_opens(report):
    for page in ("stack_stages", "self_replay_table", "other_runs"):
        text = (report / f"{page}.md").read_text()
        plots = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
        assert len(plots) == 5, page
        for plot in plots:
            image = imread(report / plot)
            assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100, plot
    # the other run has every plot's data (effort, frames per stage, first failures)
    assert "(no data" not in (report / "other_runs.md").read_text()


def test_any_world_mixes_the_other_worlds_runs_in_marked(runs, tmp_path):
    _, paths = runs
    main([*map(str, paths), "--out", str(tmp_path), "--any-world"])
    line = _table_line((tmp_path / "stack_stages.md").read_text(), "| 4 | active |")
    assert "| 0 | 0.15 |" in line and "1 run(s) from another world (--any-world)" in line
    assert ("### Mixed in from another world version of the task (--any-world)\n\n"
            f"- {paths[0] / 'stack_stages' / '2026-12-18_10-00-00' / '6'}: world 0123456789ab") \
        in (tmp_path / "stack_stages.md").read_text()


def test_an_efficiency_curve_joins_a_methods_numbers_of_demos_and_a_plot_without_data_says_so(
        tmp_path):
    from srlab.tools.report_plots import (
        efficiency_operator_time, method_family, success_against_frames,
    )

    assert method_family({"series": "bc_20"}) == method_family({"series": "bc_1"}) == "bc"
    assert method_family({"series": "ril_10, task.stages=2"}) == "ril, task.stages=2"
    items = []
    for demos, successes in ((1, 2), (20, 12)):
        effort = {"demonstrations": demos, "operator_demo_s": 10.0 * demos, "datapoints": 100}
        entry = {"results": {}, "evaluation_record": {"effort": effort}}
        row = {"mean": successes / 20, "wilson_95": wilson_interval(successes, 20),
               "evaluation": "-", "entries": [entry]}
        items.append({"task": "cup", "series": f"bc_{demos}", "row": row, "paper": None})
    assert efficiency_operator_time(items, tmp_path / "time.png") is None  # drawn
    why = success_against_frames(items, tmp_path / "frames.png")  # BC collects no frames
    assert why == "no measured cell records frames per stage"
    for name in ("time.png", "frames.png"):
        assert imread(tmp_path / name).ndim == 3


def test_a_cell_expects_the_controller_settings_its_config_sets_against_the_present_defaults():
    from srlab.tools.report_cells import expected_cell

    assert expected_cell("self_replay_table", {"collector": "active"})["evaluation"] == "-"
    cell = expected_cell("self_replay_table", {"collector": "active", "network.yaw_prior": "none"})
    assert cell["evaluation"] == "network.yaw_prior=none" and cell["paper"] is None


def test_a_row_made_at_an_old_default_is_not_a_cells_own_measurement():
    from srlab.tools.report_cells import own_overrides, row_series

    row = {"overrides": "experiment=self_replay_table", "made_with": "network.shuffle_others=0.8",
           "method": "active", "evaluation": "-", "budget": "default", "test_set": "1000 x 20"}
    assert own_overrides(row, ()) == "made with network.shuffle_others=0.8"
    assert own_overrides({**row, "made_with": ""}, ()) == ""
    assert row_series(row) == "active, made with network.shuffle_others=0.8, test set 1000 x 20"
