"""Poses of the gripper and of objects: ``(x, y, z, yaw)`` in metres and radians.

Every pose is in the world frame unless its name says otherwise. The *gripper frame* is the
world frame rotated by the gripper's yaw about the vertical axis (x forward, y left, z up), so a
gripper-frame velocity ``(v_x, v_y, v_z, v_yaw)`` is the world velocity seen from the gripper.
"""

from __future__ import annotations

import numpy as np

POSE_DIM = 4


def wrap_angle(angle):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def rotate_xy(vec, yaw):
    """Rotate the x, y part of ``vec`` (..., >=2) by ``yaw`` (...,), leaving the rest."""
    vec = np.array(vec, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = vec[..., 0].copy(), vec[..., 1].copy()
    vec[..., 0] = c * x - s * y
    vec[..., 1] = s * x + c * y
    return vec


def compose(frame, offset):
    """Pose of ``offset`` (given in ``frame``'s coordinates) in world coordinates. Both (..., 4)."""
    frame, offset = np.asarray(frame, float), np.asarray(offset, float)
    out = rotate_xy(offset, frame[..., 3]) + frame
    out[..., 3] = wrap_angle(frame[..., 3] + offset[..., 3])
    return out


def relative(frame, pose):
    """Inverse of :func:`compose`: ``pose`` (world) expressed in ``frame``'s coordinates."""
    frame, pose = np.asarray(frame, float), np.asarray(pose, float)
    delta = pose - frame
    out = rotate_xy(delta, -frame[..., 3])
    out[..., 3] = wrap_angle(delta[..., 3])
    return out


def world_to_gripper(velocity, gripper_yaw):
    """A world-frame velocity (..., 4) in the frame of a gripper at ``gripper_yaw``."""
    return rotate_xy(velocity, -np.asarray(gripper_yaw))


def gripper_to_world(velocity, gripper_yaw):
    """A gripper-frame velocity (..., 4) in the world frame."""
    return rotate_xy(velocity, np.asarray(gripper_yaw))


def yaw_from_quat(quat):
    """Yaw of a MuJoCo quaternion ``(w, x, y, z)``."""
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def quat_from_yaw(yaw):
    """MuJoCo quaternion ``(w, x, y, z)`` of a rotation by ``yaw`` about z."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def tilt_from_quat(quat):
    """Angle (rad) between a body's z axis and the world's vertical."""
    w, x, y, z = quat
    return float(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0)))


def pose_error(pose, target):
    """Horizontal-plus-vertical distance (m) and absolute yaw difference (rad)."""
    delta = np.asarray(pose, float) - np.asarray(target, float)
    return float(np.linalg.norm(delta[:3])), float(abs(wrap_angle(delta[3])))
