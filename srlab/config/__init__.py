"""Structured schemas of every config group (one module per group), and composing and
validating a config: ``from srlab.config import Config, compose_config, validate``."""

from srlab.config.base import (
    CONF_DIR, HEIGHT_SOURCES, ORACLE_PARTS, PHASES, REPLAY_AGREE, REPO_ROOT, TABLE_HALF_EXTENTS,
    TASKS_DIR, ConfigError,
)
from srlab.config.collector import ActiveCollectorConfig, CollectorConfig
from srlab.config.compose import (
    check_known_keys, compose_config, config_dict, group_options, register_configs, validate,
)
from srlab.config.test_time import flat
from srlab.config.method import (
    BCConfig, DDPGfDConfig, FlowControlConfig, LMPConfig, MethodConfig, RILConfig, ServoConfig,
    SiftConfig,
)
from srlab.config.network import HeadConfig, NetworkConfig, PoseHeadConfig
from srlab.config.robot import RobotConfig
from srlab.config.run import (
    BudgetConfig, Config, EvalConfig, LabelConfig, LightingConfig, LoggerConfig,
    TrainerConfig,
)
from srlab.config.task import PlacementConfig, TaskConfig

__all__ = [
    "CONF_DIR", "HEIGHT_SOURCES", "ORACLE_PARTS", "PHASES", "REPLAY_AGREE", "REPO_ROOT",
    "TABLE_HALF_EXTENTS",
    "TASKS_DIR", "ActiveCollectorConfig", "BCConfig", "BudgetConfig", "CollectorConfig", "Config",
    "ConfigError", "DDPGfDConfig", "EvalConfig", "FlowControlConfig", "HeadConfig", "LabelConfig",
    "LightingConfig", "LMPConfig", "LoggerConfig",
    "MethodConfig", "NetworkConfig", "PlacementConfig", "PoseHeadConfig", "RILConfig", "RobotConfig",
    "ServoConfig", "SiftConfig", "TaskConfig", "TrainerConfig",
    "check_known_keys", "compose_config", "config_dict", "flat", "group_options",
    "register_configs", "validate",
]
