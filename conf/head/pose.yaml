# Ablation: pi_j regresses the bottleneck pose relative to the gripper (dx, dy, dz, dyaw);
# the reaching action (the same proportional law) and the reached test (inside the task's
# tolerance) are derived from it. No reached classifiers are trained.
defaults:
  - base_pose_head
  - _self_

_target_: srlab.learning.heads.PoseHead
name: pose
# Training divides the target by these (m, m, m, rad) to bring it to about unit range.
pose_scale: [0.1, 0.1, 0.1, 1.0]
# The derived reached logit is reached_sharpness * (1 - error / tolerance).
reached_sharpness: 8.0
pose_transform: linear
