"""Labels from poses: where the bottleneck is from the gripper, the reaching action, reached.

Shapes: ``poses`` and ``bottlenecks`` (N, 4) world frame; ``relative`` (N, 4) is the bottleneck
in the gripper frame (dx, dy, dz, dyaw), the quantity every head is ultimately about.
"""

from __future__ import annotations

import numpy as np

from srlab.config import LabelConfig
from srlab.sim.geometry import relative


def relative_bottleneck(poses: np.ndarray, bottlenecks: np.ndarray) -> np.ndarray:
    """(N, 4) the bottleneck seen from the gripper frame."""
    return relative(poses, bottlenecks)


def velocity_limits(max_linear_speed: float, max_yaw_rate: float) -> np.ndarray:
    return np.array([max_linear_speed] * 3 + [max_yaw_rate])


def reach_velocity(rel: np.ndarray, cfg: LabelConfig, limits: np.ndarray) -> np.ndarray:
    """(N, 4) gripper-frame velocity: proportional toward the bottleneck, clipped to limits.

    The linear part is clipped by its norm, so it always points straight at the bottleneck.
    """
    rel = np.atleast_2d(rel)
    v = np.empty_like(rel, dtype=float)
    v[:, :3] = cfg.gain_linear * rel[:, :3]
    speed = np.linalg.norm(v[:, :3], axis=1, keepdims=True)
    v[:, :3] *= np.minimum(1.0, limits[0] / np.maximum(speed, 1e-12))
    v[:, 3] = np.clip(cfg.gain_yaw * rel[:, 3], -limits[3], limits[3])
    return v


def reach_action(rel: np.ndarray, cfg: LabelConfig, limits: np.ndarray) -> np.ndarray:
    """(N, 4) the reaching label: :func:`reach_velocity` as a fraction of the limits, in [-1, 1]."""
    return reach_velocity(rel, cfg, limits) / limits


def reached(rel: np.ndarray, position: float, yaw_deg: float) -> np.ndarray:
    """(N,) bool: within ``position`` (m) and ``yaw_deg`` of the bottleneck."""
    rel = np.atleast_2d(rel)
    return ((np.linalg.norm(rel[:, :3], axis=1) < position)
            & (np.abs(rel[:, 3]) < np.radians(yaw_deg)))
