"""Success statistics, the run's ``results.json`` and its evaluation records.

A run directory keeps two kinds of record, and neither is ever rewritten by a later command:

    results.json          the run: what it is (task, method, seeds, config), each phase's facts
                          as it completes (demo, collection, training), and the numbers of its
                          *main* evaluation (the first clean one, below)
    evals/<NNN>/          one folder per evaluation, numbered in order: ``record.json`` (its
                          command, test set, perturbations, replaced parts, time, code version,
                          summary and per-episode records) and its own ``videos/``

An evaluation is written under a hidden name and renamed into place only once it is complete,
so a failed or killed evaluation leaves no record. The first evaluation of the run's own method
with no perturbation is its main one: its numbers are also merged into ``results.json``, which
later evaluations never touch.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

RESULTS_FILE = "results.json"
EVALS_DIR = "evals"
RECORD_FILE = "record.json"
# Where a failed job of a multirun says why (read by the sweep's summary).
ERROR_FILE = "error.json"


class RecordError(ValueError):
    """A run's record on disk is unreadable, or a command does not fit the run it names."""


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarize(episodes: list[dict]) -> dict[str, Any]:
    successes = sum(bool(e["success"]) for e in episodes)
    n = len(episodes)
    low, high = wilson_interval(successes, n)
    return {"episodes": n, "successes": successes,
            "success_rate": successes / n if n else 0.0, "wilson_95": [low, high]}


def disturbance_summary(episodes: list[dict]) -> dict[str, int]:
    """How many episodes a disturbance hit, and how many of those still succeeded."""
    disturbed = [e for e in episodes if e.get("disturbance")]
    return {"disturbed_episodes": len(disturbed),
            "recovered": sum(bool(e["success"]) for e in disturbed)}


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _write_json(path: Path, value: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(_jsonable(value), indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


def read_json(path: Path) -> dict:
    """A record file as a dict; a file that is not one raises :class:`RecordError`."""
    try:
        value = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise RecordError(f"{path}: unreadable record ({err})") from None
    if not isinstance(value, dict):
        raise RecordError(f"{path}: unreadable record (not a JSON object)")
    return value


def read_results(run_dir: Path) -> dict:
    """The run's ``results.json`` ({} if there is none yet)."""
    path = Path(run_dir) / RESULTS_FILE
    return read_json(path) if path.is_file() else {}


def write_results(run_dir: Path, results: dict[str, Any]) -> Path:
    """Merge ``results`` into ``run_dir/results.json`` (phases add their parts) atomically."""
    path = Path(run_dir) / RESULTS_FILE
    merged = read_results(run_dir)
    merged.update(_jsonable(results))
    _write_json(path, merged)
    return path


def now() -> str:
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


# -- evaluation records -------------------------------------------------------------------------
def eval_dirs(run_dir: Path) -> list[Path]:
    """The run's complete evaluation records, oldest first."""
    root = Path(run_dir) / EVALS_DIR
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir()
                  if p.is_dir() and p.name.isdigit() and (p / RECORD_FILE).is_file())


def eval_records(run_dir: Path) -> list[dict]:
    """Every evaluation record of the run, oldest first, each with its ``id`` (folder name)."""
    return [{**read_json(p / RECORD_FILE), "id": p.name} for p in eval_dirs(run_dir)]


class PendingEvaluation:
    """An evaluation being written: videos go to a hidden folder, which :meth:`commit` renames
    to the next free ``evals/<NNN>`` once the record is complete; :meth:`discard` drops it."""

    def __init__(self, run_dir: Path):
        self.root = Path(run_dir) / EVALS_DIR
        self.root.mkdir(parents=True, exist_ok=True)
        self.dir = self.root / f".pending-{os.getpid()}-{datetime.datetime.now():%H%M%S%f}"
        self.dir.mkdir()

    @property
    def video_dir(self) -> Path:
        return self.dir / "videos"

    def commit(self, record: dict) -> str:
        """Write ``record`` and move the folder into place; returns its id (``NNN``)."""
        _write_json(self.dir / RECORD_FILE, record)
        taken = [int(p.name) for p in self.root.iterdir() if p.name.isdigit()]
        number = max(taken, default=-1) + 1
        while True:
            target = self.root / f"{number:03d}"
            try:
                # rename() onto a missing name is atomic; a name another command just took
                # holds files, so the rename fails and the next number is tried.
                if target.exists():
                    raise FileExistsError(target)
                self.dir.rename(target)
                return target.name
            except OSError:
                number += 1

    def discard(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
