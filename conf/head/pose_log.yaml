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
