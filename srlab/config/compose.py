"""Composing the config outside a Hydra app, and the checks that run at compose time: each
group's YAML files start from a ``base_*`` node stored here, so OmegaConf rejects unknown keys
and wrong types while composing; :func:`validate` then builds the dataclasses, whose
``__post_init__`` checks ranges and names the offending key."""

from __future__ import annotations

import dataclasses
import difflib
import importlib
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from srlab.config.base import CONF_DIR, TASKS_DIR, ConfigError
from srlab.config.collector import ActiveCollectorConfig, CollectorConfig
from srlab.config.method import (
    BCConfig, DDPGfDConfig, FlowControlConfig, LMPConfig, MethodConfig, RILConfig, SiftConfig,
)
from srlab.config.network import HeadConfig, NetworkConfig, PoseHeadConfig
from srlab.config.robot import RobotConfig
from srlab.config.run import BudgetConfig, Config, LoggerConfig
from srlab.config.task import TaskConfig


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(group="task", name="base_task", node=TaskConfig)
    # A task's own schema beside its task: tasks/<name>/config.py's SCHEMA, as base_<name>.
    for path in sorted(TASKS_DIR.glob("*/config.py")):
        module = importlib.import_module(f"tasks.{path.parent.name}.config")
        cs.store(group="task", name=f"base_{path.parent.name}", node=module.SCHEMA)
    cs.store(group="robot", name="base_robot", node=RobotConfig)
    cs.store(group="budget", name="base_budget", node=BudgetConfig)
    cs.store(group="method", name="base_method", node=MethodConfig)
    cs.store(group="method", name="base_flowcontrol", node=FlowControlConfig)
    cs.store(group="method", name="base_sift", node=SiftConfig)
    cs.store(group="method", name="base_bc", node=BCConfig)
    cs.store(group="method", name="base_ril", node=RILConfig)
    cs.store(group="method", name="base_lmp", node=LMPConfig)
    cs.store(group="method", name="base_ddpgfd", node=DDPGfDConfig)
    cs.store(group="collector", name="base_collector", node=CollectorConfig)
    cs.store(group="collector", name="base_active", node=ActiveCollectorConfig)
    cs.store(group="network", name="base_network", node=NetworkConfig)
    cs.store(group="head", name="base_head", node=HeadConfig)
    cs.store(group="head", name="base_pose_head", node=PoseHeadConfig)
    cs.store(group="logger", name="base_logger", node=LoggerConfig)


register_configs()


def check_known_keys(cfg: DictConfig, prefix: str = "") -> None:
    """Refuse keys no schema declares: a ``+key=value`` override adds them silently, and a
    typo there (``+eval.episods=3``) would otherwise change nothing without a word."""
    schema = OmegaConf.get_type(cfg)
    if dataclasses.is_dataclass(schema):
        known = {f.name for f in dataclasses.fields(schema)}
        for key in cfg.keys():
            if key not in known:
                close = difflib.get_close_matches(str(key), sorted(known), n=1)
                hint = f"; did you mean {prefix}{close[0]}?" if close else ""
                raise ConfigError(f"{prefix}{key}: no such key in the schema{hint}")
    for key in cfg.keys():
        node = cfg._get_node(key)
        if isinstance(node, DictConfig) and not node._is_missing() and not node._is_none():
            check_known_keys(node, f"{prefix}{key}.")


def validate(cfg: DictConfig) -> Config:
    """Build the typed config; raises :class:`ConfigError` naming the first bad key."""
    check_known_keys(cfg)
    return OmegaConf.to_object(cfg)


def config_dict(cfg: Config) -> dict:
    """The typed config as nested plain dicts and lists."""
    return OmegaConf.to_container(OmegaConf.structured(cfg))


def group_options(group: str) -> list[str]:
    """The selectable options of a config group (its YAML files)."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def compose_config(overrides: Optional[list[str]] = None) -> DictConfig:
    """Compose ``conf/config.yaml`` with overrides outside a Hydra app (envs, tools, tests)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    overrides = list(overrides or [])
    if GlobalHydra.instance().is_initialized():
        return compose(config_name="config", overrides=overrides)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)
