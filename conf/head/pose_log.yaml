# pi_j regresses the relative bottleneck pose as head=pose does, through sign(x) log(1 + |x| / s):
# within s of the bottleneck about linear, beyond it logarithmic, so the millimetres next to the
# bottleneck, where the interaction is decided, weigh in the loss like centimetres far away.
defaults:
  - pose
  - _self_

name: pose_log
pose_transform: log
# s (m, m, m, rad): a few reached tolerances.
pose_scale: [0.005, 0.005, 0.005, 0.05]
# Fire once the estimate is within 0.73 of the tolerance (1 - logit(0.9) / 8), not at its edge,
# where a noisy estimate crosses it while still outside (docs/results/2026-12-16_reaching-side-camera.md).
reached_threshold: 0.9
