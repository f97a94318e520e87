# Minutes on a 2-core laptop CPU. 48 epochs since 2026-12-17 (24 before, 12 until 2026-12-16):
# on eval.seed=2000, seed 1, fork 0.45 -> 0.90 and insert 0.30 -> 0.55; with turning starts
# fork 0.05 -> 0.95 (docs/results/2026-12-17_a-default-that-turns-and-fits-longer.md).
defaults:
  - base_budget
  - _self_

name: default
trajectories_per_stage: 150
epochs: 48
# ...or fewer: the fit ends once, on 3 validation epochs running, the reaching error near a
# bottleneck is at most 0.4 of the task's tolerance in mm and in degrees and every stage is
# named right (callbacks/tolerance_stop.py): cup's 6 mm and 30 degrees after 5 to 9 epochs;
# insert, fork and cut (2 mm, 3 degrees and tighter) never get there and train all 48
# (docs/results/2026-12-17_a-stop-within-tolerance-and-a-yaw-prior.md).
stop_within_tolerance: 0.4
stop_patience: 3
batch_size: 64
eval_episodes: 20
