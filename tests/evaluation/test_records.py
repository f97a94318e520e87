"""A run's record cannot be overwritten or mislabelled by a later command: rejected commands
leave every file as it was, each evaluation is a record of its own, finished phases are never
redone, and bad input ends in one line (exit status 2) without leaving anything behind."""

import json
import os
import subprocess

import pytest

from srlab.data.dataset import MAPPED_DIR

from conftest import SMOKE_RUN, copy_run, run_in_terminal, run_srlab


def _bytes(run_dir):
    return (run_dir / "results.json").read_bytes()


def _one_line_error(result, *needles):
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("srlab: error:") and "Traceback" not in result.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def test_a_command_for_another_task_is_refused_and_leaves_the_run_untouched(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before, evals = _bytes(run_dir), sorted(os.listdir(run_dir / "evals"))
    result = run_srlab("phase=eval", "task=insert", *SMOKE_RUN, f"hydra.run.dir={run_dir}")
    _one_line_error(result, "task=insert", "a run of task=cup")
    assert _bytes(run_dir) == before and sorted(os.listdir(run_dir / "evals")) == evals
    summary = run_srlab(str(run_dir), module="srlab.evaluation.summary")
    assert summary.returncode == 0 and "| cup | active |" in summary.stdout
    assert "insert" not in summary.stdout


def test_a_corrupt_demo_under_phase_all_is_one_line_and_changes_nothing(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    (run_dir / "policy.ckpt").unlink()  # so that phase=all has a phase left to run
    (run_dir / "demo.npz").write_bytes(b"not a zip")
    before = _bytes(run_dir)
    _one_line_error(run_srlab(*SMOKE_RUN, f"hydra.run.dir={run_dir}"), "demo.npz", "corrupt")
    assert _bytes(run_dir) == before


def test_eval_on_an_empty_directory_writes_nothing_and_leaves_no_directory(tmp_path):
    empty = tmp_path / "never_trained"
    _one_line_error(run_srlab("phase=eval", *SMOKE_RUN, f"hydra.run.dir={empty}"),
                    "demo.npz", "phase=demo first")
    assert not empty.exists()


def test_rejected_configurations_leave_no_directory(tmp_path):
    for i, bad in enumerate(("eval.episodes=-1", "+eval.episods=3", "eval.episodes=abc")):
        run_dir = tmp_path / f"rejected_{i}"
        _one_line_error(run_srlab(bad, "phase=demo", f"hydra.run.dir={run_dir}"),
                        bad.lstrip("+").split("=")[0])
        assert not run_dir.exists(), bad


def test_a_second_evaluation_is_a_record_of_its_own_and_keeps_the_first(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before, first = _bytes(run_dir), (run_dir / "evals" / "000" / "record.json").read_bytes()
    first_video = (run_dir / "evals" / "000" / "videos" / "episode_000.gif").read_bytes()
    result = run_srlab("phase=eval", *SMOKE_RUN, "eval.distractors=2", "eval.episodes=1",
                       f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    assert _bytes(run_dir) == before
    assert (run_dir / "evals" / "000" / "record.json").read_bytes() == first
    assert (run_dir / "evals" / "000" / "videos" / "episode_000.gif").read_bytes() == first_video
    second = json.loads((run_dir / "evals" / "001" / "record.json").read_text())
    assert second["perturbations"]["distractors"] == 2 and second["episodes"] == 1
    assert second["main"] is False and "eval.distractors=2" in second["command_overrides"]
    assert second["run"]["task"] == "cup" and second["run"]["collector"] == "active"
    assert list((run_dir / "evals" / "001" / "videos").glob("*.gif"))
    # The summary shows both, says which record each number comes from.
    summary = run_srlab(str(run_dir), module="srlab.evaluation.summary")
    assert summary.returncode == 0, summary.stderr
    assert "| - | 1000 x 2 |" in summary.stdout and "| distractors=2 | 1000 x 1 |" in summary.stdout
    assert "evals/000" in summary.stdout and "evals/001" in summary.stdout


def test_phase_all_on_a_finished_run_redoes_nothing(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before = {p: p.read_bytes() for p in (run_dir / "results.json", run_dir / "policy.ckpt")}
    result = run_srlab(*SMOKE_RUN, f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "nothing to do" in result.stdout
    assert all(p.read_bytes() == b for p, b in before.items())
    assert sorted(os.listdir(run_dir / "evals")) == ["000"]
    # resume=<dir> repeats the run's own command on it: the same.
    result = run_srlab(f"resume={run_dir}")
    assert result.returncode == 0 and "nothing to do" in result.stdout, result.stderr[-2000:]
    assert all(p.read_bytes() == b for p, b in before.items())


def test_the_run_directory_is_printed_with_how_to_resume(tmp_path):
    result = run_srlab("phase=demo", "logger=none", f"hydra.run.dir={tmp_path / 'r'}")
    assert result.returncode == 0, result.stderr
    assert f"run directory: {tmp_path / 'r'}" in result.stdout
    assert f"python -m srlab resume={tmp_path / 'r'}" in result.stdout


def test_explicit_phases_that_are_complete_are_not_redone(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    policy = (run_dir / "policy.ckpt").read_bytes()
    for phase in ("demo", "collect", "train"):
        result = run_srlab(f"phase={phase}", *SMOKE_RUN, f"hydra.run.dir={run_dir}")
        assert result.returncode == 0 and "nothing to do" in result.stdout, phase
    assert (run_dir / "policy.ckpt").read_bytes() == policy


def test_an_oracle_check_on_a_trained_run_is_an_evaluation_record(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before = _bytes(run_dir)
    result = run_srlab("phase=oracle", *SMOKE_RUN, "eval.episodes=2", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    assert _bytes(run_dir) == before
    record = json.loads((run_dir / "evals" / "001" / "record.json").read_text())
    assert record["kind"] == "oracle" and record["method"] == "oracle"
    assert record["successes"] == record["episodes"] == 2


@pytest.mark.parametrize("damage", ["truncated policy", "truncated trajectory"])
def test_truncated_files_are_one_line_naming_the_file(finished_run, tmp_path, damage):
    run_dir = copy_run(finished_run, tmp_path / "run")
    if damage == "truncated policy":
        path, args = run_dir / "policy.ckpt", ("phase=eval",)
    else:
        # phase=all with the networks gone trains again, reading every trajectory.
        (run_dir / "policy.ckpt").unlink()
        path, args = sorted((run_dir / "dataset" / "stage_0").glob("traj_*.npz"))[1], ()
    path.write_bytes(path.read_bytes()[:300])
    before = _bytes(run_dir)
    _one_line_error(run_srlab(*args, *SMOKE_RUN, f"hydra.run.dir={run_dir}"), str(path),
                    "corrupt")
    assert _bytes(run_dir) == before


def test_a_run_directory_that_is_a_file_is_one_line(tmp_path):
    target = tmp_path / "a_file"
    target.write_text("x")
    _one_line_error(run_srlab("phase=demo", f"hydra.run.dir={target}"), str(target),
                    "not a directory")


def _make_read_only(path) -> bool:
    """chattr +i as root (who writes through chmod), chmod otherwise; False if neither holds."""
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
            return False
    else:
        path.chmod(0o555)
    return not os.access(path, os.W_OK)


def _make_writable(path) -> None:
    if os.geteuid() == 0:
        subprocess.run(["chattr", "-i", str(path)], capture_output=True)
    path.chmod(0o755)


def test_a_read_only_run_directory_is_one_line_and_untouched(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before = _bytes(run_dir)
    if not _make_read_only(run_dir):
        pytest.skip("this file system cannot make a directory read-only for this user")
    try:
        _one_line_error(run_srlab("phase=eval", *SMOKE_RUN, f"hydra.run.dir={run_dir}"),
                        str(run_dir), "not writable")
    finally:
        _make_writable(run_dir)
    assert _bytes(run_dir) == before


def test_summary_over_a_mix_of_runs_and_other_directories_names_what_it_skipped(
        finished_run, tmp_path):
    (tmp_path / "empty").mkdir()
    demo_only = tmp_path / "demo_only"
    assert run_srlab("phase=demo", "logger=none", f"hydra.run.dir={demo_only}").returncode == 0
    result = run_srlab(str(finished_run), str(tmp_path / "empty"), str(demo_only),
                       module="srlab.evaluation.summary")
    assert result.returncode == 0, result.stderr
    assert "| cup | active |" in result.stdout
    assert f"{tmp_path / 'empty'}: no results.json" in result.stdout
    assert f"{demo_only}: not evaluated yet (has: demo)" in result.stdout
    nothing = run_srlab(str(tmp_path / "empty"), module="srlab.evaluation.summary")
    assert nothing.returncode == 2 and "no evaluated run" in nothing.stderr


def test_a_sweep_with_a_failing_job_finishes_the_others_and_names_it(tmp_path):
    result = run_srlab("-m", *SMOKE_RUN, "eval.videos=0", "eval.episodes=1,0",
                       f"hydra.sweep.dir={tmp_path}", timeout=600)
    assert result.returncode == 1, result.stderr[-3000:]
    good = json.loads((tmp_path / "0" / "results.json").read_text())
    assert good["episodes"] == 1 and "success_rate" in good
    error = json.loads((tmp_path / "1" / "error.json").read_text())
    assert error["error"].startswith("eval.episodes: must be > 0")
    summary = (tmp_path / "summary.md").read_text()
    assert "| cup | active |" in summary and "Failed jobs:" in summary
    assert f"{tmp_path / '1'}: eval.episodes: must be > 0" in summary
    line = next(l for l in result.stderr.splitlines() if l.startswith("srlab: error: job 1 ("))
    assert "eval.episodes=0)" in line and line.endswith("must be > 0, got 0")


def test_a_sweep_with_a_value_that_cannot_be_read_is_refused_before_it_starts(tmp_path):
    sweep = tmp_path / "sweep"
    result = run_srlab("-m", *SMOKE_RUN, "eval.episodes=1,abc", f"hydra.sweep.dir={sweep}")
    _one_line_error(result, "job 1", "eval.episodes=abc")
    assert not sweep.exists()


def test_a_smoke_run_is_small_and_its_terminal_output_fits_one_screen(tmp_path):
    run_dir = tmp_path / "run"
    code, screen = run_in_terminal("budget=smoke", f"hydra.run.dir={run_dir}")  # logger: wandb
    text = "\n".join(screen)
    assert code == 0, text
    size = sum(p.stat().st_size for p in run_dir.rglob("*") if p.is_file())
    assert size < 70e6 / 3, size
    assert [p.name for p in run_dir.rglob("*.ckpt")] == ["policy.ckpt"]
    assert not list(run_dir.rglob("*.pt"))
    assert len(screen) <= 30, text
    for noise in ("OpenGL", "GPU available", "Tip:", "deprecated", "wandb: ", "Traceback"):
        assert noise not in text, noise
    assert screen[0] == f"run directory: {run_dir} (if interrupted: python -m srlab resume={run_dir})"
    # The bars, in their units.
    assert any(l.startswith("collect cup (active): ") and "traj" in l for l in screen), text
    assert any(l.startswith("eval cup: 100%") and "episode" in l for l in screen), text
    assert "budget=smoke: a test that the pipeline runs, not a measurement" in text
    assert "| cup | active | 2 |" in text and "metrics: offline wandb run" in text


def test_run_dir_evaluates_a_run_again_with_its_own_config(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    # No budget=smoke here: the run's own overrides come from its record.
    result = run_srlab(f"run={run_dir}", "phase=eval", "eval.episodes=1", "eval.seed=2000")
    assert result.returncode == 0, result.stderr[-2000:]
    record = json.loads((run_dir / "evals" / "001" / "record.json").read_text())
    assert record["eval_seed"] == 2000 and record["episodes"] == 1
    assert "budget=smoke" in record["command_overrides"]
    refused = run_srlab("phase=eval", "eval.episodes=1", f"hydra.run.dir={run_dir}")
    _one_line_error(refused, "budget=default", f"run={run_dir} gives them all")


def test_data_from_trains_on_another_runs_data_and_leaves_it_as_it_was(finished_run, tmp_path):
    source = copy_run(finished_run, tmp_path / "source")
    (source / "dataset" / MAPPED_DIR).mkdir()  # (a mapped copy is not lent: it is remade)
    (source / "dataset" / MAPPED_DIR / "images.npy").write_bytes(b"stale")
    before = _bytes(source)
    run_dir = tmp_path / "cosine"
    result = run_srlab(*SMOKE_RUN, f"data_from={source}", "network.lr_schedule=cosine",
                       "phase=train", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-2000:]
    record = json.loads((run_dir / "results.json").read_text())
    lent = json.loads(before)
    assert record["data_from"] == str(source.resolve())
    for key in ("demo", "collection", "dataset_fingerprint", "dataset_size_per_stage"):
        assert record[key] == lent[key], key
    assert record["config"]["network"]["lr_schedule"] == "cosine"
    assert (run_dir / "demo.npz").read_bytes() == (source / "demo.npz").read_bytes()
    assert (run_dir / "policy.ckpt").is_file()
    assert not (run_dir / "dataset" / MAPPED_DIR).exists()
    assert _bytes(source) == before
    # Finished phases are not redone, and its own data_from is part of the run's config.
    again = run_srlab(*SMOKE_RUN, f"data_from={source}", "network.lr_schedule=cosine",
                      "phase=train", f"hydra.run.dir={run_dir}")
    assert again.returncode == 0 and "nothing to do" in again.stdout
    _one_line_error(run_srlab(*SMOKE_RUN, "network.lr_schedule=cosine", "phase=train",
                              f"hydra.run.dir={run_dir}"), "data_from=None")


@pytest.mark.parametrize("change, needle", [("seed=1", "seed=1"),
                                            ("collector=random", "collector=random")])
def test_data_from_a_run_collected_otherwise_is_one_line(finished_run, tmp_path, change, needle):
    result = run_srlab(*SMOKE_RUN, f"data_from={finished_run}", change,
                       f"hydra.run.dir={tmp_path / 'run'}")
    _one_line_error(result, needle, "data_from=")
    assert not (tmp_path / "run").exists()


def test_data_from_a_directory_without_a_collection_is_one_line(tmp_path):
    result = run_srlab(*SMOKE_RUN, f"data_from={tmp_path}", f"hydra.run.dir={tmp_path / 'run'}")
    _one_line_error(result, "data_from=", "no finished collection")


@pytest.mark.parametrize("method", ["bc", "sift"])
def test_data_from_for_a_method_without_a_self_replay_collection_is_one_line(finished_run,
                                                                             tmp_path, method):
    result = run_srlab(*SMOKE_RUN, f"method={method}", f"data_from={finished_run}",
                       f"hydra.run.dir={tmp_path / 'run'}")
    _one_line_error(result, "data_from", "self_replay only")
    assert not (tmp_path / "run").exists()
