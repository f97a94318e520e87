# Minutes on a 2-core laptop CPU. 24 epochs (12 until 2026-12-16): cut 0.80 -> 0.95 on
# eval.seed=2000, no task lower by more than one episode
# (docs/results/2026-12-16_stage-memory-and-handover.md).
defaults:
  - base_budget
  - _self_

name: default
trajectories_per_stage: 150
epochs: 24
batch_size: 64
eval_episodes: 20
