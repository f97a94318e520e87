"""The cross-run summary groups seeds and computes their statistics."""

import json

import pytest

from srlab.config.test_time import TEST_TIME_BEFORE
from srlab.evaluation.summary import load_runs, markdown, notes, render, summary_rows


def _run(path, task, seed, successes, episodes=20):
    path.mkdir()
    (path / "results.json").write_text(json.dumps({
        "task": task, "collector": "random", "network": "dsae", "budget": "default",
        "seed": seed, "method": "self_replay_random", "successes": successes,
        "episodes": episodes, "success_rate": successes / episodes, "eval_seed": 1000}))
    return path


def test_summary_over_seeds(tmp_path):
    dirs = [_run(tmp_path / f"cup{s}", "cup", s, k) for s, k in [(0, 20), (1, 16), (2, 18)]]
    dirs.append(_run(tmp_path / "stack0", "stack", 0, 10))
    rows = summary_rows(load_runs(dirs).entries)
    cup = next(r for r in rows if r["task"] == "cup")
    assert cup["seeds"] == [0, 1, 2] and cup["episodes"] == 60
    assert cup["mean"] == pytest.approx(0.9) and cup["std"] == pytest.approx(0.0816, abs=1e-3)
    assert cup["wilson_95"][0] < 0.9 < cup["wilson_95"][1]
    assert cup["paper"] == pytest.approx(0.83)
    table = markdown(rows)
    assert ("| cup | random | dsae | velocity | default | - | - | 1000 x 20 | 0, 1, 2 | 1.00, 0.80, "
            "0.90 | 0.90 |" in table)


def test_summary_groups_by_the_other_overrides(tmp_path):
    dirs = []
    for value, k in (("0", 10), ("0.8", 18)):
        for seed in (0, 1):
            path = _run(tmp_path / f"s{value}_{seed}", "cup", seed, k)
            r = json.loads((path / "results.json").read_text())
            r["overrides"] = [f"network.shuffle_others={value}", f"seed={seed}", "task=cup"]
            (path / "results.json").write_text(json.dumps(r))
            dirs.append(path)
    rows = summary_rows(load_runs(dirs).entries)
    assert [r["overrides"] for r in rows] == ["network.shuffle_others=0", "network.shuffle_others=0.8"]
    assert [r["seeds"] for r in rows] == [[0, 1], [0, 1]]
    assert [r["mean"] for r in rows] == [0.5, 0.9]


def test_stack_with_fewer_stages_is_set_beside_the_papers_stages_experiment(tmp_path):
    dirs = []
    for stages, k in ((1, 20), (2, 19), (4, 17)):
        path = _run(tmp_path / f"stack{stages}", "stack", 0, k)
        r = json.loads((path / "results.json").read_text())
        r["collector"], r["method"] = "active", "self_replay_active"
        r["overrides"] = ["task=stack"] + ([f"task.stages={stages}"] if stages != 4 else [])
        r["demo"] = {"bottleneck_poses": [[0.0] * 4] * stages}
        (path / "results.json").write_text(json.dumps(r))
        dirs.append(path)
    rows = summary_rows(load_runs(dirs).entries)
    paper = {r["overrides"]: r["paper"] for r in rows}
    # the stages experiment's 100/90 for 1 and 2 stages; Table 1's 73 for the full task
    assert paper == {"task.stages=1": 1.0, "task.stages=2": 0.9, "": 0.73}


def _record(run_dir, number, successes, episodes=20, **settings):
    path = run_dir / "evals" / f"{number:03d}"
    path.mkdir(parents=True)
    (path / "record.json").write_text(json.dumps({
        "kind": "eval", "episodes": episodes, "successes": successes, "eval_seed": 1000,
        "success_rate": successes / episodes, "controller": {},
        "perturbations": {"distractors": 0, "lighting_moved": False, "disturbance": False,
                          **settings}}))


def test_summary_reads_every_evaluation_record_and_names_the_one_behind_each_number(tmp_path):
    runs = [_run(tmp_path / f"cup{s}", "cup", s, 0) for s in (0, 1)]
    for run, k in zip(runs, (20, 18)):
        _record(run, 0, k)  # the main evaluation (results.json's own numbers are not used)
        _record(run, 1, k - 4, distractors=4)
    _record(runs[0], 2, 19)  # a re-evaluation with the same settings: it supersedes 000
    found = load_runs(runs)
    rows = summary_rows(found.entries)
    assert [(r["evaluation"], r["rates"]) for r in rows] == [("-", [0.95, 0.9]),
                                                             ("distractors=4", [0.8, 0.7])]
    assert rows[0]["paper"] == pytest.approx(0.83) and rows[1]["paper"] is None
    text = notes(found)
    assert f"{runs[0]}: evals/002 (random, -, test set 1000 x 20)" in text
    assert f"{runs[0]}: evals/001 (random, distractors=4, test set 1000 x 20)" in text
    assert f"Superseded by a later evaluation with the same settings (not shown):\n- {runs[0]}: evals/000" in text


def test_successes_are_counted_by_the_largest_turn_an_episode_began_a_stage_with(tmp_path):
    run = _run(tmp_path / "fork0", "fork", 0, 0)
    _record(run, 0, 2, episodes=4)
    path = run / "evals" / "000" / "record.json"
    record = json.loads(path.read_text())
    record["per_episode"] = [{"success": ok, "start_turn_deg": turns} for ok, turns in (
        (True, [10.0, -30.0]), (True, [5.0, 60.0]), (False, [-20.0, -100.0]), (False, [2.0, 44.9]))]
    path.write_text(json.dumps(record))
    found = load_runs([run])
    rows = summary_rows(found.entries)
    assert rows[0]["turns"] == {"0-45": [1, 2], "45-90": [1, 1], "90-180": [0, 1]}
    assert "| fork | random | - | - | 1000 x 4 | 1/2 | 1/1 | 0/1 |" in render(found)


# -- evaluation labels: the controller settings against the present defaults -------------------
PRESENT = {"network.yaw_prior": "turn_first", "network.yaw_prior_within_deg": 15.0,
           "network.reached_threshold": None, "network.stage_gate": True,
           "network.replay_agree": "held", "network.grasp_check_mm": 2.0,
           "head.reached_threshold": 0.9}


def _before(*given, **changed) -> str:
    """The label of a run made before the keys of TEST_TIME_BEFORE were added, evaluated
    without setting them (but ``given`` ones at the present default), ``changed`` besides."""
    parts = {**{k: v for k, v in TEST_TIME_BEFORE.items() if k not in given}, **changed}
    return ", ".join(f"{k}={v}" for k, v in sorted(parts.items()))


def _made(path, seed, network, method="self_replay_active", head="pose_log"):
    """A run whose results.json recorded ``network`` as its config's network node (an old run:
    one without ``yaw_prior``, the key added since)."""
    path.mkdir()
    (path / "results.json").write_text(json.dumps({
        "task": "cup", "collector": "active", "network": "dsae", "head": head,
        "budget": "default", "seed": seed, "method": method,
        "config": {"network": {"name": "dsae", **network}, "head": {"name": head}}}))
    return path


def _evaluated(run_dir, number, successes, test_time=None, command=()):
    """An evaluation record of ``run_dir``: ``test_time`` its test_time_config (None: a
    record from before there was one), ``command`` its command's overrides."""
    path = run_dir / "evals" / f"{number:03d}"
    path.mkdir(parents=True)
    record = {"kind": "eval", "episodes": 20, "successes": successes, "eval_seed": 1000,
              "success_rate": successes / 20, "controller": {"kept": "as the app writes it"},
              "command_overrides": list(command),
              "perturbations": {"distractors": 0, "lighting_moved": False, "disturbance": False}}
    if test_time is not None:
        record["test_time_config"] = {"eval.seed": 1000, **test_time}
    (path / "record.json").write_text(json.dumps(record))


def _labels(dirs) -> dict:
    return {(e["run_dir"].rsplit("/", 1)[-1], e["record"]): e["evaluation"]
            for e in load_runs(dirs).entries}


def test_the_same_controller_shares_a_row_whenever_its_run_was_made(tmp_path):
    old = _made(tmp_path / "old", 0, {"stage_gate": True})  # made before yaw_prior existed
    _evaluated(old, 0, 15, {"network.stage_gate": True, "head.reached_threshold": 0.9})
    _evaluated(old, 1, 19, PRESENT)  # re-evaluated with the present default prior
    now = _made(tmp_path / "now", 1, {"stage_gate": True, "yaw_prior": "turn_first"})
    _evaluated(now, 0, 18, PRESENT)
    before = _before()  # (the keys added since: what the run had)
    assert _labels([old, now]) == {("old", "000"): before, ("old", "001"): "-", ("now", "000"): "-"}
    rows = summary_rows(load_runs([old, now]).entries)
    assert [(r["evaluation"], r["seeds"], r["rates"]) for r in rows] == [
        ("-", [0, 1], [0.95, 0.9]), (before, [0], [0.75])]
    assert rows[0]["paper"] is not None and rows[1]["paper"] is None


def test_a_run_made_with_the_old_default_evaluated_as_it_was_made_names_it(tmp_path):
    made = _made(tmp_path / "none", 0, {"yaw_prior": "none"})  # set then, recorded
    _evaluated(made, 0, 15, {**PRESENT, "network.yaw_prior": "none"})
    before = _made(tmp_path / "before", 1, {})  # made and evaluated before there were records
    _evaluated(before, 0, 16)
    assert _labels([made, before]) == {  # (keys added since: before had what they did)
        ("none", "000"): "network.yaw_prior=none", ("before", "000"): _before()}


def test_a_setting_changed_at_test_time_is_named_and_a_key_the_record_lacks_comes_from_its_command(
        tmp_path):
    run = _made(tmp_path / "run", 0, {"yaw_prior": "turn_first"})
    _evaluated(run, 0, 17, {**PRESENT, "network.reached_threshold": 0.95,
                            "network.stage_gate": False})
    # (a record from before yaw_prior was a test-time key: its value is in the command)
    old = _made(tmp_path / "old", 1, {})
    _evaluated(old, 0, 18, {"network.stage_gate": True}, command=["network.yaw_prior=turn_first"])
    _evaluated(old, 1, 12, {"network.stage_gate": True},
               command=["eval.seed=1000", "network.yaw_prior_within_deg=10"])
    assert _labels([run, old]) == {
        ("run", "000"): "network.reached_threshold=0.95, network.stage_gate=False",
        ("old", "000"): _before("network.yaw_prior"),  # (the others added since)
        ("old", "001"): _before(**{"network.yaw_prior_within_deg": 10.0})}


def test_the_heads_threshold_is_its_own_and_a_baseline_names_no_controller_setting(tmp_path):
    pose_log = _made(tmp_path / "pose_log", 0, {"yaw_prior": "turn_first"})
    _evaluated(pose_log, 0, 17, PRESENT)  # pose_log's 0.9 is its default
    velocity = _made(tmp_path / "velocity", 0, {"yaw_prior": "turn_first"}, head="velocity")
    _evaluated(velocity, 0, 17, PRESENT)  # velocity's is 0.5
    sift = _made(tmp_path / "sift", 0, {}, method="sift")  # its policy reads none of them
    _evaluated(sift, 0, 9, {"network.stage_gate": True})
    assert _labels([pose_log, velocity, sift]) == {
        ("pose_log", "000"): "-", ("velocity", "000"): "head.reached_threshold=0.9",
        ("sift", "000"): "-"}


def test_a_moved_light_other_than_the_default_one_is_named_by_its_settings(tmp_path):
    run = _made(tmp_path / "run", 0, {"yaw_prior": "turn_first"})
    _evaluated(run, 0, 12, {**PRESENT, "eval.lighting.moved": True,
                            "eval.lighting.azimuth_deg": 200.0})
    _evaluated(run, 1, 8, {**PRESENT, "eval.lighting.moved": True,
                           "eval.lighting.azimuth_deg": 60.0, "eval.lighting.brightness": 0.7})
    for number in (0, 1):  # (as the app writes a moved light's record)
        path = run / "evals" / f"{number:03d}" / "record.json"
        record = json.loads(path.read_text())
        record["perturbations"]["lighting_moved"] = True
        path.write_text(json.dumps(record))
    assert _labels([run]) == {("run", "000"): "lighting moved",
                              ("run", "001"): "lighting moved (azimuth_deg=60.0, brightness=0.7)"}


# -- runs made at other defaults than the present ones ----------------------------------------
def _configured(path, seed, successes, overrides=(), **made):
    """A cup run whose results.json records the present config of ``overrides`` with the
    flat ``made`` keys changed: a run made before a default changed."""
    from srlab.config import compose_config, config_dict, validate

    config = config_dict(validate(compose_config(["task=cup", *overrides])))
    for key, value in made.items():
        group, name = key.split("__")
        config[group][name] = value
    _run(path, "cup", seed, successes)
    r = json.loads((path / "results.json").read_text())
    r.update(config=config, overrides=["task=cup", f"seed={seed}", *overrides],
             head=config["head"]["name"])
    (path / "results.json").write_text(json.dumps(r))
    return path


def test_a_run_made_at_an_old_default_is_a_row_of_its_own(tmp_path):
    from srlab.config import compose_config

    now = compose_config(["task=cup"]).network.shuffle_others
    dirs = [_configured(tmp_path / "now0", 0, 20), _configured(tmp_path / "now1", 1, 18),
            _configured(tmp_path / "old", 2, 10, network__shuffle_others=now / 2),
            _configured(tmp_path / "asked", 3, 12, [f"network.shuffle_others={now / 2}"])]
    rows = summary_rows(load_runs(dirs).entries)
    by_seeds = {tuple(r["seeds"]): r for r in rows}
    assert set(by_seeds) == {(0, 1), (2,), (3,)}
    assert by_seeds[(0, 1)]["made_with"] == "" and by_seeds[(3,)]["made_with"] == ""
    assert by_seeds[(2,)]["made_with"] == f"network.shuffle_others={now / 2}"
    assert by_seeds[(3,)]["overrides"] == f"network.shuffle_others={now / 2}"
    table = markdown(rows)
    assert f"| made with network.shuffle_others={now / 2} | - | 1000 x 20 | 2 |" in table
    assert "| - | - | 1000 x 20 | 0, 1 |" in table


def test_a_run_whose_overrides_no_longer_compose_is_named(tmp_path):
    path = _configured(tmp_path / "gone", 0, 20)
    r = json.loads((path / "results.json").read_text())
    r["overrides"].append("network.no_such_key=1")
    (path / "results.json").write_text(json.dumps(r))
    (row,) = summary_rows(load_runs([path]).entries)
    assert row["made_with"] == "config=?"


def test_a_run_recorded_before_a_made_key_existed_was_made_with_its_old_value():
    from srlab.evaluation.labels import made_with

    old = {"overrides": ["task=cup"], "config": {"network": {"name": "dsae"}}}
    assert made_with(old) == {"network.input_norm": "none"}
    # Its stage net's input was normalised as every net's (before network.stage_input_norm).
    older = {"overrides": ["task=cup"],
             "config": {"network": {"name": "dsae", "input_norm": "chroma_luma"}}}
    assert made_with(older) == {"network.stage_input_norm": "chroma_luma"}
    now = {"overrides": ["task=cup"], "config": {"network": {
        "name": "dsae", "input_norm": "chroma_luma", "stage_input_norm": "none"}}}
    assert made_with(now) == {}


def test_a_run_is_compared_on_the_value_a_null_key_stands_for():
    from srlab.evaluation.labels import made_with

    # Recorded before task.light_share: collector.light_share=0.0, the scene's light.
    old = {"collector": {"name": "active", "light_share": 0.0}}
    assert made_with({"overrides": ["task=cup"], "config": old}) == {}  # cup's share is 0
    assert made_with({"overrides": ["task=fork"], "config": old}) == {"collector.light_share": 0.0}
    now = {"collector": {"name": "active", "light_share": None}, "task": {"light_share": 0.5}}
    assert made_with({"overrides": ["task=fork"], "config": now}) == {}
