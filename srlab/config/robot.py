"""The ``robot`` group: the robot backend, its limits, workspace and wrist camera."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

from omegaconf import MISSING

from srlab.config.base import TABLE_HALF_EXTENTS, require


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
    # Wrist images rendered at this many times image_size and area-averaged down to it:
    # anti-aliased, so an edge a fraction of a pixel away changes its pixel by that fraction
    # (cut's pi_1 estimated its bottleneck 2.2 mm off with 1, 0.4 to 0.8 mm with 2:
    # docs/results/2026-12-16_anti-aliasing-and-stages.md). 1: one sample per pixel, the
    # worlds before 2026-12-16.
    supersample: int = 2
    finger_friction: float = 1.0
    finger_open: float = 0.04  # m per finger; the closed target is 0
    settle_tolerance: float = 0.0005  # m, for move_to
    max_settle_steps: int = 20

    def __post_init__(self) -> None:
        require(self.control_hz > 0, "robot.control_hz", "must be > 0")
        require(self.physics_timestep > 0, "robot.physics_timestep", "must be > 0")
        substeps = 1.0 / (self.control_hz * self.physics_timestep)
        require(abs(substeps - round(substeps)) < 1e-6 and round(substeps) >= 1,
                 "robot.control_hz", f"1 / (control_hz * physics_timestep) = {substeps:.3f} "
                 "must be a whole number of physics substeps")
        require(self.max_linear_speed > 0, "robot.max_linear_speed", "must be > 0")
        require(self.max_yaw_rate > 0, "robot.max_yaw_rate", "must be > 0")
        require(len(self.workspace_low) == 3 and len(self.workspace_high) == 3,
                 "robot.workspace_low", "workspace bounds need three values (x, y, z)")
        for axis in range(3):
            require(self.workspace_low[axis] < self.workspace_high[axis], "robot.workspace_low",
                     f"must be below robot.workspace_high along {'xyz'[axis]}")
        for axis in range(2):
            require(max(abs(self.workspace_low[axis]), abs(self.workspace_high[axis]))
                     <= TABLE_HALF_EXTENTS[axis], "robot.workspace_high",
                     f"workspace leaves the table along {'xy'[axis]}")
        require(self.workspace_low[2] > 0, "robot.workspace_low", "z must be above the table (> 0)")
        require(len(self.start_pose) == 4, "robot.start_pose", "needs (x, y, z, yaw)")
        require(all(self.workspace_low[a] <= self.start_pose[a] <= self.workspace_high[a]
                     for a in range(3)), "robot.start_pose", "must lie inside the workspace")
        require(16 <= self.image_size <= 512, "robot.image_size", "must be in [16, 512]")
        require(1 <= self.supersample <= 4, "robot.supersample", "must be in [1, 4]")
        require(self.supersample == 1 or self.image_size * self.supersample <= 512,
                 "robot.supersample", "image_size * supersample must be <= 512")
        require(self.finger_friction >= 0, "robot.finger_friction", "must be >= 0")
        require(0 < self.finger_open <= 0.04, "robot.finger_open", "must be in (0, 0.04]")

    @property
    def substeps(self) -> int:
        return int(round(1.0 / (self.control_hz * self.physics_timestep)))

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz
