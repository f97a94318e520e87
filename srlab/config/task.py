"""The ``task`` group: a task, its placement distribution and its reached tolerance."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

from omegaconf import MISSING

from srlab.config.base import TABLE_HALF_EXTENTS, TASKS_DIR, require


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
        require(len(self.center) == 2, f"{key}.center", "needs two values (x, y)")
        require(len(self.size) == 2, f"{key}.size", "needs two values (x, y)")
        require(all(s > 0 for s in self.size), f"{key}.size", f"must be positive, got {self.size}")
        for axis in range(2):
            reach = abs(self.center[axis]) + self.size[axis] / 2
            require(
                reach <= TABLE_HALF_EXTENTS[axis],
                f"{key}.size",
                f"area {self.size} at {self.center} reaches {reach:.3f} m from the table centre "
                f"along {'xy'[axis]}, beyond the table's half extent {TABLE_HALF_EXTENTS[axis]} m",
            )
        require(0 <= self.yaw_range_deg <= 360, f"{key}.yaw_range_deg", "must be in [0, 360]")
        require(self.min_gap >= 0, f"{key}.min_gap", "must be >= 0")
        require(self.max_tries > 0, f"{key}.max_tries", "must be > 0")


@dataclass
class TaskConfig:
    """A task: its class, its scene folder under ``tasks/``, placement and episode length."""

    _target_: str = MISSING
    name: str = MISSING
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    keypoints: int = 16
    max_episode_steps: int = 600
    # "Bottleneck reached" (the label of r_j): within this distance and yaw of the bottleneck.
    # Set per task inside what its interaction tolerates (python -m srlab.tools.tolerance).
    reached_position: float = 0.005  # m
    reached_yaw_deg: float = 10.0
    # Full range of yaw offsets (deg) of the collector's near starts (collector.near_yaw_deg,
    # unless that is set). Test placements turn the objects, so the gripper can arrive close to
    # the bottleneck still turned by tens of degrees; the returns must show it there. Keep it
    # inside the reference objects' symmetry (stack's cubes look the same every 90 degrees)
    # and where the yaw can be seen at all (cup's round body).
    near_yaw_deg: float = 40.0
    # Share of the collector's returns recorded under a random key light of their own
    # (collector.light_share, unless that is set; see there). 0: the scene's light (the paper).
    light_share: float = 0.0

    def __post_init__(self) -> None:
        require((TASKS_DIR / self.name / "scene.xml").is_file(), "task.name",
                 f"no scene at tasks/{self.name}/scene.xml")
        require(0 <= self.near_yaw_deg <= 360, "task.near_yaw_deg", "must be in [0, 360]")
        require(0 <= self.light_share <= 1, "task.light_share", "must be in [0, 1]")
        require(self.reached_position > 0, "task.reached_position", "must be > 0")
        require(self.reached_yaw_deg > 0, "task.reached_yaw_deg", "must be > 0")
        require(4 <= self.keypoints <= 64, "task.keypoints", "must be in [4, 64]")
        require(self.max_episode_steps > 0, "task.max_episode_steps", "must be > 0")
