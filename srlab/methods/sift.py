"""SIFT servoing (Lowe 2004), the Self-Replay paper's non-learned one-demonstration baseline,
as a method (``method=sift``).

Each control step, for the current stage (open-loop, in order; :mod:`srlab.methods.servo`):
SIFT keypoints of the live wrist frame matched to those of the demo's bottleneck frame
(Lowe's ratio test), a similarity transform (rotation, uniform scale, shift) fitted to the
matches with RANSAC (``cv2.estimateAffinePartial2D``), and the camera motion it implies turned
into where the bottleneck is from the gripper: image shift -> gripper x, y; rotation -> yaw;
scale -> z. A proportional law within the robot's limits drives the gripper there; under the
thresholds the stage's interaction is replayed.

Where the paper leaves a choice open (it says only "automatically extract matching features
from the current observation and the bottleneck pose observation, used to compute how to
align the end-effector"), what we chose:

- Resolution. 64x64 wrist images of flat-coloured objects give SIFT a handful of keypoints
  or none, so both images are upsampled ``upsample`` times (bilinear) before detection;
  matches are mapped back to the 64x64 pixel grid.
- Which keypoints. The demo frame's keypoints only on the operator's mark and ``mark_margin``
  pixels round it (``mark: true``, the same one-time annotation FlowControl gets): otherwise
  the fingers and a held object, which ride with the camera, match themselves at zero shift
  and pull the fit toward "aligned" anywhere (seen in cup's demo scene: a 4.5 mm offset
  estimated as 1.7 mm from the whole frame). ``mark: false``: the whole frame. Seen on the
  demo's bottleneck frames upsampled 4 times: 6 or 7 keypoints on cup's marks, 7 to 18 on
  fork's, insert's and stack's (18 to 63 in the whole frames).
- Matching. Brute-force L2, ratio ``ratio`` (Lowe's 0.8 by default), then
  ``cv2.estimateAffinePartial2D`` with RANSAC at ``ransac_threshold`` pixels (of the 64x64
  image); fewer than ``min_matches`` ratio-test matches or RANSAC inliers count as lost.
- Depth. SIFT sees no depth: the similarity is read as the motion of a camera above a plane
  at the depth the camera had above the table at the demo's bottleneck (kinematics and the
  camera's mount). Objects stand higher than the table, so the estimate's x, y and z come out
  somewhat long; the proportional law converges all the same, only faster.
- Too few matches (fewer than ``min_matches``, or no fit): the fallback of
  :class:`srlab.methods.servo.ServoReplay`: hold x, y and yaw, go to the height of the demo's
  bottleneck (kinematics) where the goal view was taken, and hold still there until the
  matches come back or the stage's ``max_steps_per_stage`` run out.
"""

from __future__ import annotations

import cv2
import numpy as np

from srlab.methods.servo import Estimator, ServoMethod, StageGoal
from srlab.methods.servo_geometry import WristCamera, gray, similarity_to_transform


def to_pixels(points: np.ndarray, upsample: int) -> np.ndarray:
    """(N, 2) keypoint coordinates of a ``upsample`` times larger image at the original's
    pixel grid (pixel centre u of the original is at k u + (k - 1) / 2 upsampled)."""
    return (np.asarray(points, float) - (upsample - 1) / 2) / upsample


def fit_similarity(goal: np.ndarray, live: np.ndarray,
                   threshold: float) -> tuple[np.ndarray | None, int]:
    """(2x3 similarity taking ``goal`` pixels to ``live`` pixels (each (N, 2)), or None; its
    RANSAC inlier count), with OpenCV's robust fit at ``threshold`` pixels."""
    if len(goal) < 2:
        return None, 0
    matrix, inliers = cv2.estimateAffinePartial2D(
        goal.astype(np.float32), live.astype(np.float32), method=cv2.RANSAC,
        ransacReprojThreshold=threshold, maxIters=2000, confidence=0.99, refineIters=10)
    if matrix is None:
        return None, 0
    return matrix, int(inliers.sum())


class SiftEstimator(Estimator):
    """The SIFT estimate (see the module)."""

    def __init__(self, cfg, robot, goals: list[StageGoal]):
        self.cfg, self.goals = cfg, goals
        self.camera = WristCamera.of(robot)
        self.sift = cv2.SIFT_create()
        self.matcher = cv2.BFMatcher(cv2.NORM_L2)
        k = cfg.upsample
        self.goal_features = []
        for g in goals:
            mask = None
            if cfg.mark:
                # (a keypoint on an object's outline may sit just off it: the mark and a margin)
                size = 2 * cfg.mark_margin + 1
                mark = cv2.dilate(g.mark.astype(np.uint8), np.ones((size, size), np.uint8))
                mask = cv2.resize(mark * 255, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
            keypoints, descriptors = self.sift.detectAndCompute(gray(g.image, k), mask)
            self.goal_features.append((np.array([p.pt for p in keypoints]).reshape(-1, 2),
                                       descriptors))
        # The plane the similarity is read on: the table, seen from the demo's bottleneck.
        self.goal_depth = [float(g.pose[2] + self.camera.mount[2, 3]) for g in goals]
        self.reset()

    def matches(self, stage: int, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(goal, live) (N, 2) pixels of the 64x64 grid: ratio-test matches."""
        k = self.cfg.upsample
        goal_points, goal_descriptors = self.goal_features[stage]
        keypoints, descriptors = self.sift.detectAndCompute(gray(image, k), None)
        empty = np.zeros((0, 2))
        if goal_descriptors is None or descriptors is None or len(descriptors) < 2:
            return empty, empty
        pairs = [p for p in self.matcher.knnMatch(goal_descriptors, descriptors, k=2)
                 if len(p) == 2 and p[0].distance < self.cfg.ratio * p[1].distance]
        if not pairs:
            return empty, empty
        live_points = np.array([p.pt for p in keypoints])
        goal = goal_points[[p[0].queryIdx for p in pairs]]
        live = live_points[[p[0].trainIdx for p in pairs]]
        return to_pixels(goal, k), to_pixels(live, k)

    def offset(self, stage: int, image: np.ndarray, height: float) -> np.ndarray | None:
        cfg = self.cfg
        goal, live = self.matches(stage, image)
        self.info = {"matches": len(goal)}
        if len(goal) < cfg.min_matches:
            return None
        matrix, inliers = fit_similarity(goal, live, cfg.ransac_threshold)
        self.info["inliers"] = inliers
        if matrix is None or inliers < cfg.min_matches:
            return None
        transform = similarity_to_transform(matrix, self.camera, self.goal_depth[stage])
        return self.camera.gripper_offset(transform)


class Sift(ServoMethod):
    """SIFT servoing (see the module): demo and eval only."""

    def estimator(self, cfg, robot, goals: list[StageGoal]) -> SiftEstimator:
        return SiftEstimator(self.cfg, robot, goals)
