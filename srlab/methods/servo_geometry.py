"""Images and geometry of the visual-servoing baselines (:mod:`srlab.methods.flowcontrol`,
:mod:`srlab.methods.sift`): the wrist camera's pinhole model, a robust rigid fit between two
3-D point sets, and a 2-D similarity turned into the camera motion it implies.

Frames and shapes:
    pixels   (N, 2) float (u, v): column and row, the top-left pixel's centre at (0, 0).
    camera   MuJoCo's camera axes: x right in the image, y up, looking along -z; depth d
             (m along the optical axis) puts a pixel at z = -d.
    T        (4, 4) homogeneous: the goal camera's pose in the live camera's frame, so a
             static point seen at P_goal in the goal frame is at P_live = T @ P_goal now.
    offset   (4,) (dx, dy, dz, dyaw): the goal gripper pose in the live gripper frame, what
             :func:`srlab.learning.labels.reach_velocity` turns into a command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


def gray(image: np.ndarray, upsample: int) -> np.ndarray:
    """(H k, W k) uint8: ``image`` (H, W, 3) RGB in gray, upsampled ``upsample`` = k times
    (bilinear), so that pixel centre u of the original is at k u + (k - 1) / 2."""
    g = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    if upsample == 1:
        return g
    return cv2.resize(g, None, fx=upsample, fy=upsample, interpolation=cv2.INTER_LINEAR)


@dataclass(frozen=True)
class WristCamera:
    """The wrist camera as a pinhole: square ``size`` x ``size`` images, the focal length in
    pixels from MuJoCo's vertical field of view, and ``mount`` (4, 4), its pose in the
    gripper frame."""

    size: int
    fovy_deg: float
    mount: np.ndarray

    @classmethod
    def of(cls, robot) -> "WristCamera":
        fovy, mount = robot.wrist_camera()
        return cls(robot.cfg.image_size, fovy, mount)

    @property
    def focal(self) -> float:
        """Pixels per unit of tan(angle): (size / 2) / tan(fovy / 2), as MuJoCo projects."""
        return self.size / 2 / math.tan(math.radians(self.fovy_deg) / 2)

    @property
    def centre(self) -> float:
        """The principal point's pixel coordinate (both axes): the image's middle."""
        return (self.size - 1) / 2

    def backproject(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points of ``pixels`` (N, 2) at ``depth`` (N,) m."""
        pixels, depth = np.asarray(pixels, float), np.asarray(depth, float)
        x = (pixels[:, 0] - self.centre) * depth / self.focal
        y = -(pixels[:, 1] - self.centre) * depth / self.focal
        return np.stack([x, y, -depth], axis=1)

    def gripper_offset(self, transform: np.ndarray) -> np.ndarray:
        """(4,) the goal gripper pose in the live gripper frame, from ``transform`` (the goal
        camera in the live camera's frame): the camera rides the gripper rigidly, so the
        gripper's motion is the camera's conjugated by the mount. Roll and pitch (held at
        zero by the robot) are dropped."""
        g = self.mount @ transform @ np.linalg.inv(self.mount)
        return np.array([*g[:3, 3], math.atan2(g[1, 0], g[0, 0])])


def kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rigid transform(s) T (..., 4, 4) minimising sum |T source - target|^2 (Kabsch /
    Umeyama without scale): ``source`` and ``target`` (..., N, 3), N >= 3; batched over the
    leading axes."""
    source, target = np.asarray(source, float), np.asarray(target, float)
    mu_s, mu_t = source.mean(axis=-2, keepdims=True), target.mean(axis=-2, keepdims=True)
    cov = np.swapaxes(source - mu_s, -1, -2) @ (target - mu_t)
    u, _, vt = np.linalg.svd(cov)
    # (a reflection is no camera motion: flip the weakest axis where the best fit is one)
    flip = np.sign(np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)))
    d = np.ones(cov.shape[:-1])
    d[..., -1] = np.where(flip == 0, 1.0, flip)
    rotation = np.swapaxes(vt, -1, -2) @ (d[..., :, None] * np.swapaxes(u, -1, -2))
    out = np.zeros(cov.shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = mu_t[..., 0, :] - (rotation @ mu_s[..., 0, :, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` (N, 3) moved by ``transform`` (4, 4), or by each of (B, 4, 4): (B, N, 3)."""
    return points @ np.swapaxes(transform[..., :3, :3], -1, -2) + transform[..., None, :3, 3]


def fit_rigid_ransac(source: np.ndarray, target: np.ndarray, rng: np.random.Generator,
                     iterations: int = 64, sample: int = 3, inlier_distance: float = 0.005,
                     refinements: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """(T (4, 4), inliers (N,) bool): RANSAC over ``sample``-point Kabsch fits (all
    ``iterations`` hypotheses at once), the one with most points within ``inlier_distance``
    (m) kept, then refit on its inliers ``refinements`` times (each refit re-selects them).
    ``source``, ``target`` (N, 3) are corresponding points, N >= ``sample``."""
    n = len(source)
    if n < sample:
        raise ValueError(f"need at least {sample} correspondences, got {n}")
    # (distinct points per hypothesis: argsort of random keys, the first `sample` of each row)
    picks = np.argsort(rng.random((iterations, n)), axis=1)[:, :sample]
    hypotheses = kabsch(source[picks], target[picks])
    residuals = np.linalg.norm(apply(hypotheses, source) - target, axis=-1)
    best = int(np.argmax((residuals < inlier_distance).sum(axis=1)))
    transform, inliers = hypotheses[best], residuals[best] < inlier_distance
    for _ in range(refinements):
        if inliers.sum() < sample:
            break
        transform = kabsch(source[inliers], target[inliers])
        inliers = np.linalg.norm(apply(transform, source) - target, axis=-1) < inlier_distance
    return transform, inliers


def similarity_to_transform(matrix: np.ndarray, camera: WristCamera,
                            goal_depth: float) -> np.ndarray:
    """(4, 4) the goal camera's pose in the live camera's frame implied by the similarity
    ``matrix`` (2x3, goal pixels -> live pixels), for a scene plane facing the camera at
    ``goal_depth`` (m) from the goal camera: the camera turns about its axis, slides across
    the plane and moves along its axis. With q the centred pixel with v flipped (so x right,
    y up), q_live = (Z_goal / Z_live) R(phi) q_goal + f t_xy / Z_live, T = (R(phi), t)."""
    flip = np.diag([1.0, -1.0])
    c = np.full(2, camera.centre)
    linear = flip @ matrix[:, :2] @ flip
    shift = flip @ (matrix[:, :2] @ c + matrix[:, 2] - c)
    scale = math.hypot(linear[0, 0], linear[1, 0])
    phi = math.atan2(linear[1, 0], linear[0, 0])
    live_depth = goal_depth / max(scale, 1e-6)
    out = np.eye(4)
    out[:2, :2] = [[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]]
    out[:2, 3] = shift * live_depth / camera.focal
    # (a goal camera nearer the plane sits further along the live camera's -z)
    out[2, 3] = goal_depth - live_depth
    return out
