"""Hydra callback: at the end of a multirun, one summary table across its jobs.

Configured in ``conf/config.yaml`` under ``hydra.callbacks``. Writes ``summary.md`` and
``summary.csv`` into the sweep directory (see :mod:`srlab.summary` for the grouping) and prints
the markdown table. Jobs that failed (no ``results.json``, or no success rate) are listed and
skipped, so one crashed job does not hide the others' numbers.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger(__name__)


class MultirunSummary(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from srlab.summary import write_summary

        sweep_dir = Path(config.hydra.sweep.dir)
        done, missing = [], []
        for job in sorted(p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()):
            results = job / "results.json"
            if results.is_file() and "success_rate" in json.loads(results.read_text()):
                done.append(job)
            else:
                missing.append(job.name)
        if missing:
            log.warning("multirun summary: jobs without results, skipped: %s", ", ".join(missing))
        if not done:
            log.warning("multirun summary: no finished job under %s", sweep_dir)
            return
        table = write_summary(done, sweep_dir)
        print(f"\nSummary of {len(done)} runs ({sweep_dir / 'summary.md'}):\n{table}\n")
