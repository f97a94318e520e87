"""FlowControl (Argus et al., IROS 2020, "FlowControl: Optical Flow Based Visual Servoing"), the
Self-Replay paper's strongest one-demonstration baseline, as a method (``method=flowcontrol``).

Each control step, for the current stage (open-loop, in order; :mod:`srlab.methods.servo`):
dense optical flow from the demo's bottleneck frame to the live wrist frame, kept on the
operator's mark (the reference object's pixels in the demo frame); both ends of every flow
vector lifted to 3-D with the wrist camera's depth (the demo's and the live one, MuJoCo's depth
render: an RGB-D wrist camera, as FlowControl's); a rigid transform fitted robustly (RANSAC
over 3-point Kabsch fits, refit on the inliers); the transform, conjugated by the camera's
mount, gives where the bottleneck is from the gripper, and a proportional law within the
robot's limits drives it there; under the thresholds the stage's interaction is replayed.

Where the Self-Replay paper leaves a choice open (it says only "a learned optical-flow model
to compute how to align the end-effector"), what FlowControl's code does and what we do:

- Flow. The authors use a learned network (FlowNet2, later RAFT) on 640x480 images. No
  weights can be had here, so OpenCV's DIS (``flow: dis``, medium preset) or Farneback
  (``flow: farneback``) on the 64x64 wrist images, each upsampled ``upsample`` times first
  (bilinear): at 64 pixels DIS's 8-pixel patches span an eighth of the image, and the
  displacement of a marked object is measured in fractions of a pixel. Seen on cup's first
  stage in its demo scene, from 12 offsets out to 7 cm: upsampled 4 times the fitted x, y
  came within 10 % of the truth throughout; twice, some 20 % short and lost beyond 4 cm;
  not at all, half the truth.
- Flow direction and the mark. As the authors: flow from the demo frame to the live one,
  sampled at the demo's marked pixels (the mark is their per-demo foreground mask). Unlike
  them, the demo frame off the mark is painted the table's colour first
  (``goal_background: fill``; ``keep``: theirs): a classical flow on these flat colours
  follows the largest shapes, so the marked cup went wherever the plate beside it went
  (first estimates from 20 test starts of cup, eval seed 3000, with x, y within 30 % of the
  truth: 10 with ``fill``, 5 with ``keep``).
- Colour check (ours). A flow vector whose two ends differ in colour by more than
  ``max_colour_difference`` is dropped before the fit. A flow that fails on flat colours
  stays near zero, mapping the object onto the table around it, and the planar table fits a
  near-identity transform with most points inliers: on cup's second stage that fired the
  replay 17 to 37 cm off the plate in 4 of 8 episodes; with the check none did.
- The fit. The authors: RANSAC with 5-point samples, a 5 mm inlier distance, as many
  hypotheses as a 0.99 chance of one clean sample at 20 % outliers asks (9), then a refit on
  the inliers. Ours: minimal 3-point samples, ``ransac_iterations`` hypotheses (fitted at
  once), the same 5 mm (``inlier_distance``, about one pixel at the bottleneck's depth), refit
  ``refinements`` times. Fewer than ``min_points`` correspondences with depth, or an inlier
  fraction under ``min_inlier_fraction`` (the fit then explains too little to trust), count as
  lost (the authors: fewer than 32 points, then no motion).
- The command. The authors take x, y and yaw from the fit (in the TCP frame, as here), z from
  the robot's height against the demo's (kinematics), with gains tuned to their arm and one
  threshold on a loss that adds metres and radians. Ours: z from the fit (``height: fit``,
  the method's own vision) or, as the authors, from the demo's height (``height: demo``);
  the collector's proportional law (``gain_linear``, ``gain_yaw``) within the robot's limits;
  separate position and yaw thresholds (null: the task's reached tolerance).
- After the threshold. The authors step on to the demo's next keyframe and run its recorded
  motions (dead reckoning); ours replays the stage's interaction, as Self-Replay does.
"""

from __future__ import annotations

import cv2
import numpy as np

from srlab.methods.servo import Estimator, ServoMethod, StageGoal
from srlab.methods.servo_geometry import WristCamera, fit_rigid_ransac, gray


def dense_flow(kind: str):
    """A function (goal gray, live gray) -> (H, W, 2) flow in pixels, goal -> live."""
    if kind == "dis":
        dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
        return lambda goal, live: dis.calc(goal, live, None)
    if kind == "farneback":
        # (OpenCV's documented defaults but for a deeper pyramid: large displacements)
        return lambda goal, live: cv2.calcOpticalFlowFarneback(goal, live, None, 0.5, 4, 15,
                                                               3, 5, 1.2, 0)
    raise ValueError(f"unknown flow {kind!r}; one of dis, farneback")


def goal_view(goal: StageGoal, background: str) -> np.ndarray:
    """(H, W, 3) uint8 the demo frame the flow starts from: as it is (``keep``), or with
    everything off the mark painted the median colour of what is off it (``fill``: mostly
    the table), so that only the marked object's edges and marks steer the flow."""
    if background == "keep" or goal.mark.all():
        return goal.image
    fill = np.median(goal.image[~goal.mark], axis=0).astype(np.uint8)
    return np.where(goal.mark[..., None], goal.image, fill)


class FlowEstimator(Estimator):
    """FlowControl's estimate (see the module). ``robot``: the evaluation's, whose wrist
    depth camera is read at every estimate (the image it goes with was rendered the same
    control step). ``seed``: RANSAC's draws, the same stream every episode."""

    def __init__(self, cfg, robot, goals: list[StageGoal], seed: int = 0):
        self.cfg, self.robot, self.goals, self.seed = cfg, robot, goals, seed
        self.camera = WristCamera.of(robot)
        self.flow = dense_flow(cfg.flow)
        self.goal_gray = [gray(goal_view(g, cfg.goal_background), cfg.upsample) for g in goals]
        # Per stage the marked pixels with a depth, and their 3-D points in the goal camera.
        self.goal_pixels, self.goal_points, self.goal_colours = [], [], []
        for g in goals:
            v, u = np.nonzero(g.mark & (g.depth > 0))
            pixels = np.stack([u, v], axis=1).astype(float)
            self.goal_pixels.append(pixels)
            self.goal_colours.append(g.image[v, u].astype(float))
            self.goal_points.append(self.camera.backproject(pixels, g.depth[v, u]))
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.rng = np.random.default_rng(self.seed)

    def correspondences(self, stage: int, image: np.ndarray,
                        depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(goal points, live points), each (N, 3) camera frame: the marked pixels' flow."""
        k, size = self.cfg.upsample, self.camera.size
        flow = self.flow(self.goal_gray[stage], gray(image, k))
        pixels = self.goal_pixels[stage]
        # (pixel centre u of the original image is at k u + (k - 1) / 2 upsampled)
        at = np.rint(k * pixels + (k - 1) / 2).astype(int)
        live = pixels + flow[at[:, 1], at[:, 0]] / k
        inside = ((live >= 0) & (live <= size - 1)).all(axis=1)
        live = live[inside]
        index = np.rint(live).astype(int)
        live_depth = depth[index[:, 1], index[:, 0]]
        # A flow vector whose two ends differ in colour is a failed match (on the flat
        # colours here, a flow that did not move at all maps the object onto the table,
        # which a rigid fit of the planar table explains only too well).
        goal_colour = self.goal_colours[stage][inside]
        live_colour = image[index[:, 1], index[:, 0]].astype(float)
        valid = (live_depth > 0) & (np.linalg.norm(live_colour - goal_colour, axis=1)
                                    < self.cfg.max_colour_difference)
        return (self.goal_points[stage][inside][valid],
                self.camera.backproject(live[valid], live_depth[valid]))

    def offset(self, stage: int, image: np.ndarray, height: float) -> np.ndarray | None:
        cfg = self.cfg
        goal, live = self.correspondences(stage, image, self.robot.observe_depth())
        self.info = {"points": len(goal)}
        if len(goal) < cfg.min_points:
            return None
        transform, inliers = fit_rigid_ransac(goal, live, self.rng, cfg.ransac_iterations, 3,
                                              cfg.inlier_distance, cfg.refinements)
        self.info["inlier_fraction"] = float(inliers.mean())
        if inliers.mean() < cfg.min_inlier_fraction:
            return None
        offset = self.camera.gripper_offset(transform)
        if cfg.height == "demo":
            offset[2] = self.goals[stage].pose[2] - height
        return offset


class FlowControl(ServoMethod):
    """FlowControl (see the module): demo and eval only."""

    def estimator(self, cfg, robot, goals: list[StageGoal]) -> FlowEstimator:
        return FlowEstimator(self.cfg, robot, goals, seed=cfg.seed)
