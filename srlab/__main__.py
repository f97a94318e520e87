"""``python -m srlab [overrides]``: the Hydra app. Bad input ends in one line, not a traceback."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from srlab.config import CONF_DIR, ConfigError, group_options, validate

# Failures that are the user's input or a file on disk, reported as one line.
def _user_errors() -> tuple[type[BaseException], ...]:
    from srlab.app import MissingInput
    from srlab.dataset import DatasetError
    from srlab.demo import DemoFileError
    from srlab.operator import DemoFailed
    from srlab.task import PlacementError

    return (ConfigError, DatasetError, DemoFileError, DemoFailed, MissingInput, PlacementError)


def _fail(message: str) -> None:
    print(f"srlab: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def check_group_choices(argv: list[str]) -> None:
    """Reject an unknown option of a config group before Hydra's multi-line report."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    groups = {p.name for p in CONF_DIR.iterdir() if p.is_dir()}
    args = [a for a in argv if "=" in a and not a.startswith("-")]
    try:
        overrides = OverridesParser.create().parse_overrides(args)
    except Exception as err:  # Hydra's own message names the override
        _fail(str(err).splitlines()[0])
    for o in overrides:
        group = o.key_or_group
        if group not in groups:
            continue
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        options = group_options(group)
        for value in values:
            if value not in options:
                _fail(f"{group}={value}: unknown {group}; valid: {', '.join(options)}")


def _share_cores(hydra_cfg) -> None:
    """Jobs of a parallel multirun split the CPU cores instead of each taking them all."""
    n_jobs = (hydra_cfg.launcher or {}).get("n_jobs") if hydra_cfg.mode == RunMode.MULTIRUN else None
    if n_jobs and n_jobs > 1:
        import torch

        torch.set_num_threads(max(1, (os.cpu_count() or 1) // n_jobs))


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        typed = validate(cfg)
        from srlab.app import run

        hydra_cfg = HydraConfig.get()
        _share_cores(hydra_cfg)
        run(typed, Path(hydra_cfg.runtime.output_dir), overrides=list(hydra_cfg.overrides.task))
    except _user_errors() as err:
        _fail(str(err))


if __name__ == "__main__":
    check_group_choices(sys.argv[1:])
    main()
