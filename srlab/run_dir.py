"""The run directory and the commands that may touch it: which config keys a later command
may change (the test-time ones) and which it must repeat, whether a command fits the run a
directory holds, whether the inputs its phases need are there and intact, and which runs may
lend their data to another. All of it is checked before anything is written, so a rejected
command leaves every file as it was."""

from __future__ import annotations

from pathlib import Path

from srlab.config import Config, config_dict
from srlab.config.test_time import flat, in_effect, is_test_time, under
from srlab.demonstration.demo import Demo
from srlab.evaluation.results import RecordError, read_results
from srlab.learning.train import POLICY_FILE, check_checkpoint

DEMO_FILE = "demo.npz"

# Config keys that shape the collected data: a run may train on another run's data
# (``data_from``) only where all of them are the same. The networks' size may differ (like
# network.*, it shaped only which starts the active collector chose).
DATA_KEYS = ("seed", "task", "robot", "collector", "labels", "budget.trajectories_per_stage")
NOT_DATA_KEYS = ("task.keypoints",)
# What results.json says about the demo and the collection, carried over with the data.
DATA_FACTS = ("demo", "collection", "dataset_fingerprint", "dataset_size_per_stage",
              "robot_time_collecting_s")


class MissingInput(RuntimeError):
    """A phase was asked to run on a run directory that lacks an earlier phase's output."""


# Classes whose modules moved into srlab's subpackages (after 6f62f1f): a run made before names
# them by their old paths, which mean the same classes.
MOVED_TARGETS = {
    "srlab.robot.MujocoGripper": "srlab.sim.robot.MujocoGripper",
    "srlab.collect.RandomCollector": "srlab.collectors.collect.RandomCollector",
    "srlab.active.ActiveCollector": "srlab.collectors.active.ActiveCollector",
    "srlab.learner.SelfReplayModule": "srlab.learning.learner.SelfReplayModule",
}


def recorded_config(record: dict) -> dict:
    """A results record's config, flat, with moved classes under their present paths and each
    null collector key at the value it stands for (:func:`srlab.config.test_time.in_effect`)."""
    old = flat(record.get("config") or {})
    return in_effect({k: MOVED_TARGETS.get(v, v) if k.endswith("_target_") else v
                      for k, v in old.items()})


def command_config(cfg: Config) -> dict:
    """A command's config as :func:`recorded_config` gives a record's."""
    return in_effect(flat(config_dict(cfg)))


def check_fits_run(cfg: Config, record: dict, run_dir: Path) -> None:
    """Refuse a command that describes another run than the one ``run_dir`` holds: every key
    but the test-time ones (:data:`srlab.config.test_time.TEST_TIME_KEYS`) must have the
    value the run was made with (a null collector key: the value it stands for,
    :func:`srlab.config.test_time.in_effect`). Keys the record lacks (added to srlab since)
    are not compared."""
    if not record:
        return
    if record.get("method") == "oracle" and cfg.phase != "oracle":
        raise RecordError(f"phase={cfg.phase}: {run_dir} holds an oracle check, not a "
                          "Self-Replay run; use a new hydra.run.dir")
    old, new = recorded_config(record), command_config(cfg)
    for group in ("task", "robot", "collector", "network", "head", "budget"):
        key = f"{group}.name"
        if key in old and key in new and old[key] != new[key]:
            raise RecordError(f"{group}={new[key]}: {run_dir} is a run of {group}={old[key]}; "
                              f"give the run's own value (run={run_dir} gives them all) or a "
                              "new hydra.run.dir")
    for key, value in new.items():
        if is_test_time(key) or key not in old or old[key] == value:
            continue
        raise RecordError(f"{key}={value}: {run_dir} was made with {key}={old[key]}; give the "
                          f"run's own value (run={run_dir} gives them all) or a new "
                          "hydra.run.dir")


def check_inputs(cfg: Config, task, run_dir: Path, record: dict, trains: bool = True) -> None:
    """Every input the command's phases need is on disk and readable (else one line).
    ``trains``: the run's method has a train phase (a method without one needs no
    ``policy.ckpt`` to be evaluated)."""
    first = "demo" if cfg.phase in ("all", "oracle") else cfg.phase
    if first in ("collect", "eval"):
        load_demo(task, run_dir)
    elif (run_dir / DEMO_FILE).exists():
        Demo.load(run_dir / DEMO_FILE, task=task.name, num_stages=task.num_stages)
    if first == "train" and "collection" not in record and cfg.data_from is None:
        raise MissingInput(f"{run_dir / 'dataset'}: no complete collection; run phase=collect "
                           "first")
    if first == "eval" and trains:
        if not (run_dir / POLICY_FILE).exists():
            raise MissingInput(f"{run_dir / POLICY_FILE}: no trained networks; run phase=train "
                               "first")
        check_checkpoint(run_dir / POLICY_FILE)
    if cfg.phase == "all" and (run_dir / POLICY_FILE).exists():
        check_checkpoint(run_dir / POLICY_FILE)


def data_source(cfg: Config, record: dict, run_dir: Path) -> tuple[Path, dict] | None:
    """The run directory ``data_from`` names and its record, if this command must bring its
    data in (a fresh run directory); one line if that run cannot lend its data to this one."""
    if cfg.data_from is None or record:
        return None  # (a run's own data_from is checked with the rest of its config)
    source = Path(cfg.data_from)
    if source == run_dir.resolve():
        raise RecordError(f"data_from={source}: that is this run's own directory")
    lent = read_results(source)
    if "collection" not in lent or not (source / DEMO_FILE).is_file():
        raise MissingInput(f"data_from={source}: no finished collection there (results.json "
                           "with a collection, and demo.npz)")
    old, new = recorded_config(lent), command_config(cfg)
    # (a group's name first: "collector=random" says more than the first key it changes)
    for key, value in sorted(new.items(), key=lambda item: not item[0].endswith(".name")):
        if under(key, DATA_KEYS) and key not in NOT_DATA_KEYS and key in old \
                and old[key] != value:
            shown = key[:-len(".name")] if key.endswith(".name") else key
            raise RecordError(f"{shown}={value}: data_from={source} was collected with "
                              f"{shown}={old[key]}")
    return source, lent


def load_demo(task, run_dir: Path) -> Demo:
    path = run_dir / DEMO_FILE
    if not path.exists():
        raise MissingInput(f"{path}: no demo in this run directory; run phase=demo first")
    return Demo.load(path, task=task.name, num_stages=task.num_stages)
