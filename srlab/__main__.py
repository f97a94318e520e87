"""``python -m srlab [overrides]``: the Hydra app. Bad input ends in one line, not a traceback.

Before Hydra starts, the command line is checked (group options, the output directory, and
every job's config composes), so that nothing is created for a command that cannot run.
``run=<run dir>`` (or ``resume=``) repeats the overrides a run directory was made with, on
that directory, before the command's own: to finish a run, or to evaluate it again.

In a multirun a job that fails does not end the sweep: its one-line error goes to
``<job dir>/error.json``, the other jobs go on, and the sweep's summary names it; the command
then exits with status 1.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from srlab.config import CONF_DIR, ConfigError, group_options, validate

log = logging.getLogger("srlab")
MULTIRUN_FLAGS = ("-m", "--multirun")


# Failures that are the user's input or a file on disk, reported as one line.
def _user_errors() -> tuple[type[BaseException], ...]:
    from srlab.run_dir import MissingInput
    from srlab.data.dataset import DatasetError
    from srlab.demonstration.demo import DemoFileError
    from srlab.demonstration.operator import DemoFailed
    from srlab.evaluation.results import RecordError
    from srlab.sim.task import PlacementError
    from srlab.learning.train import CheckpointError

    return (ConfigError, DatasetError, DemoFileError, DemoFailed, MissingInput, PlacementError,
            RecordError, CheckpointError, OSError)


def _message(err: BaseException) -> str:
    """One line for a user error; a file-system error names its file."""
    if isinstance(err, OSError) and err.filename is not None and err.strerror:
        return f"{err.filename}: {err.strerror}"
    return str(err).splitlines()[0] if str(err) else type(err).__name__


def _fail(message: str) -> None:
    print(f"srlab: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def _overrides(argv: list[str]) -> list[str]:
    return [a for a in argv if "=" in a and not a.startswith("-")]


def check_group_choices(argv: list[str]) -> None:
    """Reject an unknown option of a config group before Hydra's multi-line report."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    groups = {p.name for p in CONF_DIR.iterdir() if p.is_dir()}
    try:
        overrides = OverridesParser.create().parse_overrides(_overrides(argv))
    except Exception as err:  # Hydra's own message names the override
        _fail(str(err).splitlines()[0])
    for o in overrides:
        group = o.key_or_group
        if group == LAUNCHERS:
            check_launcher(o.get_value_element_as_str())
        if group not in groups:
            continue
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        options = group_options(group)
        for value in values:
            if value not in options:
                _fail(f"{group}={value}: unknown {group}; valid: {', '.join(options)}")


LAUNCHERS = "hydra/launcher"


def check_launcher(name: str) -> None:
    """``hydra/launcher=<name>`` names srlab's (conf/hydra/launcher/) or an installed plugin's
    launcher, and the plugin an srlab one extends is installed: else one line."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins
    from omegaconf import OmegaConf

    Plugins.instance()  # (registers the installed plugins' launchers)
    installed = {n.removesuffix(".yaml") for n in ConfigStore.instance().list(LAUNCHERS)}
    ours = set(group_options(LAUNCHERS))
    if name not in installed | ours:
        _fail(f"{LAUNCHERS}={name}: unknown launcher; valid: {', '.join(sorted(installed | ours))}")
    base = name
    while base in ours:  # (each of srlab's extends another: its first default)
        path = CONF_DIR / LAUNCHERS / f"{base}.yaml"
        base = OmegaConf.load(path).defaults[0]
        if base not in installed | ours:
            _fail(f"{LAUNCHERS}={name}: Hydra's '{base}' launcher is not installed (see {path})")


RUN_KEYS = ("run=", "resume=")


def expand_run(argv: list[str]) -> list[str]:
    """``run=<dir>`` (or ``resume=<dir>``): the overrides the run in ``<dir>`` was made with
    (but its phase), then the rest of the command line, on ``hydra.run.dir=<dir>``. So
    ``run=<dir>`` alone finishes (resumes) the run, and ``run=<dir> phase=eval eval.x=...``
    evaluates it again with its own config."""
    given = [a for a in argv if a.startswith(RUN_KEYS)]
    if not given:
        return argv
    from srlab.evaluation.results import RESULTS_FILE, RecordError, read_json

    run_dir = Path(given[-1].split("=", 1)[1])
    path = run_dir / RESULTS_FILE
    if not path.is_file():
        _fail(f"{given[-1].split('=')[0]}={run_dir}: no {RESULTS_FILE} there (a run records "
              "itself once its demo is made); start it again with the same command")
    try:
        recorded = read_json(path).get("overrides", [])
    except RecordError as err:
        _fail(str(err))
    # The phase the run began with is not repeated: a resume finishes the run (phase=all),
    # unless this command names a phase.
    recorded = [o for o in recorded if not o.startswith(("phase=", "hydra.run.dir="))]
    rest = [a for a in argv if not a.startswith(RUN_KEYS)]
    return [*recorded, *rest, f"hydra.run.dir={run_dir}"]


def check_output_dir(argv: list[str]) -> None:
    """The run (or sweep) directory can be made and written: one line instead of Hydra's
    traceback when it names a file or a place without write access."""
    key = "hydra.sweep.dir" if any(a in MULTIRUN_FLAGS for a in argv) else "hydra.run.dir"
    given = [a.split("=", 1)[1] for a in _overrides(argv) if a.startswith(f"{key}=")]
    path = Path(given[-1]) if given else Path("outputs")
    if path.exists() and not path.is_dir():
        _fail(f"{key}={path}: a file, not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        _fail(f"{key}={path}: {existing} is a file, not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        _fail(f"{key}={path}: {existing} is not writable")


def check_jobs_compose(argv: list[str]) -> None:
    """Every job of the command composes (types, unknown keys): a value that cannot even be
    read is refused in one line naming its job, before anything runs or is created."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from srlab.config import compose_config

    own = [a for a in _overrides(argv) if not a.lstrip("+~").startswith("hydra")]
    multirun = any(a in MULTIRUN_FLAGS for a in argv)
    parsed = OverridesParser.create().parse_overrides(own)
    jobs = [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch] \
        if multirun else [own]
    for number, job in enumerate(jobs):
        try:
            compose_config(job)
        except Exception as err:  # Hydra's and OmegaConf's composition errors
            where = f"job {number} ({' '.join(job)}): " if multirun else ""
            text = " ".join(str(err).split("\n")[0].split())
            key = getattr(getattr(err, "__cause__", None), "full_key", None) or \
                getattr(err, "full_key", None)
            _fail(f"{where}{key + ': ' if key and key not in text else ''}{text}")


def _share_cores(hydra_cfg) -> None:
    """Jobs of a parallel multirun on this machine (the local launcher's ``n_jobs``) split the
    CPU cores instead of each taking them all, and none takes more threads than it was given
    (OMP_NUM_THREADS). A cluster launcher's job has its own cores (``cpus_per_task``)."""
    n_jobs = (hydra_cfg.launcher or {}).get("n_jobs") if hydra_cfg.mode == RunMode.MULTIRUN else None
    if n_jobs and n_jobs > 1:
        import torch

        torch.set_num_threads(min(torch.get_num_threads(),
                                  max(1, (os.cpu_count() or 1) // n_jobs)))


def _only_hydra_files(run_dir: Path) -> bool:
    """Nothing in ``run_dir`` but what Hydra writes for every command (its config records and
    its log): a directory this command made."""
    return all(p.name == ".hydra" or p.suffix == ".log" for p in run_dir.iterdir())


def _clean_up_rejected(run_dir: Path, fresh: bool, hydra_cfg) -> None:
    """A rejected command leaves no trace: the directory it made, or its config record."""
    if fresh:
        shutil.rmtree(run_dir, ignore_errors=True)
    elif hydra_cfg.output_subdir is not None:
        shutil.rmtree(run_dir / hydra_cfg.output_subdir, ignore_errors=True)


def _record_job_failure(run_dir: Path, hydra_cfg, message: str, detail: str | None) -> None:
    from srlab.evaluation.results import ERROR_FILE

    overrides = list(hydra_cfg.overrides.task)
    (run_dir / ERROR_FILE).write_text(json.dumps(
        {"job": hydra_cfg.job.num, "overrides": overrides, "error": message,
         "traceback": detail}, indent=2) + "\n")
    print(f"srlab: error: job {hydra_cfg.job.num} ({' '.join(overrides)}): {message}",
          file=sys.stderr)


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    fresh = _only_hydra_files(run_dir)
    multirun = hydra_cfg.mode == RunMode.MULTIRUN
    if not multirun:
        print(f"run directory: {run_dir} (if interrupted: python -m srlab resume={run_dir})")
    try:
        typed = validate(cfg)
        from srlab.app import run

        _share_cores(hydra_cfg)
        run(typed, run_dir, overrides=list(hydra_cfg.overrides.task))
    except KeyboardInterrupt:
        print(f"\nsrlab: interrupted; what is on disk is kept. Resume with: "
              f"python -m srlab resume={run_dir}", file=sys.stderr)
        raise SystemExit(130)
    except _user_errors() as err:
        if not multirun:
            _clean_up_rejected(run_dir, fresh, hydra_cfg)
            _fail(_message(err))
        _record_job_failure(run_dir, hydra_cfg, _message(err), None)
    except Exception as err:
        if not multirun:
            raise
        _record_job_failure(run_dir, hydra_cfg, f"{type(err).__name__}: {_message(err)} "
                            f"(traceback in {run_dir / 'error.json'})", traceback.format_exc())


def cli(argv: list[str]) -> None:
    argv = expand_run(argv)
    check_group_choices(argv)
    if not any(a.startswith("--") and a not in MULTIRUN_FLAGS for a in argv):
        # (--cfg, --help, --info and the like only print; they need no checks)
        check_output_dir(argv)
        check_jobs_compose(argv)
    sys.argv = [sys.argv[0], *argv]
    main()
    from callbacks.multirun_summary import failed_jobs

    if failed_jobs():
        raise SystemExit(1)


if __name__ == "__main__":
    cli(sys.argv[1:])
