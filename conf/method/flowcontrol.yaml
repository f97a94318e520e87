# FlowControl (Argus et al. 2020), a one-demonstration baseline: per stage, dense optical flow
# from the demo's bottleneck frame to the live wrist frame on the operator's mark, lifted to
# 3-D by the wrist depth camera, a robust rigid fit, a proportional servo, then the demo's
# interaction replayed (srlab/methods/flowcontrol.py). Phases: demo and eval.
defaults:
  - base_flowcontrol
  - _self_

_target_: srlab.methods.flowcontrol.FlowControl
name: flowcontrol
# Dense flow: dis | farneback (OpenCV), on the wrist images upsampled this many times.
flow: dis
upsample: 4
# The demo frame off the mark: fill (painted the table's colour, so that the flow follows the
# marked object, not the scene around it) | keep (as FlowControl's code).
goal_background: fill
# RANSAC over 3-point rigid fits: hypotheses, inlier distance (m), refits on the inliers.
ransac_iterations: 64
inlier_distance: 0.005
refinements: 2
# A flow vector whose two ends differ more in colour (RGB distance) is a failed match: dropped.
max_colour_difference: 40.0
# Fewer correspondences with depth, or a smaller inlier fraction: lost (x, y, yaw held, z to
# the demo bottleneck's height).
min_points: 16
min_inlier_fraction: 0.3
# The offset's z: fit (flow and depth) | demo (the demo's height, as FlowControl's code).
height: fit
# The proportional law (1/s) within the robot's limits.
gain_linear: 4.0
gain_yaw: 3.0
# Replay within these of the estimated bottleneck (m, deg); null: the task's tolerance.
reached_position: null
reached_yaw_deg: null
# A stage not reached in this many control steps is replayed where the gripper is.
max_steps_per_stage: 200
