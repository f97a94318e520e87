"""Hydra callback: at the end of a multirun, one summary table across its jobs.

Configured in ``conf/config.yaml`` under ``hydra.callbacks``. Writes ``summary.md`` and
``summary.csv`` into the sweep directory (see :mod:`srlab.evaluation.summary` for the grouping) and prints
the table. A job that failed left its one-line error in ``<job>/error.json``: the summary
names it with that error, so one failed job hides neither the others' numbers nor itself, and
``python -m srlab`` then exits with status 1 (:func:`failed_jobs`).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger(__name__)
_FAILED: list[str] = []


def failed_jobs() -> list[str]:
    """The job directories of the last multirun in this process that failed."""
    return list(_FAILED)


class MultirunSummary(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from srlab.evaluation.summary import write_summary

        sweep_dir = Path(config.hydra.sweep.dir)
        jobs = sorted((p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()),
                      key=lambda p: int(p.name))
        text, found = write_summary(jobs, sweep_dir)
        _FAILED[:] = [d for d, _ in found.failed]
        print(f"\nSummary of {len(jobs)} jobs ({sweep_dir / 'summary.md'}):\n{text}\n")
