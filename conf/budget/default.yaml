# Minutes on a 2-core laptop CPU. 48 epochs since 2026-12-17 (24 before, 12 until 2026-12-16):
# on eval.seed=2000, seed 1, fork 0.45 -> 0.90 and insert 0.30 -> 0.55; with turning starts
# fork 0.05 -> 0.95 (docs/results/2026-12-17_a-default-that-turns-and-fits-longer.md).
defaults:
  - base_budget
  - _self_

name: default
trajectories_per_stage: 150
epochs: 48
batch_size: 64
eval_episodes: 20
