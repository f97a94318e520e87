"""Structured schemas of every config group, and the checks that run at compose time.

Each group's YAML files start from a ``base_*`` node stored here, so OmegaConf rejects unknown
keys and wrong types while composing; :func:`validate` then builds the dataclasses, whose
``__post_init__`` checks ranges and names the offending key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

REPO_ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = REPO_ROOT / "conf"
TASKS_DIR = REPO_ROOT / "tasks"

# Half extents (m) of the table top in tasks/common/world.xml, centred on the origin.
TABLE_HALF_EXTENTS = (0.40, 0.30)
PHASES = ("all", "demo", "collect", "train", "eval", "oracle")


class ConfigError(ValueError):
    """A config value is out of range; the message starts with the full key."""


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {message}")


@dataclass
class PlacementConfig:
    """Where a task's objects are placed: uniformly in a rectangle, yaw in a range, no overlaps."""

    center: List[float] = field(default_factory=lambda: [0.0, 0.0])
    size: List[float] = field(default_factory=lambda: [0.30, 0.20])
    yaw_range_deg: float = 120.0
    min_gap: float = 0.01
    max_tries: int = 1000

    def __post_init__(self) -> None:
        key = "task.placement"
        _require(len(self.center) == 2, f"{key}.center", "needs two values (x, y)")
        _require(len(self.size) == 2, f"{key}.size", "needs two values (x, y)")
        _require(all(s > 0 for s in self.size), f"{key}.size", f"must be positive, got {self.size}")
        for axis in range(2):
            reach = abs(self.center[axis]) + self.size[axis] / 2
            _require(
                reach <= TABLE_HALF_EXTENTS[axis],
                f"{key}.size",
                f"area {self.size} at {self.center} reaches {reach:.3f} m from the table centre "
                f"along {'xy'[axis]}, beyond the table's half extent {TABLE_HALF_EXTENTS[axis]} m",
            )
        _require(0 <= self.yaw_range_deg <= 360, f"{key}.yaw_range_deg", "must be in [0, 360]")
        _require(self.min_gap >= 0, f"{key}.min_gap", "must be >= 0")
        _require(self.max_tries > 0, f"{key}.max_tries", "must be > 0")


@dataclass
class TaskConfig:
    """A task: its class, its scene folder under ``tasks/``, placement and episode length."""

    _target_: str = MISSING
    name: str = MISSING
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    keypoints: int = 16
    max_episode_steps: int = 600

    def __post_init__(self) -> None:
        _require((TASKS_DIR / self.name / "scene.xml").is_file(), "task.name",
                 f"no scene at tasks/{self.name}/scene.xml")
        _require(4 <= self.keypoints <= 64, "task.keypoints", "must be in [4, 64]")
        _require(self.max_episode_steps > 0, "task.max_episode_steps", "must be > 0")


@dataclass
class StackTaskConfig(TaskConfig):
    """Stacking: 1 stage grasps cube A, 2 also place it on the pad, 4 also stack B on A."""

    stages: int = 4

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(self.stages in (1, 2, 4), "task.stages", f"must be 1, 2 or 4, got {self.stages}")


@dataclass
class RobotConfig:
    """The robot backend: control rate, limits, workspace, camera."""

    _target_: str = MISSING
    control_hz: float = 20.0
    physics_timestep: float = 0.002
    max_linear_speed: float = 0.10  # m/s, norm of (v_x, v_y, v_z)
    max_yaw_rate: float = 0.8  # rad/s
    # Box the tool centre point may occupy (m). z_min keeps the fingertips 2 mm off the table.
    workspace_low: List[float] = field(default_factory=lambda: [-0.35, -0.27, 0.012])
    workspace_high: List[float] = field(default_factory=lambda: [0.35, 0.27, 0.35])
    start_pose: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.15, 0.0])
    image_size: int = 64
    finger_friction: float = 1.0
    finger_open: float = 0.04  # m per finger; the closed target is 0
    settle_tolerance: float = 0.0005  # m, for move_to
    max_settle_steps: int = 20

    def __post_init__(self) -> None:
        _require(self.control_hz > 0, "robot.control_hz", "must be > 0")
        _require(self.physics_timestep > 0, "robot.physics_timestep", "must be > 0")
        substeps = 1.0 / (self.control_hz * self.physics_timestep)
        _require(abs(substeps - round(substeps)) < 1e-6 and round(substeps) >= 1,
                 "robot.control_hz", f"1 / (control_hz * physics_timestep) = {substeps:.3f} "
                 "must be a whole number of physics substeps")
        _require(self.max_linear_speed > 0, "robot.max_linear_speed", "must be > 0")
        _require(self.max_yaw_rate > 0, "robot.max_yaw_rate", "must be > 0")
        _require(len(self.workspace_low) == 3 and len(self.workspace_high) == 3,
                 "robot.workspace_low", "workspace bounds need three values (x, y, z)")
        for axis in range(3):
            _require(self.workspace_low[axis] < self.workspace_high[axis], "robot.workspace_low",
                     f"must be below robot.workspace_high along {'xyz'[axis]}")
        for axis in range(2):
            _require(max(abs(self.workspace_low[axis]), abs(self.workspace_high[axis]))
                     <= TABLE_HALF_EXTENTS[axis], "robot.workspace_high",
                     f"workspace leaves the table along {'xy'[axis]}")
        _require(self.workspace_low[2] > 0, "robot.workspace_low", "z must be above the table (> 0)")
        _require(len(self.start_pose) == 4, "robot.start_pose", "needs (x, y, z, yaw)")
        _require(all(self.workspace_low[a] <= self.start_pose[a] <= self.workspace_high[a]
                     for a in range(3)), "robot.start_pose", "must lie inside the workspace")
        _require(16 <= self.image_size <= 512, "robot.image_size", "must be in [16, 512]")
        _require(self.finger_friction >= 0, "robot.finger_friction", "must be >= 0")
        _require(0 < self.finger_open <= 0.04, "robot.finger_open", "must be in (0, 0.04]")

    @property
    def substeps(self) -> int:
        return int(round(1.0 / (self.control_hz * self.physics_timestep)))

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz


@dataclass
class BudgetConfig:
    """How much robot time and compute a run may spend."""

    name: str = MISSING
    trajectories_per_stage: int = 60
    epochs: int = 20
    batch_size: int = 64
    eval_episodes: int = 20

    def __post_init__(self) -> None:
        _require(self.trajectories_per_stage > 0, "budget.trajectories_per_stage", "must be > 0")
        _require(self.epochs > 0, "budget.epochs", "must be > 0")
        _require(self.batch_size > 0, "budget.batch_size", "must be > 0")
        _require(self.eval_episodes > 0, "budget.eval_episodes", "must be > 0")


@dataclass
class EvalConfig:
    """Test-time settings: how many configurations, drawn from which seed."""

    episodes: int = 20
    seed: int = 1000
    videos: int = 2

    def __post_init__(self) -> None:
        _require(self.episodes > 0, "eval.episodes", f"must be > 0, got {self.episodes}")
        _require(self.seed >= 0, "eval.seed", "must be >= 0")
        _require(self.videos >= 0, "eval.videos", "must be >= 0")


@dataclass
class Config:
    """The whole run. ``seed`` derives every random draw except the test set (``eval.seed``)."""

    seed: int = 0
    phase: str = "all"
    task: Any = MISSING
    robot: Any = MISSING
    budget: Any = MISSING
    eval: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self) -> None:
        _require(self.phase in PHASES, "phase", f"unknown phase '{self.phase}'; one of {', '.join(PHASES)}")
        _require(self.seed >= 0, "seed", "must be >= 0")


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(group="task", name="base_task", node=TaskConfig)
    cs.store(group="task", name="base_stack", node=StackTaskConfig)
    cs.store(group="robot", name="base_robot", node=RobotConfig)
    cs.store(group="budget", name="base_budget", node=BudgetConfig)


register_configs()


def validate(cfg: DictConfig) -> Config:
    """Build the typed config; raises :class:`ConfigError` naming the first bad key."""
    return OmegaConf.to_object(cfg)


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
