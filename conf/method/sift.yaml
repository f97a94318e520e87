# SIFT servoing (Lowe 2004), a one-demonstration baseline: per stage, SIFT matches between the
# live wrist frame and the demo's bottleneck frame, a RANSAC similarity (shift -> x, y;
# rotation -> yaw; scale -> z), a proportional servo, then the demo's interaction replayed
# (srlab/methods/sift.py). Phases: demo and eval.
defaults:
  - base_sift
  - _self_

_target_: srlab.methods.sift.Sift
name: sift
# SIFT on the wrist images upsampled this many times (64x64 gives few keypoints).
upsample: 4
# The demo frame's keypoints only on the operator's mark (the reference object) and this
# many pixels round it.
mark: true
mark_margin: 2
# Lowe's ratio test; RANSAC's reprojection threshold (pixels of the 64x64 image).
ratio: 0.8
ransac_threshold: 1.0
# Fewer matches or inliers: lost (x, y, yaw held, z to the demo bottleneck's height).
min_matches: 3
# The proportional law (1/s) within the robot's limits.
gain_linear: 4.0
gain_yaw: 3.0
# Replay within these of the estimated bottleneck (m, deg); null: the task's tolerance.
reached_position: null
reached_yaw_deg: null
# A stage not reached in this many control steps is replayed where the gripper is.
max_steps_per_stage: 200
